"""The covariance recursion as a linear map on symmetric matrices.

With ``p``, ``q`` the probabilities that player 1, player 2 does *not*
transmit at a step, the error covariance obeys

    Σ_{k+1} = M ∘ (Φ Σ_k Φ' + W),    M = [[p·1, pq·1], [pq·1, q·1]]

(blocks of ones, ``∘`` the entrywise product): a transmission by player i
zeroes its own error, so each entry survives with the probability that
neither of the errors it couples was reset.  This is the paper's
Prop. 1 written compactly; the paper's three-term form
``Σ_i A_i Σ A_i' + G(p, q)`` expands to the same matrix.

The steady state solves the generalised Stein equation
``Σ∞ = L(Σ∞) + M ∘ W`` with ``L(X) = M ∘ (Φ X Φ')``.  ``L`` maps symmetric
matrices to symmetric matrices, so every computation here works on the
``N(N+1)/2`` lower-triangular entries (``vech``, ``N = 2n``): the operator is
the matrix ``diag(vech M) T`` with the constant ``T`` (``vech(Φ X Φ') = T
vech X``) built once from ``Φ``.  ``L`` is completely positive (``M ⪰ 0``
for ``p, q ∈ [0, 1]``), so its spectral radius is attained on a positive
semidefinite eigenvector.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .cache import memoized
from .discretization import ErrorModel

__all__ = [
    "mask",
    "mask_vech",
    "steady_state_covariance",
    "stein_matrix",
    "stein_reduced",
    "tri_indices",
    "unvech",
    "unvech_index",
    "unvech_symbolic",
    "vech",
]


def mask(p: Any, q: Any, n: int) -> Any:
    """The Hadamard mask ``M(p, q)`` (numpy for numbers, CasADi for symbols).

    Parameters
    ----------
    p, q : float or casadi.SX or casadi.MX
        The probabilities that player 1, player 2 does not transmit.
    n : int
        Dimension of the plant state.

    Returns
    -------
    numpy.ndarray or casadi.SX or casadi.MX
        ``[[p·1, pq·1], [pq·1, q·1]]``, 2n×2n, of the type of the arguments.

    Examples
    --------
    >>> from model.stein import mask
    >>> mask(0.5, 0.2, 1)
    array([[0.5, 0.1],
           [0.1, 0.2]])
    """
    if isinstance(p, (ca.SX, ca.MX)) or isinstance(q, (ca.SX, ca.MX)):
        one = ca.DM.ones(n, n)
        return ca.vertcat(ca.horzcat(p * one, p * q * one), ca.horzcat(p * q * one, q * one))
    one = np.ones((n, n))
    return np.block([[p * one, p * q * one], [p * q * one, q * one]])


@memoized(16)
def tri_indices(N: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of the lower triangle of an N×N matrix, in ``vech`` order.

    Parameters
    ----------
    N : int
        The matrix's size.

    Returns
    -------
    rows, cols : numpy.ndarray
        Read-only index arrays of length ``N(N+1)/2``.
    """
    rows, cols = np.tril_indices(N)
    rows.setflags(write=False)
    cols.setflags(write=False)
    return rows, cols


def _vech_maps(N: int) -> tuple[np.ndarray, np.ndarray]:
    """Elimination ``E`` (vech = E vec) and duplication ``D`` (vec = D vech)."""
    rows, cols = tri_indices(N)
    k = len(rows)
    E = np.zeros((k, N * N))
    D = np.zeros((N * N, k))
    index = {}
    for a, (i, j) in enumerate(zip(rows, cols)):
        E[a, i * N + j] = 1.0
        index[(i, j)] = a
    for i in range(N):
        for j in range(N):
            D[i * N + j, index[(max(i, j), min(i, j))]] = 1.0
    return E, D


def stein_reduced(Phi: np.ndarray) -> np.ndarray:
    """``T`` with ``vech(Φ X Φ') = T vech(X)`` for symmetric ``X``.

    Parameters
    ----------
    Phi : numpy.ndarray
        N×N.

    Returns
    -------
    numpy.ndarray
        ``T``, square of size ``N(N+1)/2``.
    """
    N = Phi.shape[0]
    E, D = _vech_maps(N)
    return E @ np.kron(Phi, Phi) @ D


def stein_matrix(model: ErrorModel) -> np.ndarray:
    """:func:`stein_reduced` of ``model.Phi``, computed once per error model.

    Parameters
    ----------
    model : ErrorModel
        The discretised error model.

    Returns
    -------
    numpy.ndarray
        ``T``, read-only, kept on ``model``.
    """
    T = model.__dict__.get("_stein_T")
    if T is None:
        T = stein_reduced(model.Phi)
        T.setflags(write=False)
        # The error model is frozen; T is derived data and is kept on it.
        object.__setattr__(model, "_stein_T", T)
    return T


def vech(X: np.ndarray) -> np.ndarray:
    """The lower-triangular entries of ``X`` (row by row).

    Parameters
    ----------
    X : numpy.ndarray
        A square matrix.

    Returns
    -------
    numpy.ndarray
        Its ``N(N+1)/2`` entries on and below the diagonal.
    """
    rows, cols = tri_indices(X.shape[0])
    return np.asarray(X)[rows, cols]


def unvech(v: np.ndarray, N: int) -> np.ndarray:
    """The symmetric N×N matrix whose ``vech`` is ``v``.

    Parameters
    ----------
    v : numpy.ndarray
        ``N(N+1)/2`` entries, in :func:`vech` order.
    N : int
        The matrix's size.

    Returns
    -------
    numpy.ndarray
        The symmetric matrix.

    Examples
    --------
    >>> from model.stein import unvech, vech
    >>> unvech(vech(np.array([[1.0, 2.0], [2.0, 3.0]])), 2)
    array([[1., 2.],
           [2., 3.]])
    """
    rows, cols = tri_indices(N)
    S = np.zeros((N, N))
    S[rows, cols] = v
    S[cols, rows] = v
    return S


def unvech_index(N: int) -> list[int]:
    """For each entry of an N×N matrix, column-major, its position in ``vech``.

    Parameters
    ----------
    N : int
        The matrix's size.

    Returns
    -------
    list of int
        ``N²`` positions, so that ``v[unvech_index(N)]`` reshaped to N×N is the
        symmetric matrix whose ``vech`` is ``v``.
    """
    rows, cols = tri_indices(N)
    pos = np.empty((N, N), dtype=int)
    pos[rows, cols] = np.arange(len(rows))
    pos[cols, rows] = pos[rows, cols]
    return pos.ravel(order="F").tolist()


def unvech_symbolic(v: Any, N: int) -> Any:
    """:func:`unvech` for a symbolic vector, SX or MX.

    Parameters
    ----------
    v : casadi.SX or casadi.MX
        ``N(N+1)/2`` entries, in :func:`vech` order.
    N : int
        The matrix's size.

    Returns
    -------
    casadi.SX or casadi.MX
        The symmetric N×N matrix, of the type of ``v``: in an SX graph its entries are the
        entries of ``v`` themselves, in an MX graph one indexing node.
    """
    return ca.reshape(v[unvech_index(N)], N, N)


@memoized(16)
def mask_kind(n: int) -> np.ndarray:
    """Per vech entry: 0 in the (1,1) block (``p``), 1 in the (2,2) block (``q``), 2 off-diagonal (``pq``)."""
    rows, cols = tri_indices(2 * n)
    kind = np.where((rows < n) & (cols < n), 0, np.where((rows >= n) & (cols >= n), 1, 2))
    kind.setflags(write=False)
    return kind


def mask_vech(p: Any, q: Any, n: int) -> Any:
    """``vech M(p, q)`` (numpy for numbers, CasADi for symbols).

    Parameters
    ----------
    p, q : float or casadi.SX or casadi.MX
        The probabilities that player 1, player 2 does not transmit.
    n : int
        Dimension of the plant state.

    Returns
    -------
    numpy.ndarray or casadi.SX or casadi.MX
        The ``n(2n+1)`` entries of :func:`mask` in :func:`vech` order.
    """
    if isinstance(p, (ca.SX, ca.MX)) or isinstance(q, (ca.SX, ca.MX)):
        values = (p, q, p * q)
        return ca.vertcat(*[values[k] for k in mask_kind(n)])
    return np.array([p, q, p * q], dtype=float)[mask_kind(n)]


def steady_state_covariance(model: ErrorModel, p: float, q: float) -> np.ndarray:
    """Σ∞(p, q) by a dense numeric solve (no CasADi); meaningful only where ρ(p, q) < 1.

    Solves ``(I − diag(vech M) T) vech Σ = vech(M ∘ W)``: outside the
    admissible set the solve still returns a (meaningless) matrix, so check
    :func:`~model.spectral_radius` first.

    Parameters
    ----------
    model : ErrorModel
        The discretised error model.
    p, q : float
        The players' probabilities.

    Returns
    -------
    numpy.ndarray
        Σ∞, 2n×2n, symmetric.
    """
    T = stein_matrix(model)
    m = mask_vech(float(p), float(q), model.n)
    v = np.linalg.solve(np.eye(len(m)) - m[:, None] * T, m * vech(model.W))
    return unvech(v, 2 * model.n)
