"""A block of Monte Carlo paths for every pair of a batch: its plain-array description and its runner.

:func:`block_spec` turns a batch of policy pairs into a :class:`BlockSpec` (plain arrays, picklable:
it goes to pool and cluster workers); :func:`run_block` simulates one block of paths of it and
returns the block's sums (:class:`BlockResult`).  Block ``b`` draws its noise from
``SeedSequence(seed, spawn_key=(b, 0))`` and player ``i``'s uniforms from ``(b, i)`` with numpy,
:data:`STEP_CHUNK` steps at a time; the compiled step loop of :mod:`model.montecarlo_kernel` consumes
them (numba is imported when the first block runs).  Every :data:`CHECK_EVERY` steps the block's
errors are checked for a blow-up.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import InadmissibleError, PolicyError
from .policies import Bernoulli, Periodic, SchedulingPolicy, Threshold

if TYPE_CHECKING:
    from .discretization import ErrorModel

__all__ = [
    "BERNOULLI_CODE",
    "BLOWUP",
    "CHECK_EVERY",
    "PERIODIC_CODE",
    "STEP_CHUNK",
    "THRESHOLD_CODE",
    "BlockResult",
    "BlockSpec",
    "block_spec",
    "run_block",
]

#: An error entry beyond this size means the simulation diverged.
BLOWUP = 1e100
#: Steps between the checks for a blow-up (and between updates of the progress bar).
CHECK_EVERY = 256
#: Steps of random numbers drawn at a time (a divisor of CHECK_EVERY).
STEP_CHUNK = 64
#: Class codes of :attr:`BlockSpec.kind`.
BERNOULLI_CODE, PERIODIC_CODE, THRESHOLD_CODE = 0, 1, 2


@dataclass(frozen=True, eq=False)
class BlockSpec:
    """What a block of paths needs, as plain arrays (picklable: sent to pool or cluster workers).

    Attributes
    ----------
    Phi, root : ndarray
        ``Φ`` and a square root ``R`` of ``W`` (``w = R ξ``).
    n, steps, burn_in, batches : int
        Plant dimension, measured steps, discarded steps, time batches of the batch means (1: none).
    seed : int
    kind : ndarray
        ``2 × B`` class codes per player: :data:`BERNOULLI_CODE`, :data:`PERIODIC_CODE`,
        :data:`THRESHOLD_CODE`.
    p, period, offset, delta2 : ndarray
        ``2 × B`` parameters (unused entries 0, periods 1).
    weight : ndarray
        ``2 × B × n × n`` threshold weights ``S_i`` (the identity where a member has none or is not a
        threshold player).
    """

    Phi: np.ndarray
    root: np.ndarray
    n: int
    steps: int
    burn_in: int
    batches: int
    seed: int
    kind: np.ndarray
    p: np.ndarray
    period: np.ndarray
    offset: np.ndarray
    delta2: np.ndarray
    weight: np.ndarray


@dataclass(frozen=True, eq=False)
class BlockResult:
    """The sums of one block, per time batch, entry, member and path.

    Attributes
    ----------
    block, paths : int
    vech : ndarray
        ``batches × K × B × paths``: sums over the measured steps of each entry of ``vech(e e')``
        (``K = 2n(2n + 1)/2``, the upper triangle row by row).
    counts : ndarray
        ``batches × 2 × B × paths``: transmissions of each player.
    """

    block: int
    paths: int
    vech: np.ndarray
    counts: np.ndarray


def block_spec(
    em: ErrorModel,
    pairs: Sequence[tuple[SchedulingPolicy, SchedulingPolicy]],
    steps: int,
    burn_in: int,
    seed: int,
    batches: int,
) -> BlockSpec:
    """The plain-array description of a batch of pairs on an error model.

    Parameters
    ----------
    em : ErrorModel
    pairs : sequence of (SchedulingPolicy, SchedulingPolicy)
        Checked policies (a threshold of 0 or inf stays one: its test transmits always or never).
    steps, burn_in, seed, batches : int

    Returns
    -------
    BlockSpec

    Raises
    ------
    PolicyError
        A policy class the Monte Carlo does not know.
    """
    n = em.n
    B = len(pairs)
    kind = np.zeros((2, B), dtype=np.int64)
    p = np.zeros((2, B))
    period = np.ones((2, B), dtype=np.int64)
    offset = np.zeros((2, B), dtype=np.int64)
    delta2 = np.zeros((2, B))
    weight = np.zeros((2, B, n, n))
    weight[...] = np.eye(n)
    for i in range(2):
        for k, pair in enumerate(pairs):
            pol = pair[i]
            if isinstance(pol, Bernoulli):
                kind[i, k], p[i, k] = BERNOULLI_CODE, pol.p
            elif isinstance(pol, Periodic):
                kind[i, k], period[i, k], offset[i, k] = PERIODIC_CODE, pol.period, pol.offset
            elif isinstance(pol, Threshold):
                kind[i, k], delta2[i, k] = THRESHOLD_CODE, pol.delta**2
                weight[i, k] = pol.weight_matrix(n)
            else:
                raise PolicyError(f"the Monte Carlo does not know the policy class of {pol.label()}")
    w, V = np.linalg.eigh(0.5 * (em.W + em.W.T))
    root = V * np.sqrt(np.clip(w, 0.0, None))
    return BlockSpec(
        Phi=np.array(em.Phi, dtype=float),  # writable copies: a pickled spec's arrays are writable too, and
        root=np.array(root, dtype=float),  # the compiled kernel is typed by that
        n=n,
        steps=steps,
        burn_in=burn_in,
        batches=batches,
        seed=seed,
        kind=kind,
        p=p,
        period=period,
        offset=offset,
        delta2=delta2,
        weight=weight,
    )


def run_block(
    spec: BlockSpec, block: int, paths: int, progress: Callable[[int], None] | None = None
) -> BlockResult:
    """Simulate one block of paths for every pair of the batch (see :mod:`model.montecarlo`).

    Parameters
    ----------
    spec : BlockSpec
        The batch.
    block : int
        The block's number (it chooses the block's random streams).
    paths : int
        Paths in this block.
    progress : callable, optional
        Called with the number of steps done since the last call.

    Returns
    -------
    BlockResult

    Raises
    ------
    InadmissibleError
        A path blew up (an error entry not finite or beyond :data:`BLOWUP`).
    """
    from concurrent.futures import ThreadPoolExecutor

    from .montecarlo_kernel import advance

    N = 2 * spec.n
    B = spec.kind.shape[1]
    total = spec.burn_in + spec.steps
    starts = range(0, total, min(STEP_CHUNK, total))
    draw = _ChunkDrawer(spec, block, paths, len(starts))
    vech = np.zeros((spec.batches, N * (N + 1) // 2, B, paths))
    counts = np.zeros((spec.batches, 2, B, paths))
    e = np.zeros((B, N, paths))
    done = 0
    # While the compiled loop runs through one chunk (it releases the GIL), the next is drawn.
    with ThreadPoolExecutor(max_workers=1) as pool:
        pending = pool.submit(draw, 0, starts)
        for k, start in enumerate(starts):
            xi, u, count = pending.result()
            if k + 1 < len(starts):
                pending = pool.submit(draw, k + 1, starts)
            advance(spec, xi, u, count, start, e, vech, counts)
            end = start + count
            if end % CHECK_EVERY == 0 or end == total:
                with np.errstate(invalid="ignore"):
                    size = float(np.max(np.abs(e))) if e.size else 0.0
                if not size <= BLOWUP:
                    raise InadmissibleError(
                        f"the simulation diverged at step {end} (an error entry reached {size:.3g}): the pair "
                        "has no stationary error"
                    )
                if progress is not None:
                    progress(end - done)
                done = end
    return BlockResult(block, paths, vech, counts)


class _ChunkDrawer:
    """A block's random numbers, chunk by chunk, into two buffers used in turn (one drawn, one consumed).

    ``ξ`` from ``SeedSequence(seed, spawn_key=(block, 0))``, player ``i``'s uniforms (only where it has
    Bernoulli members) from ``(block, i)``, each stream drawn in order, so a chunk's numbers are those
    that drawing the whole block at once would give.
    """

    def __init__(self, spec: BlockSpec, block: int, paths: int, chunks: int):
        N = 2 * spec.n
        chunk = min(STEP_CHUNK, spec.burn_in + spec.steps)
        self.total = spec.burn_in + spec.steps
        self.noise = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(block, 0)))
        self.coins = [
            np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(block, 1 + i)))
            if np.any(spec.kind[i] == BERNOULLI_CODE)
            else None
            for i in range(2)
        ]
        width = paths if any(c is not None for c in self.coins) else 0
        self.buffers = [
            (np.empty((chunk, N, paths)), np.zeros((2, chunk, width))) for _ in range(min(chunks, 2))
        ]

    def __call__(self, k: int, starts: range) -> tuple[np.ndarray, np.ndarray, int]:
        xi, u = self.buffers[k % 2]
        count = min(starts.step, self.total - starts[k])
        self.noise.standard_normal(out=xi[:count])
        for i, coin in enumerate(self.coins):
            if coin is not None:
                coin.random(out=u[i, :count])
        return xi, u, count
