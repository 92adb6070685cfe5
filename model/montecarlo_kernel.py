"""The compiled step loop of the Monte Carlo (:mod:`model.montecarlo_blocks`): numba, imported on the first block.

One call of :func:`advance` takes every pair of a batch and every path of a block through a chunk of
steps whose random numbers numpy has drawn (``ξ ~ N(0, I)`` and, for Bernoulli players, uniforms
``u``).  Per step, pair and path:

    w = R ξ,   e⁻ = Φ e + w,   player i transmits (its block of e⁻ zeroed) when
    Bernoulli: u_i ≥ p_i;  periodic: step ≡ offset_i (mod period_i);  threshold: e_i⁻' S_i e_i⁻ ≥ δ_i²,

and over the measured steps the sums of every entry of ``vech(e e')`` of the post-reset error and of
each player's transmissions accumulate per time batch, pair and path (the driver,
:mod:`model.montecarlo`, forms ``tr(Λ̃ e e')``, the rates and their intervals from them).  ``w`` is
mixed once per step and path and shared by every pair: the common random numbers.

The paths go :data:`TILE` at a time; within a tile every loop over paths is innermost, has constant
bounds and strides and vectorises, and the tile's noise and state stay in cache while the pairs run
through it.  The compiled loop releases the GIL, and a chunk runs on as many threads as this
process tree has CPUs free (:func:`model.parallel.lent_cpus`, at most :data:`MAX_THREADS`, from
``n =`` :data:`THREADS_MIN_N` on), each on a run of whole tiles: the same numbers as on one thread.
``Φ`` and ``R`` are plain arrays, so the loop is compiled once for every ``n``.  The arithmetic is
plain IEEE in a fixed order (no ``fastmath``, no fused multiply-adds): the threshold test compares
the computed quadratic form exactly, and a path's numbers do not depend on the tile size, on the other paths or pairs, or on
the processor the block runs on.

The functions are compiled on their first call and cached on disk (``cache=True``): beside this
file in ``__pycache__``, or where that is not writable in numba's user cache directory, or in
``NUMBA_CACHE_DIR`` when it is set; with no writable directory at all they are compiled in every
process instead.
"""

from __future__ import annotations

import itertools

import numba
import numpy as np

from .montecarlo_blocks import BERNOULLI_CODE, THRESHOLD_CODE, BlockSpec
from .parallel import lent_cpus, run_in_threads

__all__ = ["MAX_THREADS", "THREADS_MIN_N", "TILE", "advance"]

#: Paths advanced together through a chunk of steps (their noise and state stay in cache).
TILE = 128
#: Threads one chunk runs on at most (each takes a run of tiles, while a CPU is free for it).
MAX_THREADS = 8
#: Threads are used from this plant dimension on.  Below it the thread that draws the random
#: numbers, not the loop, sets the pace, and a second loop thread gained nothing (a threshold
#: solve of the formation game on 2 cores, whole process: 4.9 s on one thread and on two at
#: n = 2; 7.3 → 6.1 s at n = 3, 14.4 → 10.3 s at n = 4).
THREADS_MIN_N = 3


def _inlined(fn):
    """``fn`` compiled into its caller (in numba's IR: the caller's arrays of constant shape stay so)."""
    return numba.njit(inline="always")(fn)


def _compiled(fn):
    """``fn`` compiled in nopython mode without the GIL, cached on disk where a cache directory is writable."""
    try:
        return numba.njit(cache=True, nogil=True)(fn)
    except RuntimeError:  # numba finds no writable cache directory: compile in every process instead
        return numba.njit(nogil=True)(fn)


@_inlined
def _load_noise(root, xi, u, count, t0, m, w, coin):
    """The tile's noise ``w = R ξ`` and Bernoulli uniforms for the chunk's steps (lanes past ``m`` padded).

    The paths are read through views starting at ``t0``, so the indices are plain loop counters (known
    non-negative: no wrap-around test) and the loads are contiguous.  Each entry of ``w`` sums
    ``R[a, c] ξ[c]`` in the order of ``c``.
    """
    N = root.shape[0]
    for s in range(count):
        src = xi[s, :, t0 : t0 + m]
        for a in range(N):
            out = w[s, a]
            r0 = root[a, 0]
            for j in range(m):
                out[j] = r0 * src[0, j]
            for c in range(1, N):
                rc = root[a, c]
                for j in range(m):
                    out[j] += rc * src[c, j]
            for j in range(m, TILE):
                out[j] = 0.0
        if u.shape[2] > 0:
            for i in range(2):
                src = u[i, s, t0 : t0 + m]
                for j in range(m):
                    coin[s, i, j] = src[j]
                for j in range(m, TILE):
                    coin[s, i, j] = 1.0


@_compiled
def _advance(Phi, root, xi, u, count, step0, batch, flush, spec_arrays, e, vech, counts, lo, hi):
    """The chunk for every tile of paths and every pair (see :func:`advance`; ``batch`` and ``flush`` per step
    of the chunk: its time batch, -1 in the burn-in, and whether the sums go to it after the step), for the
    paths ``lo … hi − 1`` (``lo`` a multiple of :data:`TILE`): the paths are independent, so two calls on two
    ranges may run at once, in two threads.

    A tile's errors and sums live in an array of constant shape, rows by quantity and :data:`TILE` lanes
    (past the block's last path: padding).  Every loop over the lanes is innermost, with constant bounds
    and unit stride, so it vectorises whatever ``n``; the loops over the error's entries around it run
    in a fixed order (a product ``Φ e`` sums over ``c`` in order), so every lane's numbers are those of
    a plain loop over that path alone.  Nothing in the step loop creates an array, so it does no
    reference counting.
    """
    kind, p, period, offset, delta2, weight, identity = spec_arrays
    N = Phi.shape[0]
    n = N // 2
    K = N * (N + 1) // 2
    B = e.shape[0]
    F = 2 * N  # rows F + i: player i transmits (1.0) or not (0.0) at this step
    V = 2 * N + 2  # rows V + k: sums of the entries of vech(e e'); rows V + K + i: of the transmissions
    w = np.empty((count, N, TILE))
    coin = np.empty((count, 2, TILE))
    tile = np.zeros((2 * N + 4 + K, TILE))  # rows 0 … N − 1: e; N … 2N − 1: e⁻
    quad = np.empty((2, TILE))  # a threshold player's quadratic form, and one row of S e
    for t0 in range(lo, hi, TILE):
        m = min(TILE, hi - t0)
        _load_noise(root, xi, u, count, t0, m, w, coin)
        for b in range(B):
            state = e[b, :, t0 : t0 + m]
            for a in range(N):
                for j in range(TILE):
                    tile[a, j] = state[a, j] if j < m else 0.0
            for s in range(count):
                for a in range(N):  # e⁻ = Φ e + w
                    out = tile[N + a]
                    f0 = Phi[a, 0]
                    for j in range(TILE):
                        out[j] = f0 * tile[0, j]
                    for c in range(1, N):
                        fc = Phi[a, c]
                        for j in range(TILE):
                            out[j] += fc * tile[c, j]
                    for j in range(TILE):
                        out[j] += w[s, a, j]
                for i in range(2):
                    lo_i = N + i * n  # player i's block of e⁻
                    code = kind[i, b]
                    if code == THRESHOLD_CODE:
                        d2 = delta2[i, b]
                        q = quad[0]
                        if identity[i, b]:
                            for j in range(TILE):
                                q[j] = tile[lo_i, j] * tile[lo_i, j]
                            for a in range(1, n):
                                for j in range(TILE):
                                    q[j] += tile[lo_i + a, j] * tile[lo_i + a, j]
                        else:
                            t = quad[1]
                            for j in range(TILE):
                                q[j] = 0.0
                            for a in range(n):
                                for j in range(TILE):
                                    t[j] = 0.0
                                for c in range(n):
                                    wac = weight[i, b, a, c]
                                    for j in range(TILE):
                                        t[j] += wac * tile[lo_i + c, j]
                                for j in range(TILE):
                                    q[j] += t[j] * tile[lo_i + a, j]
                        for j in range(TILE):
                            tile[F + i, j] = 1.0 if q[j] >= d2 else 0.0
                    elif code == BERNOULLI_CODE:
                        pb = p[i, b]
                        for j in range(TILE):
                            tile[F + i, j] = 1.0 if coin[s, i, j] >= pb else 0.0
                    else:
                        now = 1.0 if (step0 + s) % period[i, b] == offset[i, b] else 0.0
                        for j in range(TILE):
                            tile[F + i, j] = now
                    for a in range(i * n, (i + 1) * n):  # e: e⁻ with the block zeroed where it transmits
                        for j in range(TILE):
                            # a product, not a branch: no masked loads or stores
                            tile[a, j] = tile[N + a, j] * (1.0 - tile[F + i, j])
                bt = batch[s]
                if bt < 0:
                    continue
                k = V
                for r in range(N):
                    for c in range(r, N):
                        for j in range(TILE):
                            tile[k, j] += tile[r, j] * tile[c, j]
                        k += 1
                for j in range(TILE):
                    tile[k, j] += tile[F, j]
                    tile[k + 1, j] += tile[F + 1, j]
                if flush[s]:
                    sums, tally = vech[bt, :, b, t0 : t0 + m], counts[bt, :, b, t0 : t0 + m]
                    for k in range(K + 2):
                        for j in range(m):
                            if k < K:
                                sums[k, j] += tile[V + k, j]
                            else:
                                tally[k - K, j] += tile[V + k, j]
                        for j in range(TILE):
                            tile[V + k, j] = 0.0
            for a in range(N):
                for j in range(m):
                    state[a, j] = tile[a, j]


def advance(
    spec: BlockSpec,
    xi: np.ndarray,
    u: np.ndarray,
    count: int,
    step0: int,
    e: np.ndarray,
    vech: np.ndarray,
    counts: np.ndarray,
) -> None:
    """Advance a block by the chunk of steps ``step0 … step0 + count − 1`` (see the module docstring).

    Parameters
    ----------
    spec : BlockSpec
        The batch.
    xi : ndarray
        ``C × 2n × paths`` standard normal numbers, the first ``count`` steps used.
    u : ndarray
        ``2 × C × paths`` uniforms of the Bernoulli players (``2 × C × 0`` when there are none).
    count : int
        Steps in this chunk (``≤ C``).
    step0 : int
        The chunk's first step, counted from the start of the path (burn-in included).
    e : ndarray
        ``B × 2n × paths`` post-reset errors, advanced in place.
    vech, counts : ndarray
        ``batches × K × B × paths`` and ``batches × 2 × B × paths`` sums, accumulated in place.

    Returns
    -------
    None
    """
    identity = np.all(spec.weight == np.eye(spec.n), axis=(2, 3))  # the form is then the sum of squares
    k = np.arange(step0, step0 + count + 1) - spec.burn_in
    batch = np.where(k >= 0, k * spec.batches // spec.steps, -1)  # of the chunk's steps and the next
    flush = (batch[:-1] >= 0) & ((np.arange(count) == count - 1) | (batch[1:] != batch[:-1]))
    args = (
        np.ascontiguousarray(spec.Phi, dtype=float),
        np.ascontiguousarray(spec.root, dtype=float),
        xi,
        u,
        count,
        step0,
        batch[:-1].copy(),
        flush,
        (spec.kind, spec.p, spec.period, spec.offset, spec.delta2, spec.weight, identity),
        e,
        vech,
        counts,
    )
    paths = e.shape[2]
    tiles = -(-paths // TILE)
    with lent_cpus(min(tiles, MAX_THREADS) - 1 if spec.n >= THREADS_MIN_N else 0) as extra:
        if not extra:
            _advance(*args, 0, paths)
            return
        # The paths are independent: each thread takes a run of whole tiles (the same numbers as one).
        cuts = [min(paths, TILE * (tiles * k // (extra + 1))) for k in range(extra + 2)]
        run_in_threads(lambda a, b: _advance(*args, a, b), list(itertools.pairwise(cuts)))
