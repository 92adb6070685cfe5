"""The well-posedness report: every assumption the theory needs, checked for one game.

Assumption 1 of the paper asks for ``(A, B1)`` stabilisable and ``(A, Q^½)``
observable; the saddle point needs a stabilising PSD solution ``P`` of the
GARE, and the estimators need ``P`` invertible and ``Ã`` Hurwitz.  Thm 2 of
the paper adds a hypothesis — a negative semidefinite ``P̃11`` solving
``P̃11 A + A'P̃11 − Q − P̃11 B2 R2⁻¹ B2' P̃11 = 0``, i.e. ``X = −P̃11 ⪰ 0``
with ``A'X + XA + Q + X B2 R2⁻¹ B2' X = 0`` — which both of the paper's own
examples fail (scalar: the roots are ``X = −2`` and ``X = −4``;
pursuit–evasion: ``I + 2X² = 0`` has no real solution).  It is therefore a
warning, not an error: the report lists it and the package goes on.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

from .formatting import format_list, format_matrix
from .game import Game
from .riccati import (
    GARE_RTOL,
    P_COND_MAX,
    PSD_RTOL,
    SaddlePoint,
    saddle_point,
    sign_function_care,
    weight_difference,
)
from .riccati import scaled_norm as norm

__all__ = [
    "Check",
    "WellPosednessReport",
    "pbh_observable",
    "pbh_stabilisable",
    "thm2_solutions",
    "well_posedness",
]

#: Singular values below this fraction of a PBH matrix's norm count as zero (rank deficiency).
RANK_RTOL = 1e-9
#: A mode of ``A`` whose real part is above ``−this · ‖A‖`` counts as not stable (it must be controllable).
MARGINAL_RTOL = 1e-12
#: Floating-point work of the candidates of Thm 2's enumeration (each an ``n × n`` condition number,
#: inverse and residual, about ``10 n³``): at large ``n`` the search stops there and says it is incomplete.
THM2_WORK = 5e9
#: Above this many states the invariant subspaces of the Thm 2 Hamiltonian are not
#: enumerated (``C(2n, n)`` subsets, each O(n³)); only its stable and unstable ones are
#: tried (:func:`_thm2_extreme_solutions`).
THM2_ENUMERATE_MAX_N = 40
#: Up to this n the PBH tests take one rank decision (an SVD) per eigenvalue; above, one
#: eigendecomposition with left eigenvectors serves them all (``O(n³)`` instead of ``O(n⁴)``).
PBH_DIRECT_MAX_N = 60
#: Condition number of the Hamiltonian's eigenvectors (or of the basis ``V1`` of a subspace) above
#: which they are not trusted: the Hamiltonian is treated as defective, the subspace skipped.
EIGENVECTOR_COND_MAX = 1e10
#: A candidate ``X`` of Thm 2's equation is a real solution when its imaginary part and its
#: residual are below this, relative to its size and to the size of the equation's terms.
THM2_RTOL = 1e-7
#: Two solutions within this (relative) are the same one.
SAME_SOLUTION_RTOL = 1e-8
#: Eigenvalues within this of their conjugates (relative to the Hamiltonian's size) close a subset
#: under conjugation.
CONJUGATE_RTOL = 1e-9


@dataclass(frozen=True)
class Check:
    """One named assumption of the theory, with its verdict.

    Attributes
    ----------
    name : str
        The check's name (see :func:`well_posedness`).
    passed : bool
        Whether the game meets it.
    detail : str
        What was found (eigenvalues, residual, condition number).
    severity : {"error", "warning"}
        ``"error"``: the theory needs it; ``"warning"``: reported only.
    """

    name: str
    passed: bool
    detail: str
    severity: str = "error"

    def to_dict(self) -> dict[str, Any]:
        """The verdict, severity and detail (the name is the key of the report's dictionary).

        Returns
        -------
        dict
        """
        return {"passed": self.passed, "severity": self.severity, "detail": self.detail}


@dataclass(frozen=True, eq=False)
class WellPosednessReport:
    """Every assumption the theory needs, checked for one game.

    ``ok`` is true when every check of severity ``"error"`` passes; failed
    ``"warning"`` checks (Thm 2's hypothesis, which both paper examples fail)
    are listed in ``warnings``.  ``report[name]`` is the check of that name.

    Attributes
    ----------
    checks : tuple of Check
        Every check, in the order :func:`well_posedness` runs them.
    saddle : SaddlePoint
        The saddle point the checks are about.
    """

    checks: tuple[Check, ...]
    saddle: SaddlePoint

    @property
    def ok(self) -> bool:
        """Whether every check of severity ``"error"`` passes."""
        return all(c.passed for c in self.checks if c.severity == "error")

    @property
    def warnings(self) -> tuple[Check, ...]:
        """The failed checks of severity ``"warning"``."""
        return tuple(c for c in self.checks if not c.passed and c.severity == "warning")

    def __getitem__(self, name: str) -> Check:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """The saddle point and every check, as JSON-ready values.

        Returns
        -------
        dict
            ``ok``, the saddle point's matrices as nested lists, ``checks``
            (name → passed), ``details`` (name → :meth:`Check.to_dict`) and
            the names of the failed ``warnings``.
        """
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

    @property
    def verdict(self) -> str:
        """``"well posed"`` or ``"NOT well posed"``, with the failed warnings named."""
        verdict = "well posed" if self.ok else "NOT well posed"
        if self.warnings:
            verdict += f" (warnings: {', '.join(c.name for c in self.warnings)})"
        return verdict

    def format_checks(self) -> str:
        """One line a check: ``[pass]``, ``[WARN]`` or ``[FAIL]``, its name and detail.

        Returns
        -------
        str
        """
        lines = []
        for c in self.checks:
            mark = "pass" if c.passed else ("WARN" if c.severity == "warning" else "FAIL")
            lines.append(f"  [{mark}] {c.name}: {c.detail}")
        return "\n".join(lines)

    def format(self) -> str:
        """The saddle point (``P``, ``J*``, gains), every check and the verdict, as text.

        Returns
        -------
        str
        """
        s = self.saddle
        return "\n".join(
            [
                "P (GARE solution):",
                format_matrix(s.P),
                f"J* = tr(P G G') = {s.J_star:.10g}",
                "K1 = R1^-1 B1' P:",
                format_matrix(s.K1),
                "K2 = R2^-1 B2' P:",
                format_matrix(s.K2),
                "well-posedness checks:",
                self.format_checks(),
                f"verdict: {self.verdict}",
            ]
        )


def _unit(M: np.ndarray) -> np.ndarray:
    """``M`` divided by its largest entry: rank tests then see blocks of equal weight."""
    m = float(np.max(np.abs(M)))
    return M / m if m > 0 else M


def _rank_deficient(M: np.ndarray, n: int) -> bool:
    return np.linalg.matrix_rank(M, tol=RANK_RTOL * (norm(M) or 1.0)) < n


def _eigenspace_deficient(A: np.ndarray, M: np.ndarray, lams: np.ndarray, left: bool) -> list[complex]:
    """The eigenvalues among ``lams`` whose (left) eigenspace has a vector ``w`` with ``w* M = 0``.

    The PBH rank test of :func:`_rank_deficient` costs an SVD of an ``n × 2n`` matrix per
    eigenvalue, ``O(n⁴)`` in all; this is the same test by one eigendecomposition: ``[A − λI, M]``
    loses rank exactly when a left eigenvector of ``λ`` is orthogonal to ``M``'s columns.
    Eigenvalues within ``RANK_RTOL · ‖A‖`` form one cluster, whose eigenspace is the numerical
    range of its eigenvectors (so a repeated or defective eigenvalue is tested on its whole
    geometric eigenspace).
    """
    import scipy.linalg as sla

    n = A.shape[0]
    An, Mn = _unit(A), _unit(M)
    if left:
        w, V = sla.eig(An, left=True, right=False)
    else:  # right eigenvectors of A are the left ones of A'; the test is then on M's rows
        w, V = sla.eig(An.T, left=True, right=False)
        Mn = Mn.T
    scale = float(np.max(np.abs(A))) or 1.0
    tol = RANK_RTOL * max(1.0, float(np.max(np.abs(w))))
    bad: list[complex] = []
    seen = np.zeros(n, dtype=bool)
    wanted = np.asarray(lams) / scale
    for i in range(n):
        if seen[i]:
            continue
        cluster = np.abs(w - w[i]) <= max(tol, 1e3 * RANK_RTOL * abs(w[i]))
        seen |= cluster
        members = int(np.sum(np.abs(wanted - w[i]) <= max(tol, 1e3 * RANK_RTOL * abs(w[i]))))
        if not members:
            continue
        U, sv, _ = np.linalg.svd(V[:, cluster], full_matrices=False)
        basis = U[:, sv > RANK_RTOL * sv[0]]
        # Some combination of the eigenspace is orthogonal to every column of M.
        proj = basis.conj().T @ Mn
        r = basis.shape[1]
        s_min = np.linalg.svd(proj, compute_uv=False)
        if proj.shape[1] < r or s_min[min(r, len(s_min)) - 1] <= RANK_RTOL * max(1.0, float(np.max(s_min))):
            bad += [complex(w[i] * scale)] * members  # as often as the direct test lists it
    return bad


def pbh_stabilisable(A: np.ndarray, B: np.ndarray) -> tuple[bool, str]:
    """The PBH test of stabilisability: every mode of ``A`` with ``Re λ >= 0`` is controllable from ``B``.

    Up to ``n =`` :data:`PBH_DIRECT_MAX_N` the rank of ``[A − λI, B]`` is decided by an SVD at
    each such eigenvalue; above, by one eigendecomposition with left eigenvectors.

    Parameters
    ----------
    A : numpy.ndarray
        ``n × n``.
    B : numpy.ndarray
        ``n × m``.

    Returns
    -------
    (bool, str)
        Whether the pair is stabilisable, and the uncontrollable modes if not.
    """
    # Rank of [A - λI, B] is unchanged by scaling either block; scaled to equal weight,
    # a game with A ~ 1e300 and B ~ 1e150 is tested as reliably as the paper's.
    n = A.shape[0]
    lams = np.linalg.eigvals(A)
    unstable = lams[lams.real >= -MARGINAL_RTOL * (norm(A) or 1.0)]
    if n > PBH_DIRECT_MAX_N:
        bad = _eigenspace_deficient(A, B, unstable, left=True)
    else:
        bad = [
            lam for lam in unstable if _rank_deficient(np.hstack([_unit(A - lam * np.eye(n)), _unit(B)]), n)
        ]
    if bad:
        return False, f"uncontrollable mode(s) with Re >= 0: {_fmt_eigs(bad)}"
    return True, "every mode with Re >= 0 is controllable from u1 (PBH test)"


def pbh_observable(A: np.ndarray, C: np.ndarray) -> tuple[bool, str]:
    """The PBH test of observability: no eigenvector of ``A`` lies in the kernel of ``C``.

    Decided as in :func:`pbh_stabilisable`, at every eigenvalue.

    Parameters
    ----------
    A : numpy.ndarray
        ``n × n``.
    C : numpy.ndarray
        ``p × n``.

    Returns
    -------
    (bool, str)
        Whether ``(A, C)`` is observable, and the unobservable modes if not.
    """
    n = A.shape[0]
    lams = np.linalg.eigvals(A)
    if n > PBH_DIRECT_MAX_N:
        bad = _eigenspace_deficient(A, C, lams, left=False)
    else:
        bad = [lam for lam in lams if _rank_deficient(np.vstack([_unit(A - lam * np.eye(n)), _unit(C)]), n)]
    if bad:
        return False, f"unobservable mode(s) from Q^1/2: {_fmt_eigs(bad)}"
    return True, "every mode of A is observable through Q^1/2 (PBH test)"


def _fmt_eigs(vals, by_real_part: bool = False) -> str:
    """The values as text; ``by_real_part`` puts the largest real part first (what decides stability)."""
    vals = [complex(v) for v in vals]
    if by_real_part:
        vals.sort(key=lambda v: (-v.real, -v.imag))
    out = []
    for v in vals:
        v = complex(v)
        out.append(f"{v.real:.6g}" if abs(v.imag) < 1e-12 else f"{v.real:.6g}{v.imag:+.6g}j")
    return format_list(out)


def thm2_solutions(game: Game, max_subsets: int = 5000) -> tuple[list[np.ndarray], bool]:
    """All real symmetric solutions X of ``A'X + XA + Q + X B2R2⁻¹B2' X = 0``.

    The solutions are built from the n-dimensional invariant subspaces of
    the Hamiltonian ``[[A, S], [-Q, -A']]``, ``S = B2 R2⁻¹ B2'``, one subset
    of its eigenvalues at a time.  When that enumeration is cut short, the solutions of the
    stable and the unstable invariant subspace are added (the stabilising solution is the
    PSD one whenever ``A`` is stable and a PSD solution exists); above
    :data:`THM2_ENUMERATE_MAX_N` states only those two are tried.

    Parameters
    ----------
    game : Game
        The game.
    max_subsets : int
        Subsets of eigenvalues tried at most (there are ``C(2n, n)``).

    Returns
    -------
    solutions : list of numpy.ndarray
        The distinct real symmetric solutions found.
    complete : bool
        False when the enumeration was cut at ``max_subsets`` (or at the candidates
        :data:`THM2_WORK` allows) or not run, or the
        Hamiltonian is defective (then some solutions may be missing).

    Examples
    --------
    >>> from model import load_game
    >>> from model.wellposedness import thm2_solutions
    >>> sols, complete = thm2_solutions(load_game("examples/scalar.toml"))
    >>> sorted(round(float(X[0, 0]), 6) for X in sols), complete
    ([-4.0, -2.0], True)
    """
    A, Q, n = game.A, game.Q, game.n
    S = game.B2 @ np.linalg.solve(game.R2, game.B2.T)
    scale = max(norm(A), norm(Q), norm(S)) or 1.0
    H = np.block([[A, S], [-Q, -A.T]])
    if n > THM2_ENUMERATE_MAX_N:
        return _thm2_extreme_solutions(A, S, Q, scale, np.linalg.eigvals(H)), False
    vals, vecs = np.linalg.eig(H)
    complete = np.linalg.cond(vecs) < EIGENVECTOR_COND_MAX
    sols: list[np.ndarray] = []
    tried, max_tried = 0, max(1, int(THM2_WORK / (10.0 * n**3)))
    for count, idx in enumerate(itertools.combinations(range(2 * n), n)):
        if count >= max_subsets:
            complete = False
            break
        chosen = vals[list(idx)]
        # A real solution needs a conjugation-closed set of eigenvalues.
        if not np.allclose(
            np.sort_complex(chosen), np.sort_complex(chosen.conj()), atol=CONJUGATE_RTOL * scale
        ):
            continue
        if tried >= max_tried:
            complete = False  # the work bound: each candidate costs O(n³)
            break
        tried += 1
        V = vecs[:, list(idx)]
        V1, V2 = V[:n], V[n:]
        if np.linalg.cond(V1) > EIGENVECTOR_COND_MAX:
            continue
        X = V2 @ np.linalg.inv(V1)
        if np.max(np.abs(X.imag)) > THM2_RTOL * max(1.0, np.max(np.abs(X.real))):
            continue
        X = X.real
        X = 0.5 * (X + X.T)
        if _thm2_solves(A, S, Q, scale, X):
            _add_new(sols, X)
    if not complete:
        for X in _thm2_extreme_solutions(A, S, Q, scale, vals):
            _add_new(sols, X)
    return sols, bool(complete)


def _thm2_solves(A: np.ndarray, S: np.ndarray, Q: np.ndarray, scale: float, X: np.ndarray) -> bool:
    """Whether ``X`` solves ``A'X + XA + Q + XSX = 0`` to rounding (relative to the terms' size)."""
    res = A.T @ X + X @ A + Q + X @ S @ X
    return bool(norm(res) <= THM2_RTOL * max(scale, norm(X) * norm(X) * norm(S)))


def _add_new(sols: list[np.ndarray], X: np.ndarray) -> None:
    """Append ``X`` to ``sols`` unless it is one of them (to :data:`SAME_SOLUTION_RTOL`)."""
    if not any(np.allclose(X, Y, atol=SAME_SOLUTION_RTOL * (norm(Y) or 1.0)) for Y in sols):
        sols.append(X)


def _thm2_extreme_solutions(
    A: np.ndarray, S: np.ndarray, Q: np.ndarray, scale: float, eigenvalues: np.ndarray
) -> list[np.ndarray]:
    """The stabilising and anti-stabilising solutions of ``A'X + XA + Q + XSX = 0`` that exist.

    They are the solutions of the stable and the unstable invariant subspace of the
    Hamiltonian (:func:`~model.riccati.sign_function_care` with ``−S``; the anti-stabilising
    one is ``−Y`` with ``Y`` the stabilising solution for ``−A``), and the PSD solution that
    Thm 2 asks for, when ``A`` is stable, is the stabilising one.  Each is kept only if its
    residual is at rounding level.  ``eigenvalues`` are the Hamiltonian's: with one on the
    imaginary axis neither subspace has dimension n (the pursuit-evasion example), and the
    sign iteration is not tried.
    """
    sols: list[np.ndarray] = []
    if np.min(np.abs(eigenvalues.real)) <= CONJUGATE_RTOL * scale:
        return sols
    for sign in (1.0, -1.0):
        try:
            with np.errstate(all="ignore"):
                X = sign * sign_function_care(sign * A, -S, Q)
        except (ArithmeticError, np.linalg.LinAlgError, ValueError):
            continue
        if np.all(np.isfinite(X)) and _thm2_solves(A, S, Q, scale, X):
            _add_new(sols, X)
    return sols


def well_posedness(game: Game) -> WellPosednessReport:
    """Check every assumption of the theory for ``game``.

    The checks, by name: ``stabilisable_A_B1`` and ``observable_A_Qhalf``
    (Assumption 1), ``gare_residual``, ``gare_psd``, ``gare_stabilising``,
    ``P_invertible``, ``A_tilde_hurwitz``, and ``thm2_hypothesis`` (a
    negative semidefinite ``P̃11``; severity ``"warning"``, because both of the
    paper's examples fail it).

    Parameters
    ----------
    game : Game
        The game.

    Returns
    -------
    WellPosednessReport
        Every check, and the saddle point.

    Raises
    ------
    GameError
        If the GARE has no stabilising PSD solution: without ``P`` nothing else
        can be computed.
    """
    s = saddle_point(game)
    checks: list[Check] = []
    ok, detail = pbh_stabilisable(game.A, game.B1)
    checks.append(Check("stabilisable_A_B1", ok, detail))
    w, V = np.linalg.eigh(game.Q)
    Qh = V @ np.diag(np.sqrt(np.clip(w, 0.0, None))) @ V.T
    ok, detail = pbh_observable(game.A, Qh)
    checks.append(Check("observable_A_Qhalf", ok, detail))
    checks.append(
        Check(
            "gare_residual",
            s.gare_residual <= GARE_RTOL,
            f"relative residual {s.gare_residual:.3g} (tolerance {GARE_RTOL:g})",
        )
    )
    eig_p = np.linalg.eigvalsh(s.P)
    checks.append(
        Check(
            "gare_psd",
            bool(eig_p.min() >= -PSD_RTOL * max(1.0, eig_p.max())),
            f"eigenvalues of P: {_fmt_eigs(eig_p)}",
        )
    )
    cl = np.linalg.eigvals(game.A - weight_difference(game) @ s.P)
    checks.append(
        Check(
            "gare_stabilising",
            bool(cl.real.max() < 0),
            f"eigenvalues of A - (B1R1^-1B1' - B2R2^-1B2')P, largest real part first: "
            f"{_fmt_eigs(cl, by_real_part=True)}",
        )
    )
    cond = float(np.linalg.cond(s.P))
    checks.append(Check("P_invertible", bool(cond < P_COND_MAX), f"condition number of P: {cond:.6g}"))
    sols, complete = thm2_solutions(game)
    psd = [X for X in sols if np.linalg.eigvalsh(X).min() >= -PSD_RTOL * max(1.0, np.abs(X).max())]
    if psd:
        detail = (
            f"P11~ = -X with X >= 0 solving A'X + XA + Q + X B2R2^-1B2' X = 0 exists "
            f"(eigenvalues of X: {_fmt_eigs(np.linalg.eigvalsh(psd[0]))})"
        )
    elif sols:
        detail = (
            "no negative semidefinite P11~: the real solutions X of "
            "A'X + XA + Q + X B2R2^-1B2' X = 0 have eigenvalues "
            + "; ".join(_fmt_eigs(np.linalg.eigvalsh(X)) for X in sols[:4])
            + " (X must be >= 0); Thm 2's guarantee does not apply"
        )
    elif complete:
        detail = (
            "no real symmetric solution of A'X + XA + Q + X B2R2^-1B2' X = 0; "
            "Thm 2's guarantee does not apply"
        )
    else:
        detail = (
            "no real symmetric solution of A'X + XA + Q + X B2R2^-1B2' X = 0 found (an incomplete search: "
            "its Hamiltonian is defective or large); Thm 2's guarantee is not established"
        )
    if sols and not complete and not psd:
        detail += " (the search for solutions was incomplete)"
    checks.append(Check("thm2_hypothesis", bool(psd), detail, severity="warning"))
    at = np.linalg.eigvals(s.A_tilde)
    checks.append(
        Check(
            "A_tilde_hurwitz",
            bool(at.real.max() < 0),
            f"eigenvalues of A~ = A - P^-1 Lambda1 + P^-1 Lambda2, largest real part first: "
            f"{_fmt_eigs(at, by_real_part=True)}",
        )
    )
    return WellPosednessReport(checks=tuple(checks), saddle=s)
