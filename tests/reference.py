"""An independent numpy/scipy reference for the whole model, built from the game's matrices.

Nothing here imports :mod:`model` beyond the :class:`model.Game` container (its
validated matrices and scalars) or anything of :mod:`nash`; every step uses a
different algorithm from the package's:

* the saddle point from the stable invariant subspace of the Hamiltonian
  ``[[A, -S], [-Q, -A']]``, ``S = B1 R1⁻¹ B1' − B2 R2⁻¹ B2'`` (ordered real
  Schur form), not ``control.care``;
* ``Φ = expm(Āh)`` and ``W``, ``Λ̄(h)``, ``φ(h)`` by adaptive quadrature
  (:func:`scipy.integrate.quad_vec`), not Van Loan block exponentials; the
  double integral ``φ(h) = ∫₀ʰ tr(Λ W(t)) dt`` is written as the single
  integral ``∫₀ʰ (h − s) tr(Λ e^{Ās} ḠḠ' e^{Ā's}) ds`` (order of integration
  swapped);
* ``Σ∞`` from a dense Kronecker solve on the full, column-major ``vec``
  (``(2n)²`` unknowns), not the package's ``vech`` operator;
* ``ρ`` as the spectral radius of the same full matrix; the edge of the
  admissible set by bisection on it;
* the costs by the formulas of docs/model.md §5, their derivatives by docs/model.md §6 (the
  derivative of Σ∞ solves the same linear equation with another right-hand
  side);
* best responses by brute force: a dense grid, then a root of the derivative
  (or a bounded scalar search) in the bracket around the best grid point;
* an interior equilibrium as a root of ``q ↦ BR2(BR1(q)) − q`` (brentq).

Everything is cached per game (:func:`reference`), so a test that asks again
pays nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg as sla
from scipy.integrate import quad_vec
from scipy.optimize import brentq, minimize_scalar

__all__ = ["RHO_ROUNDING", "BestResponse", "Reference", "reference", "reference_equilibrium"]

#: Relative accuracy requested from the quadratures (they reach it: the integrands
#: are entire functions of s on a short interval).
QUAD_EPSREL = 1e-13

#: Below 1 by less than this, a computed spectral radius is 1 up to the eigenvalue solver's rounding.
RHO_ROUNDING = 1e-12


@dataclass(frozen=True)
class BestResponse:
    """A brute-force best response: the minimiser ``x`` of the player's objective
    (``J1`` for player 1, ``−J2`` for player 2) and the objective ``f`` there.

    ``at_edge`` is true when the best point is (within bisection accuracy) the
    edge of the admissible set and the objective still falls towards it: there
    is no minimiser, ``x`` is the edge.
    """

    x: float
    f: float
    at_edge: bool = False


def _saddle(game):
    """Stabilising solution of the GARE from the Hamiltonian's stable subspace."""
    A, Q, n = game.A, game.Q, game.n
    S = game.B1 @ np.linalg.inv(game.R1) @ game.B1.T - game.B2 @ np.linalg.inv(game.R2) @ game.B2.T
    H = np.block([[A, -S], [-Q, -A.T]])
    _T, Z, sdim = sla.schur(H, output="real", sort="lhp")
    if sdim != n:
        raise ValueError(f"Hamiltonian has {sdim} stable eigenvalues, expected {n}")
    U1, U2 = Z[:n, :n], Z[n:, :n]
    P = np.linalg.solve(U1.T, U2.T).T  # U2 U1^-1
    return 0.5 * (P + P.T), S


class Reference:
    """The model of one game, computed independently of the package (see the module docstring)."""

    def __init__(self, game) -> None:
        self.game = game
        self.n = n = game.n
        self.h = h = float(game.h)
        P, S = _saddle(game)
        self.P, self.S = P, S
        R1i, R2i = np.linalg.inv(game.R1), np.linalg.inv(game.R2)
        self.Lambda1 = P @ game.B1 @ R1i @ game.B1.T @ P
        self.Lambda2 = P @ game.B2 @ R2i @ game.B2.T @ P
        self.K1 = R1i @ game.B1.T @ P
        self.K2 = R2i @ game.B2.T @ P
        Pinv = np.linalg.inv(P)
        self.A_tilde = game.A - Pinv @ self.Lambda1 + Pinv @ self.Lambda2
        self.J_star = float(np.trace(P @ game.G @ game.G.T))
        A = game.A
        self.A_bar = np.block(
            [[A + Pinv @ self.Lambda2, -Pinv @ self.Lambda2], [Pinv @ self.Lambda1, A - Pinv @ self.Lambda1]]
        )
        self.G_bar = np.vstack([game.G, game.G])
        self.Lambda = sla.block_diag(self.Lambda1, -self.Lambda2)
        GG = self.G_bar @ self.G_bar.T
        N = 2 * n
        if game.discretization == "euler":
            # docs/model.md §3: Φ ≈ I + hĀ, W ≈ hḠḠ', Λ̃ ≈ Λ; φ from W(t) ≈ t ḠḠ' (its leading term).
            self.Phi = np.eye(N) + h * self.A_bar
            self.W = h * GG
            self.Lambda_bar = h * self.Lambda
            self.phi = 0.5 * h * h * float(np.trace(self.Lambda @ GG))
        else:
            self.Phi = sla.expm(self.A_bar * h)

            def integrand(s):
                E = sla.expm(self.A_bar * s)
                Ws = E @ GG @ E.T
                Ls = E.T @ self.Lambda @ E
                return np.concatenate([Ws.ravel(), Ls.ravel(), [(h - s) * np.sum(self.Lambda * Ws)]])

            v = quad_vec(integrand, 0.0, h, epsabs=0.0, epsrel=QUAD_EPSREL)[0]
            self.W = v[: N * N].reshape(N, N)
            self.Lambda_bar = v[N * N : 2 * N * N].reshape(N, N)
            self.phi = float(v[-1])
        self.W = 0.5 * (self.W + self.W.T)
        self.Lambda_bar = 0.5 * (self.Lambda_bar + self.Lambda_bar.T)
        self.Lambda_tilde = self.Lambda_bar / h
        self.phi_over_h = self.phi / h
        self.J_tilde_star = self.J_star + self.phi / h
        self.c = 1.0 if game.cost_per == "step" else 1.0 / h
        self._kron = np.kron(self.Phi, self.Phi)

    # ------------------------------------------------------------ Σ∞ and ρ

    def mask(self, p: float, q: float) -> np.ndarray:
        one = np.ones((self.n, self.n))
        return np.block([[p * one, p * q * one], [p * q * one, q * one]])

    def _operator(self, p: float, q: float) -> np.ndarray:
        """Matrix of ``X ↦ M∘(ΦXΦ')`` on column-major vec: ``diag(vec M)(Φ⊗Φ)``."""
        return self.mask(p, q).ravel(order="F")[:, None] * self._kron

    def rho(self, p: float, q: float) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(self._operator(p, q)))))

    def Sigma(self, p: float, q: float) -> np.ndarray:
        """Σ∞(p, q) from the dense solve of ``vec Σ = diag(vec M)(Φ⊗Φ) vec Σ + vec(M∘W)``."""
        N = 2 * self.n
        K = self._operator(p, q)
        v = np.linalg.solve(np.eye(N * N) - K, (self.mask(p, q) * self.W).ravel(order="F"))
        S = v.reshape((N, N), order="F")
        return 0.5 * (S + S.T)

    def truncated_Sigma(self, p: float, q: float, t: int) -> np.ndarray:
        """The paper's series ``Σ_{j=0..t} L^j(M∘W)``, summed term by term."""
        M = self.mask(p, q)
        Y = M * self.W
        total = Y.copy()
        for _ in range(t):
            Y = M * (self.Phi @ Y @ self.Phi.T)
            total += Y
        return total

    # ------------------------------------------------------------ costs

    def costs(self, p: float, q: float) -> tuple[float, float]:
        """``(J1, J2)`` by docs/model.md §5; NaN outside the admissible set."""
        J1, J2 = self.costs_many(np.array([p], dtype=float), np.array([q], dtype=float))
        return float(J1[0]), float(J2[0])

    def _operators(self, ps: np.ndarray, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_operator` and the masks at many points (stacked)."""
        N = 2 * self.n
        masks = np.stack([self.mask(p, q) for p, q in zip(ps, qs)])
        vecM = masks.transpose(0, 2, 1).reshape(len(ps), N * N)  # column-major vec of each mask
        return vecM[:, :, None] * self._kron, masks

    def rho_many(self, ps: np.ndarray, qs: np.ndarray) -> np.ndarray:
        """:meth:`rho` at many points (batched eigenvalues)."""
        ps, qs = (
            a.ravel() for a in np.broadcast_arrays(np.asarray(ps, dtype=float), np.asarray(qs, dtype=float))
        )
        return np.abs(np.linalg.eigvals(self._operators(ps, qs)[0])).max(axis=1)

    def formula_costs(self, p: float, q: float) -> tuple[float, float]:
        """The cost formulas with whatever the linear solve returns, even outside D (where
        the solve is finite and meaningless: what a naive implementation would report)."""
        g, c = self.game, self.c
        base = self.J_tilde_star + float(np.sum(self.Lambda_tilde * self.Sigma(p, q)))
        return (
            base + c * (g.lambda11 * (1 - p) + g.lambda12 * (1 - q)),
            base - c * (g.lambda21 * (1 - p) + g.lambda22 * (1 - q)),
        )

    def costs_many(self, ps: np.ndarray, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`costs` at many points (batched eigenvalues and solves); NaN outside D."""
        ps, qs = (
            a.ravel() for a in np.broadcast_arrays(np.asarray(ps, dtype=float), np.asarray(qs, dtype=float))
        )
        N = 2 * self.n
        K, masks = self._operators(ps, qs)
        rho = np.abs(np.linalg.eigvals(K)).max(axis=1)
        rhs = (masks * self.W).transpose(0, 2, 1).reshape(len(ps), N * N)
        inside = rho < 1.0
        trace = np.full(len(ps), np.nan)
        if inside.any():
            v = np.linalg.solve(np.eye(N * N)[None] - K[inside], rhs[inside][:, :, None])[:, :, 0]
            # v[j*N + i] = Σ[i, j] (column-major), and Λ̃.ravel()[j*N + i] = Λ̃[j, i].
            trace[inside] = v @ self.Lambda_tilde.ravel()
        g, c = self.game, self.c
        base = self.J_tilde_star + trace
        return (
            base + c * (g.lambda11 * (1 - ps) + g.lambda12 * (1 - qs)),
            base - c * (g.lambda21 * (1 - ps) + g.lambda22 * (1 - qs)),
        )

    def gradients(self, p: float, q: float) -> np.ndarray:
        """``[[dJ1/dp, dJ1/dq], [dJ2/dp, dJ2/dq]]`` by docs/model.md §6.

        ``Σ_x = L(Σ_x) + (∂M/∂x) ∘ (ΦΣ∞Φ' + W)`` for ``x ∈ {p, q}``.
        """
        N, n = 2 * self.n, self.n
        K = self._operator(p, q)
        lhs = np.eye(N * N) - K
        S = self.Sigma(p, q)
        Y = self.Phi @ S @ self.Phi.T + self.W
        one, zero = np.ones((n, n)), np.zeros((n, n))
        dMp = np.block([[one, q * one], [q * one, zero]])
        dMq = np.block([[zero, p * one], [p * one, one]])
        out = []
        for dM in (dMp, dMq):
            v = np.linalg.solve(lhs, (dM * Y).ravel(order="F"))
            out.append(float(np.sum(self.Lambda_tilde * v.reshape((N, N), order="F"))))
        tr_p, tr_q = out
        g, c = self.game, self.c
        return np.array(
            [[tr_p - c * g.lambda11, tr_q - c * g.lambda12], [tr_p + c * g.lambda21, tr_q + c * g.lambda22]]
        )

    def objective(self, player: int, x: float, y: float) -> float:
        """What the player minimises at own ``x`` against ``y``: ``J1``, or ``−J2``; inf outside D."""
        return float(self.objectives(player, np.array([x], dtype=float), y)[0])

    def objectives(self, player: int, xs: np.ndarray, y: float) -> np.ndarray:
        """:meth:`objective` at many own probabilities ``xs``."""
        xs = np.asarray(xs, dtype=float)
        ys = np.full(xs.shape, float(y))
        J1, J2 = self.costs_many(xs, ys) if player == 1 else self.costs_many(ys, xs)
        f = J1 if player == 1 else -J2
        return np.where(np.isnan(f), np.inf, f)

    def own_derivative(self, player: int, x: float, y: float) -> float:
        """Derivative of :meth:`objective` in the player's own probability."""
        p, q = (x, y) if player == 1 else (y, x)
        G = self.gradients(p, q)
        return float(G[0, 0]) if player == 1 else -float(G[1, 1])

    def rho_own(self, player: int, x: float, y: float) -> float:
        return self.rho(x, y) if player == 1 else self.rho(y, x)

    def edge(self, player: int, y: float, inside: float, outside: float, level: float = 1.0) -> float:
        """Where ρ crosses ``level`` between ``inside`` (ρ < level) and ``outside`` (ρ ≥ level)."""
        return float(brentq(lambda x: self.rho_own(player, x, y) - level, inside, outside, xtol=1e-15))

    # ------------------------------------------------------------ schedules

    def periodic_covariances(self, policy1, policy2, L: int, rtol: float = 1e-13) -> list[np.ndarray]:
        """Post-reset covariances over one period of a pair of open-loop schedules, by iterating
        ``Σ_{k+1} = M_k ∘ (Φ Σ_k Φ' + W)`` on full matrices, period after period, until a period changes
        nothing at ``rtol``.  ``policy_i.keep(k)`` is player i's probability of not transmitting at step k."""
        S = np.zeros((2 * self.n, 2 * self.n))
        for _ in range(100_000):
            start = S.copy()
            out = []
            for k in range(L):
                out.append(S)
                S = self.mask(policy1.keep(k), policy2.keep(k)) * (self.Phi @ S @ self.Phi.T + self.W)
            if np.max(np.abs(S - start)) <= rtol * max(1.0, float(np.max(np.abs(S)))):
                return out
        raise ArithmeticError("the recursion did not converge: the pair is outside the admissible set")

    def periodic_steady_state(self, policy1, policy2, L: int) -> tuple[list[np.ndarray], float]:
        """The same covariances by one dense Kronecker solve of the ``L``-step equation, and ``ρ`` of its map.

        ``vec Σ_L = 𝒜 vec Σ_0 + b`` with ``𝒜 = Π_k diag(vec M_k)(Φ ⊗ Φ)`` on column-major ``vec``; the
        covariances are meaningful only when ``ρ(𝒜) < 1``.
        """
        N = 2 * self.n
        A = np.eye(N * N)
        b = np.zeros(N * N)
        w = self.W.ravel(order="F")
        for k in range(L):
            m = self.mask(policy1.keep(k), policy2.keep(k)).ravel(order="F")
            A = m[:, None] * (self._kron @ A)
            b = m * (self._kron @ b + w)
        rho = float(np.max(np.abs(np.linalg.eigvals(A))))
        s = np.linalg.solve(np.eye(N * N) - A, b).reshape(N, N, order="F")
        out = []
        for k in range(L):
            out.append(s)
            s = self.mask(policy1.keep(k), policy2.keep(k)) * (self.Phi @ s @ self.Phi.T + self.W)
        return out, rho

    # ------------------------------------------------------------ best responses

    def best_response(self, player: int, y: float, n: int = 2001) -> BestResponse:
        """Global best response by brute force: a grid of ``n`` points, then a refinement.

        The refinement brackets the best grid point by its neighbours (an
        inadmissible neighbour is replaced by the edge of D, found by bisection
        on ρ) and takes the root of the own derivative there when it changes
        sign, else a bounded scalar search; the better of that and the grid
        point is returned.
        """
        return self._best_response(int(player), float(y), int(n))

    @lru_cache(maxsize=4096)  # noqa: B019 - one Reference per game, itself cached
    def _best_response(self, player: int, y: float, n: int) -> BestResponse:
        xs = np.linspace(0.0, 1.0, n)
        fs = self.objectives(player, xs, y)
        if not np.isfinite(fs).any():
            raise ValueError(f"no admissible point for player {player} against {y}")
        k = int(np.argmin(fs))
        lo, hi = xs[max(k - 1, 0)], xs[min(k + 1, n - 1)]
        edge_hi = edge_lo = False
        if not math.isfinite(fs[min(k + 1, n - 1)]):
            hi, edge_hi = self.edge(player, y, xs[k], hi, 1.0 - 1e-9), True
        if not math.isfinite(fs[max(k - 1, 0)]):
            lo, edge_lo = self.edge(player, y, xs[k], lo, 1.0 - 1e-9), True
        best = BestResponse(float(xs[k]), float(fs[k]))
        candidates = [best]
        if lo < hi:
            d_lo, d_hi = self.own_derivative(player, lo, y), self.own_derivative(player, hi, y)
            if d_lo < 0.0 < d_hi:
                x = float(brentq(lambda v: self.own_derivative(player, v, y), lo, hi, xtol=1e-15, rtol=1e-15))
            else:
                x = float(
                    minimize_scalar(
                        lambda v: self.objective(player, v, y),
                        bounds=(lo, hi),
                        method="bounded",
                        options={"xatol": 1e-13},
                    ).x
                )
            candidates.append(BestResponse(x, self.objective(player, x, y)))
            for end, is_edge, d in ((lo, edge_lo, d_lo), (hi, edge_hi, d_hi)):
                falls_towards = d > 0 if end == lo else d < 0
                candidates.append(
                    BestResponse(
                        float(end), self.objective(player, end, y), at_edge=is_edge and falls_towards
                    )
                )
        return min(candidates, key=lambda b: b.f)

    # ------------------------------------------------------------ admissible set

    def admissible_interval_ends(self, player: int, y: float, n: int = 401) -> list[tuple[float, float]]:
        """Sub-intervals of [0, 1] with ρ < 1 for the player's own probability, ends by bisection.

        A grid point counts as inside when ρ is below 1 by more than :data:`RHO_ROUNDING`: where ρ
        is 1 in exact arithmetic (pursuit–evasion at ``(1, 1)``, ``A = 0`` gives ``Φ`` the
        eigenvalue 1) the computed value falls on either side of 1 with the machine's rounding.
        """
        xs = np.linspace(0.0, 1.0, n)
        ys = np.full(n, float(y))
        inside = (self.rho_many(xs, ys) if player == 1 else self.rho_many(ys, xs)) < 1.0 - RHO_ROUNDING
        out = []
        k = 0
        while k < n:
            if not inside[k]:
                k += 1
                continue
            j = k
            while j + 1 < n and inside[j + 1]:
                j += 1
            lo = 0.0 if k == 0 else self.edge(player, y, xs[k], xs[k - 1])
            hi = 1.0 if j == n - 1 else self.edge(player, y, xs[j], xs[j + 1])
            out.append((lo, hi))
            k = j + 1
        return out


@lru_cache(maxsize=64)
def reference(game) -> Reference:
    """The :class:`Reference` of ``game``, computed once."""
    return Reference(game)


@lru_cache(maxsize=64)
def reference_equilibrium(
    game, q_bracket: tuple[float, float] = (0.05, 0.95), n: int = 401
) -> tuple[float, float]:
    """An equilibrium as a root of ``q ↦ BR2(BR1(q)) − q`` (brentq on the bracket)."""
    ref = reference(game)

    def d(q: float) -> float:
        return ref.best_response(2, ref.best_response(1, q, n).x, n).x - q

    q = float(brentq(d, *q_bracket, xtol=1e-13))
    return ref.best_response(1, q, n).x, q
