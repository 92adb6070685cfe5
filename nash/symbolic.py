"""The symbolic side of the cost graphs: expressions, graph sizes and C code.

:func:`symbolic_expressions` and :func:`expression_string` give the SX
expressions of the costs and their partials in the symbols ``p``, ``q``
(a backend's MX graph, such as the truncated series' from n = 3, expanded
into scalar expressions); :func:`graph_stats` the size of every cost
Function of a backend, as built; :func:`export_c_code` writes them as C
through CasADi's code generator, so that they run without Python (a shared
library built from the file loads back with ``casadi.external``).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from model import DEFAULT_TRUNCATION, Game, OptionError, cost_model
from model.formatting import backend_label

from .names import MAX_PRINT_TRUNCATION

__all__ = [
    "EXPRESSION_NAMES",
    "MAX_PRINT_TRUNCATION",
    "CodegenError",
    "FunctionStats",
    "GraphStats",
    "export_c_code",
    "expression_string",
    "graph_stats",
    "symbolic_expressions",
]


#: The expressions :func:`symbolic_expressions` returns.
EXPRESSION_NAMES: tuple[str, ...] = ("J1", "J2", "dJ1_dp", "dJ1_dq", "dJ2_dp", "dJ2_dq")


class CodegenError(OptionError):
    """C code could not be written to the requested directory."""


@dataclass(frozen=True)
class FunctionStats:
    """Size of one CasADi Function's graph.

    Attributes
    ----------
    name : str
        The Function's name.
    symbol : str
        ``"SX"`` or ``"MX"``: the type of the graph, which the two counts below are of.
    n_nodes : int
        Nodes of the graph (``Function.n_nodes()``): scalar operations in SX, matrix
        operations in MX.
    n_instructions : int
        Instructions of the evaluation algorithm (``Function.n_instructions()``).
    n_free : int
        Free symbols, i.e. symbols that are not inputs (``len(Function.free_sx())``);
        0 for every Function of a :class:`model.CostModel`.
    symbols : tuple of str
        The inputs the outputs depend on (``Function.which_depends``).
    """

    name: str
    symbol: str
    n_nodes: int
    n_instructions: int
    n_free: int
    symbols: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """The graph type, sizes and symbols (the name is the key of :meth:`GraphStats.to_dict`'s entry).

        Returns
        -------
        dict
        """
        return {
            "symbol": self.symbol,
            "n_nodes": self.n_nodes,
            "n_instructions": self.n_instructions,
            "n_free": self.n_free,
            "symbols": list(self.symbols),
        }


@dataclass(frozen=True, eq=False)
class GraphStats:
    """Graph sizes of the cost Functions of one backend.

    Attributes
    ----------
    sigma : str
        ``"exact"`` or ``"truncated"``.
    truncation : int or None
        ``t_p`` (None for exact).
    build_time_s : float
        Time the :class:`model.CostModel` took to build its first-order graphs.
    functions : dict of str to FunctionStats
        ``J1, J2, grad_J1, grad_J2, hess_J1, hess_J2``.
    """

    sigma: str
    truncation: int | None
    build_time_s: float
    functions: dict[str, FunctionStats]

    def __getitem__(self, name: str) -> FunctionStats:
        return self.functions[name]

    @property
    def label(self) -> str:
        """``"exact"`` or ``"truncated(t_p=25)"``: the backend's name, with ``t_p`` for the truncated one."""
        return backend_label(self.sigma, self.truncation)

    def format(self) -> str:
        """One line: every Function's nodes / instructions, with the graph's type (SX or MX).

        Returns
        -------
        str
        """
        kinds = sorted({f.symbol for f in self.functions.values()})
        parts = [f"{name} {f.n_nodes}/{f.n_instructions}" for name, f in self.functions.items()]
        return f"  {self.label:<20}{'/'.join(kinds)}: " + ", ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        """The backend, build time and each Function's sizes, as JSON-ready values.

        Returns
        -------
        dict
        """
        return {
            "sigma": self.sigma,
            "truncation": self.truncation,
            "build_time_s": self.build_time_s,
            "functions": {k: v.to_dict() for k, v in self.functions.items()},
        }


def scalar_backend(sigma: str) -> str:
    """The backend whose graph stands for ``sigma``'s in expressions and C code: the exact backend's
    graph holds a numeric LU node, so they come from the symbolic solve
    (:class:`model.sigma.SymbolicExactSigma`, the same equation, small n only); the others' own
    graphs serve (an MX one expanded by :func:`scalar_function` for expressions)."""
    return "exact-symbolic" if sigma == "exact" else sigma


def scalar_function(f: ca.Function) -> ca.Function:
    """``f`` as an SX Function: itself, or its MX graph expanded (``Function.expand``).

    Expansion writes every matrix operation of an MX graph (the truncated series' products
    from n = 3) as its scalar operations; a numeric node that has no scalar form (the
    structured backend's Callback) stays one call node in the SX graph.

    Parameters
    ----------
    f : casadi.Function
        A cost Function.

    Returns
    -------
    casadi.Function
        An ``SXFunction`` with the same inputs, outputs and values.
    """
    return f if f.is_a("SXFunction") else f.expand()


def symbolic_expressions(game: Game, sigma: str = "exact", truncation: int | None = None) -> dict[str, ca.SX]:
    """The SX expressions of the costs and their partials, in the symbols ``p``, ``q``.

    Parameters
    ----------
    game : Game
        The game.
    sigma : {"exact", "truncated"}
        Σ∞ backend (``"exact"``: its symbolic form, see ``scalar_backend``).
    truncation : int, optional
        ``t_p`` for ``"truncated"`` (default 400).

    Returns
    -------
    dict of str to casadi.SX
        Keys ``"p"``, ``"q"`` (the symbols) and :data:`EXPRESSION_NAMES`.

    Raises
    ------
    OptionError
        Unknown backend or invalid truncation.
    """
    cm = cost_model(game, scalar_backend(sigma), truncation)
    J1, J2, grad_J1, grad_J2 = (scalar_function(f) for f in (cm.J1, cm.J2, cm.grad_J1, cm.grad_J2))
    p, q, _ = J1.sx_in()
    theta = ca.DM(cm.theta)
    out: dict[str, ca.SX] = {"p": p, "q": q}
    # Evaluating an SX Function on its own input symbols returns its expression;
    # the game's cost parameters theta enter as numbers.
    out["J1"] = J1(p, q, theta)
    out["J2"] = J2(p, q, theta)
    out["dJ1_dp"], out["dJ1_dq"] = grad_J1(p, q, theta)
    out["dJ2_dp"], out["dJ2_dq"] = grad_J2(p, q, theta)
    return out


def expression_string(
    game: Game,
    which: str = "J1",
    sigma: str = "exact",
    truncation: int | None = None,
    max_truncation: int = MAX_PRINT_TRUNCATION,
) -> str:
    """CasADi's printout of one expression (shared subexpressions as ``@k``).

    Parameters
    ----------
    game : Game
        The game.
    which : str
        One of :data:`EXPRESSION_NAMES`.
    sigma : {"exact", "truncated"}
        Σ∞ backend.
    truncation : int, optional
        ``t_p`` for ``"truncated"``; at most ``max_truncation``.
    max_truncation : int
        Printing limit for the truncated backend (default 5).

    Returns
    -------
    str
        Numbers appear with CasADi's printing precision (6 significant digits).

    Raises
    ------
    OptionError
        Unknown ``which``, backend, or a truncation above the printing limit
        (for the size of such a graph use :func:`graph_stats`).
    """
    if which not in EXPRESSION_NAMES:
        raise OptionError(f"which must be one of {list(EXPRESSION_NAMES)}, got {which!r}")
    if sigma == "truncated":
        t = DEFAULT_TRUNCATION if truncation is None else truncation
        if isinstance(t, (int, np.integer)) and not isinstance(t, bool) and t > max_truncation:
            raise OptionError(
                f"expressions of the truncated backend are printed for t_p <= {max_truncation}, "
                f"got t_p = {t} (the string grows linearly in t_p); use graph_stats or export_c_code"
            )
    return str(symbolic_expressions(game, sigma, truncation)[which])


def _function_stats(f: ca.Function) -> FunctionStats:
    # Dependence from the structural Jacobian: no re-expansion of a large graph, which makes
    # which_depends slow on the large ones.
    used = tuple(
        name
        for i, name in enumerate(f.name_in())
        if any(f.jac_sparsity(o, i).nnz() > 0 for o in range(f.n_out()))
    )
    return FunctionStats(
        name=f.name(),
        symbol="SX" if f.is_a("SXFunction") else "MX",
        n_nodes=int(f.n_nodes()),
        n_instructions=int(f.n_instructions()),
        n_free=len(f.free_sx() if f.is_a("SXFunction") else f.free_mx()),
        symbols=used,
    )


def graph_stats(game: Game, sigma: str = "exact", truncation: int | None = None) -> GraphStats:
    """Sizes of the cost, gradient and Hessian graphs of one backend.

    Parameters
    ----------
    game : Game
        The game.
    sigma : {"exact", "truncated"}
        Σ∞ backend.
    truncation : int, optional
        ``t_p`` for ``"truncated"`` (default 400).

    Returns
    -------
    GraphStats

    Raises
    ------
    OptionError
        Unknown backend or invalid truncation.
    """
    cm = cost_model(game, sigma, truncation)
    funcs = (cm.J1, cm.J2, cm.grad_J1, cm.grad_J2, cm.hess_J1, cm.hess_J2)
    return GraphStats(
        sigma=cm.sigma,
        truncation=cm.truncation,
        build_time_s=cm.build_time_s,
        functions={f.name(): _function_stats(f) for f in funcs},
    )


_C_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def export_c_code(
    game: Game,
    directory: str | os.PathLike[str],
    sigma: str = "exact",
    truncation: int | None = None,
    name: str = "ccgame_costs",
) -> list[Path]:
    """Write the cost, gradient and Hessian Functions as C code (CasADi ``CodeGenerator``).

    Parameters
    ----------
    game : Game
        The game.
    directory : path-like
        Created if missing.
    sigma : {"exact", "truncated"}
        Σ∞ backend (``"exact"``: its symbolic form).
    truncation : int, optional
        ``t_p`` for ``"truncated"`` (default 400).  The C file grows linearly
        in ``t_p``, and an optimising compiler takes long over the paper's
        ``t_p = 400``.
    name : str
        Base name of the files (a C identifier).

    Returns
    -------
    list of Path
        ``[directory/name.c, directory/name.h]``.  The C functions keep the
        Functions' names (``J1``, ``J2``, ``grad_J1``, ``grad_J2``,
        ``hess_J1``, ``hess_J2``) and CasADi's calling convention, so a
        shared library built from the file loads with ``casadi.external``.

    Raises
    ------
    CodegenError
        The directory cannot be created or written (names it and the reason).
    OptionError
        Invalid ``name``, backend or truncation.

    Examples
    --------
    >>> import tempfile
    >>> from model import load_game
    >>> game = load_game("examples/scalar.toml")
    >>> paths = export_c_code(game, tempfile.mkdtemp())
    >>> [path.name for path in paths]
    ['ccgame_costs.c', 'ccgame_costs.h']

    Compiled (``cc -shared -fPIC -O2 -o libcosts.so ccgame_costs.c``), the
    library evaluates the Functions with the game's ``theta``:

    >>> theta = cost_model(game).theta       # (lambda11, lambda12, lambda21, lambda22, c)
    >>> ca.external("grad_J1", "./libcosts.so")(0.3, 0.6, theta)   # doctest: +SKIP
    """
    if not isinstance(name, str) or not _C_NAME.fullmatch(name):
        raise OptionError(f"name must be a C identifier, got {name!r}")
    cm = cost_model(game, scalar_backend(sigma), truncation)
    funcs = (cm.J1, cm.J2, cm.grad_J1, cm.grad_J2, cm.hess_J1, cm.hess_J2)
    path = Path(directory)
    if path.exists() and not path.is_dir():
        raise CodegenError(f"cannot write C code to {str(path)!r}: it exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CodegenError(f"cannot write C code to {str(path)!r}: {exc.strerror or exc}") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise CodegenError(f"cannot write C code to {str(path)!r}: directory is not writable")
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": True})
    for f in funcs:
        cg.add(f)
    try:
        written = Path(cg.generate(str(path) + os.sep))
    except RuntimeError as exc:
        reason = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        raise CodegenError(f"cannot write C code to {str(path)!r}: {reason}") from None
    return [written, written.with_suffix(".h")]
