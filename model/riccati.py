"""Saddle-point controllers of the zero-sum game and the well-posedness report.

Spec §2 (paper Thm 1 and Thm 2).  The generalised algebraic Riccati equation
(GARE)

    A'P + PA + Q − P (B1 R1⁻¹ B1' − B2 R2⁻¹ B2') P = 0

is an ordinary CARE with ``B = [B1 B2]`` and the indefinite weight
``R = diag(R1, −R2)``; python-control's ``care`` solves it.  Because that call
can return a huge, meaningless matrix without complaint when the game has no
saddle point (spec §2, pitfall), every solution is verified here: residual,
symmetry, ``P ⪰ 0`` and a Hurwitz closed loop.
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import scipy.linalg as sla

from .errors import GameError
from .game import Game

__all__ = ["Check", "SaddlePoint", "WellPosednessReport", "saddle_point", "well_posedness"]

# Relative GARE residual accepted as a solution (relative to the size of the terms).
GARE_RTOL = 1e-8
# Largest real part of an eigenvalue accepted as "stable" (relative to |A|).
_HURWITZ_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class SaddlePoint:
    """Saddle-point solution of the continuous-communication game.

    Attributes
    ----------
    P : ndarray
        Minimal PSD, stabilising solution of the GARE.
    Lambda1, Lambda2 : ndarray
        ``Λ_i = P B_i R_i⁻¹ B_i' P``.
    K1, K2 : ndarray
        Gains ``K_i = R_i⁻¹ B_i' P``; the controls are ``u_i = (−1)^i K_i x̂_i``.
    A_tilde : ndarray
        ``Ã = A − P⁻¹Λ1 + P⁻¹Λ2``, the estimators' drift between transmissions.
    J_star : float
        Game value with continuous communication, ``tr(P G G')``.
    gare_residual : float
        ``‖GARE(P)‖_F`` relative to the size of its terms.
    """

    P: np.ndarray
    Lambda1: np.ndarray
    Lambda2: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    A_tilde: np.ndarray
    J_star: float
    gare_residual: float

    @property
    def P_inv(self) -> np.ndarray:
        return np.linalg.inv(self.P)


def _gare_terms(game: Game, P: np.ndarray) -> tuple[np.ndarray, float]:
    S = game.B1 @ np.linalg.solve(game.R1, game.B1.T) - game.B2 @ np.linalg.solve(game.R2, game.B2.T)
    terms = [game.A.T @ P, P @ game.A, game.Q, P @ S @ P]
    res = terms[0] + terms[1] + terms[2] - terms[3]
    scale = max(1.0, max(float(np.linalg.norm(t)) for t in terms))
    return res, float(np.linalg.norm(res)) / scale


def _solve_gare(game: Game) -> np.ndarray:
    import control

    B = np.hstack([game.B1, game.B2])
    R = sla.block_diag(game.R1, -game.R2)
    no_saddle = (
        "the zero-sum game has no saddle point with these weights: the GARE "
        "A'P + PA + Q - P(B1 R1^-1 B1' - B2 R2^-1 B2')P = 0 has no stabilising "
        "positive semidefinite solution"
    )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            P, _, _ = control.care(game.A, B, game.Q, R)
    except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
        # slycot raises SlycotArithmeticError (an ArithmeticError), scipy LinAlgError or ValueError.
        raise GameError(f"{no_saddle} (Riccati solver: {type(exc).__name__}: {exc})") from None
    P = np.asarray(P, dtype=float)
    if not np.all(np.isfinite(P)):
        raise GameError(f"{no_saddle} (Riccati solver returned non-finite values)")
    P = 0.5 * (P + P.T)
    _, rel = _gare_terms(game, P)
    if rel > GARE_RTOL:
        raise GameError(f"{no_saddle} (relative GARE residual {rel:.3g} > {GARE_RTOL:g})")
    eig_p = np.linalg.eigvalsh(P)
    if eig_p.min() < -1e-9 * max(1.0, eig_p.max()):
        raise GameError(f"{no_saddle} (solution has eigenvalue {eig_p.min():.6g} < 0)")
    S = game.B1 @ np.linalg.solve(game.R1, game.B1.T) - game.B2 @ np.linalg.solve(game.R2, game.B2.T)
    closed = game.A - S @ P
    if np.max(np.linalg.eigvals(closed).real) >= -_HURWITZ_TOL * max(1.0, np.linalg.norm(game.A)):
        raise GameError(f"{no_saddle} (the closed loop A - (B1R1^-1B1' - B2R2^-1B2')P is not Hurwitz)")
    return P


@lru_cache(maxsize=64)
def saddle_point(game: Game) -> SaddlePoint:
    """Solve the GARE and return the saddle-point controllers.

    Parameters
    ----------
    game : Game

    Returns
    -------
    SaddlePoint

    Raises
    ------
    GameError
        If the GARE has no stabilising PSD solution (the zero-sum game has no
        saddle point with these weights) or the solution is singular
        (``P⁻¹`` is needed by the estimators).

    Examples
    --------
    >>> from model import Game
    >>> g = Game(A=1.5, B1=1, B2=0.5, G=4, Q=4, R1=1, R2=0.5,
    ...          lambda11=25, lambda12=17, lambda21=25, lambda22=15, h=0.01)
    >>> round(float(saddle_point(g).P[0, 0]), 4)  # 3 + sqrt(17)
    7.1231
    """
    P = _solve_gare(game)
    cond = np.linalg.cond(P)
    if not np.isfinite(cond) or cond > 1e12:
        raise GameError(
            f"the GARE solution P is singular (condition number {cond:.3g}); "
            "P^-1 is needed by the estimators, so (A, Q^1/2) must be observable"
        )
    K1 = np.linalg.solve(game.R1, game.B1.T @ P)
    K2 = np.linalg.solve(game.R2, game.B2.T @ P)
    L1 = P @ game.B1 @ K1
    L2 = P @ game.B2 @ K2
    L1, L2 = 0.5 * (L1 + L1.T), 0.5 * (L2 + L2.T)
    Pinv = np.linalg.inv(P)
    A_tilde = game.A - Pinv @ L1 + Pinv @ L2
    _, rel = _gare_terms(game, P)
    out = SaddlePoint(
        P=P, Lambda1=L1, Lambda2=L2, K1=K1, K2=K2, A_tilde=A_tilde,
        J_star=float(np.trace(P @ game.G @ game.G.T)), gare_residual=rel,
    )
    for arr in (P, L1, L2, K1, K2, A_tilde):
        arr.setflags(write=False)
    return out


@dataclass(frozen=True)
class Check:
    """One named assumption of the theory, with its verdict."""

    name: str
    passed: bool
    detail: str
    severity: str = "error"  # "error": the theory needs it; "warning": reported only

    def to_dict(self) -> dict[str, Any]:
        return {"passed": self.passed, "severity": self.severity, "detail": self.detail}


@dataclass(frozen=True, eq=False)
class WellPosednessReport:
    """Every assumption the theory needs, checked for one game.

    ``ok`` is true when every check of severity ``"error"`` passes; failed
    ``"warning"`` checks (Thm 2's hypothesis, which both paper examples fail)
    are listed in ``warnings``.
    """

    checks: tuple[Check, ...]
    saddle: SaddlePoint

    @property
    def ok(self) -> bool:
        return all(c.passed for c in self.checks if c.severity == "error")

    @property
    def warnings(self) -> tuple[Check, ...]:
        return tuple(c for c in self.checks if not c.passed and c.severity == "warning")

    def __getitem__(self, name: str) -> Check:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        s = self.saddle
        return {
            "ok": self.ok,
            "P": s.P.tolist(),
            "J_star": s.J_star,
            "K1": s.K1.tolist(),
            "K2": s.K2.tolist(),
            "Lambda1": s.Lambda1.tolist(),
            "Lambda2": s.Lambda2.tolist(),
            "A_tilde": s.A_tilde.tolist(),
            "gare_residual": s.gare_residual,
            "checks": {c.name: c.passed for c in self.checks},
            "details": {c.name: c.to_dict() for c in self.checks},
            "warnings": [c.name for c in self.warnings],
        }

    def format(self) -> str:
        lines = []
        for c in self.checks:
            mark = "pass" if c.passed else ("WARN" if c.severity == "warning" else "FAIL")
            lines.append(f"  [{mark}] {c.name}: {c.detail}")
        return "\n".join(lines)


def _pbh_stabilisable(A: np.ndarray, B: np.ndarray) -> tuple[bool, str]:
    n = A.shape[0]
    bad = []
    for lam in np.linalg.eigvals(A):
        if lam.real >= -1e-12:
            M = np.hstack([A - lam * np.eye(n), B])
            if np.linalg.matrix_rank(M, tol=1e-9 * max(1.0, np.linalg.norm(M))) < n:
                bad.append(lam)
    if bad:
        return False, f"uncontrollable mode(s) with Re >= 0: {_fmt_eigs(bad)}"
    return True, "every mode with Re >= 0 is controllable from u1 (PBH test)"


def _pbh_observable(A: np.ndarray, C: np.ndarray) -> tuple[bool, str]:
    n = A.shape[0]
    bad = []
    for lam in np.linalg.eigvals(A):
        M = np.vstack([A - lam * np.eye(n), C])
        if np.linalg.matrix_rank(M, tol=1e-9 * max(1.0, np.linalg.norm(M))) < n:
            bad.append(lam)
    if bad:
        return False, f"unobservable mode(s) from Q^1/2: {_fmt_eigs(bad)}"
    return True, "every mode of A is observable through Q^1/2 (PBH test)"


def _fmt_eigs(vals) -> str:
    out = []
    for v in vals:
        v = complex(v)
        out.append(f"{v.real:.6g}" if abs(v.imag) < 1e-12 else f"{v.real:.6g}{v.imag:+.6g}j")
    return "[" + ", ".join(out) + "]"


def thm2_solutions(game: Game, max_subsets: int = 5000) -> tuple[list[np.ndarray], bool]:
    """All real symmetric solutions X of ``A'X + XA + Q + X B2R2⁻¹B2' X = 0``.

    Returns ``(solutions, complete)``: solutions are built from the n-dimensional
    invariant subspaces of the Hamiltonian ``[[A, S], [-Q, -A']]``; ``complete``
    is false when the enumeration was cut at ``max_subsets`` or the Hamiltonian
    is defective (then some solutions may be missing).
    """
    A, Q, n = game.A, game.Q, game.n
    S = game.B2 @ np.linalg.solve(game.R2, game.B2.T)
    H = np.block([[A, S], [-Q, -A.T]])
    vals, vecs = np.linalg.eig(H)
    complete = np.linalg.cond(vecs) < 1e10
    sols: list[np.ndarray] = []
    scale = max(1.0, np.linalg.norm(A), np.linalg.norm(Q), np.linalg.norm(S))
    for count, idx in enumerate(itertools.combinations(range(2 * n), n)):
        if count >= max_subsets:
            complete = False
            break
        chosen = vals[list(idx)]
        # A real solution needs a conjugation-closed set of eigenvalues.
        if not np.allclose(np.sort_complex(chosen), np.sort_complex(chosen.conj()), atol=1e-9 * scale):
            continue
        V = vecs[:, list(idx)]
        V1, V2 = V[:n], V[n:]
        if np.linalg.cond(V1) > 1e10:
            continue
        X = V2 @ np.linalg.inv(V1)
        if np.max(np.abs(X.imag)) > 1e-7 * max(1.0, np.max(np.abs(X.real))):
            continue
        X = X.real
        X = 0.5 * (X + X.T)
        res = A.T @ X + X @ A + Q + X @ S @ X
        if np.linalg.norm(res) > 1e-7 * max(scale, np.linalg.norm(X) ** 2 * np.linalg.norm(S)):
            continue
        if not any(np.allclose(X, Y, atol=1e-8 * max(1.0, np.linalg.norm(Y))) for Y in sols):
            sols.append(X)
    return sols, bool(complete)


def well_posedness(game: Game) -> WellPosednessReport:
    """Check every assumption of the theory for ``game`` (spec §2).

    The checks, by name: ``stabilisable_A_B1`` and ``observable_A_Qhalf``
    (Assumption 1), ``gare_residual``, ``gare_psd``, ``gare_stabilising``,
    ``P_invertible``, ``A_tilde_hurwitz``, and ``thm2_hypothesis`` (a
    negative semidefinite ``P̃11``; severity ``"warning"``, because both of the
    paper's examples fail it).

    Raises
    ------
    GameError
        If the GARE has no stabilising PSD solution: without ``P`` nothing else
        can be computed.
    """
    s = saddle_point(game)
    checks: list[Check] = []
    ok, detail = _pbh_stabilisable(game.A, game.B1)
    checks.append(Check("stabilisable_A_B1", ok, detail))
    w, V = np.linalg.eigh(game.Q)
    Qh = V @ np.diag(np.sqrt(np.clip(w, 0.0, None))) @ V.T
    ok, detail = _pbh_observable(game.A, Qh)
    checks.append(Check("observable_A_Qhalf", ok, detail))
    checks.append(Check(
        "gare_residual", s.gare_residual <= GARE_RTOL,
        f"relative residual {s.gare_residual:.3g} (tolerance {GARE_RTOL:g})",
    ))
    eig_p = np.linalg.eigvalsh(s.P)
    checks.append(Check("gare_psd", bool(eig_p.min() >= -1e-9 * max(1.0, eig_p.max())),
                        f"eigenvalues of P: {_fmt_eigs(eig_p)}"))
    S = game.B1 @ np.linalg.solve(game.R1, game.B1.T) - game.B2 @ np.linalg.solve(game.R2, game.B2.T)
    cl = np.linalg.eigvals(game.A - S @ s.P)
    checks.append(Check("gare_stabilising", bool(cl.real.max() < 0),
                        f"eigenvalues of A - (B1R1^-1B1' - B2R2^-1B2')P: {_fmt_eigs(cl)}"))
    cond = float(np.linalg.cond(s.P))
    checks.append(Check("P_invertible", bool(cond < 1e12), f"condition number of P: {cond:.6g}"))
    sols, complete = thm2_solutions(game)
    psd = [X for X in sols if np.linalg.eigvalsh(X).min() >= -1e-9 * max(1.0, np.abs(X).max())]
    if psd:
        detail = (f"P11~ = -X with X >= 0 solving A'X + XA + Q + X B2R2^-1B2' X = 0 exists "
                  f"(eigenvalues of X: {_fmt_eigs(np.linalg.eigvalsh(psd[0]))})")
    elif sols:
        detail = ("no negative semidefinite P11~: the real solutions X of "
                  "A'X + XA + Q + X B2R2^-1B2' X = 0 have eigenvalues "
                  + "; ".join(_fmt_eigs(np.linalg.eigvalsh(X)) for X in sols[:4])
                  + " (X must be >= 0); Thm 2's guarantee does not apply")
    else:
        detail = ("no real symmetric solution of A'X + XA + Q + X B2R2^-1B2' X = 0; "
                  "Thm 2's guarantee does not apply")
    if not complete and not psd:
        detail += " (enumeration incomplete: the Hamiltonian is defective or large)"
    checks.append(Check("thm2_hypothesis", bool(psd), detail, severity="warning"))
    at = np.linalg.eigvals(s.A_tilde)
    checks.append(Check("A_tilde_hurwitz", bool(at.real.max() < 0),
                        f"eigenvalues of A~ = A - P^-1 Lambda1 + P^-1 Lambda2: {_fmt_eigs(at)}"))
    return WellPosednessReport(checks=tuple(checks), saddle=s)
