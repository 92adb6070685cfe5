"""The compiled Monte Carlo step loop against a plain numpy step loop written here, and its import discipline.

The loop below follows the documented model (:mod:`model.montecarlo`) one step at a time, with
every pair and path at once: block ``b`` draws ``ξ`` from ``SeedSequence(seed, spawn_key=(b, 0))``
(``2n × paths`` a step) and player ``i``'s uniforms from ``(b, i)`` (``paths`` a step, only where
it has Bernoulli members); ``e⁻ = Φ e + R ξ``; a Bernoulli player transmits where its uniform is
``≥ p``, a periodic one when ``step ≡ offset (mod period)``, a threshold one where
``e_i⁻' S_i e_i⁻ ≥ δ²``; the transmitting player's block is zeroed; on the measured steps the
entries of ``vech(e e')`` and the transmissions are summed per time batch ``k · batches // steps``.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from model import cost_model
from model.montecarlo import BlockSpec, run_block
from model.montecarlo_blocks import block_spec
from model.policies import Bernoulli, Periodic, Threshold
from tests.helpers import ROOT, SCALAR

#: The compiled loop sums in the same order as the plain one; only the matrix products round apart.  An
#: entry ``(r, c)`` is compared relative to ``sqrt(sum e_r² · sum e_c²)``, its bound (Cauchy–Schwarz).
SUM_RTOL = 1e-12


def plain_step_loop(spec: BlockSpec, pairs, block: int, paths: int) -> tuple[np.ndarray, np.ndarray]:
    """``(vech, counts)`` of one block, step by step in numpy (see the module docstring)."""
    n, N = spec.n, 2 * spec.n
    B = len(pairs)
    noise = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(block, 0)))
    coins = [
        np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(block, 1 + i))) for i in (0, 1)
    ]
    has_coins = [any(isinstance(pair[i], Bernoulli) for pair in pairs) for i in (0, 1)]
    rows, cols = np.triu_indices(N)
    vech = np.zeros((spec.batches, len(rows), B, paths))
    counts = np.zeros((spec.batches, 2, B, paths))
    e = np.zeros((B, N, paths))
    for step in range(spec.burn_in + spec.steps):
        x = np.einsum("ac,bcp->bap", spec.Phi, e) + (spec.root @ noise.standard_normal((N, paths)))[None]
        u = [coins[i].random(paths) if has_coins[i] else None for i in (0, 1)]
        for k, pair in enumerate(pairs):
            for i, pol in enumerate(pair):
                block_i = x[k, i * n : (i + 1) * n]
                if isinstance(pol, Bernoulli):
                    hit = u[i] >= pol.p
                elif isinstance(pol, Periodic):
                    hit = np.full(paths, step % pol.period == pol.offset)
                else:
                    S = pol.weight_matrix(n)
                    hit = np.einsum("ap,ac,cp->p", block_i, S, block_i) >= pol.delta**2
                block_i[:, hit] = 0.0
                if step >= spec.burn_in:
                    counts[(step - spec.burn_in) * spec.batches // spec.steps, i, k] += hit
        e = x
        if step >= spec.burn_in:
            bt = (step - spec.burn_in) * spec.batches // spec.steps
            vech[bt] += np.moveaxis(e[:, rows] * e[:, cols], 1, 0)
    return vech, counts


@pytest.mark.parametrize("batches", [1, 20])
def test_the_compiled_loop_agrees_with_a_plain_step_loop(pe_game, batches):
    # Every class, mixed pairs, weights other than I, more paths than one tile, time batches that end
    # inside a chunk of random numbers.
    em = cost_model(pe_game).error_model
    S, T = [[2.0, 0.3], [0.3, 1.0]], [[1.0, -0.4], [-0.4, 0.5]]
    pairs = [
        (Threshold(0.5, S), Bernoulli(0.5)),
        (Periodic(3, 1), Threshold(0.6)),
        (Bernoulli(0.2), Periodic(2)),
        (Threshold(0.4, S), Threshold(0.7, T)),
        (Bernoulli(0.7), Bernoulli(0.1)),
    ]
    spec = block_spec(em, pairs, steps=150, burn_in=17, seed=12, batches=batches)
    np.testing.assert_allclose(spec.root @ spec.root.T, em.W, rtol=1e-12, atol=1e-14 * np.abs(em.W).max())
    np.testing.assert_array_equal(spec.Phi, em.Phi)
    paths = 131
    got = run_block(spec, 3, paths)
    vech, counts = plain_step_loop(spec, pairs, 3, paths)
    assert (got.block, got.paths) == (3, paths)
    np.testing.assert_array_equal(got.counts, counts)
    rows, cols = np.triu_indices(2 * spec.n)
    diagonal = vech[:, [list(zip(rows, cols)).index((r, r)) for r in range(2 * spec.n)]]
    bound = np.sqrt(diagonal[:, rows] * diagonal[:, cols])
    assert np.all(np.abs(got.vech - vech) <= SUM_RTOL * bound)
    assert 0 < counts.sum() < counts.size * spec.steps / batches  # some transmit, not all at every step


@pytest.mark.parametrize("threads", [2, 3])
def test_a_chunk_on_several_threads_gives_the_numbers_of_one(n3_game, monkeypatch, threads):
    """The paths are independent: split in runs of whole tiles among threads, every sum is the same
    bit for bit (a partial last tile included)."""
    import contextlib

    import model.montecarlo_kernel as kernel

    assert n3_game.n >= kernel.THREADS_MIN_N
    calls = []
    split = kernel.run_in_threads
    monkeypatch.setattr(
        kernel, "run_in_threads", lambda fn, ranges: calls.append(len(ranges)) or split(fn, ranges)
    )
    em = cost_model(n3_game).error_model
    pairs = [(Threshold(0.5), Bernoulli(0.5)), (Periodic(3, 1), Threshold(0.6))]
    spec = block_spec(em, pairs, steps=100, burn_in=10, seed=4, batches=20)
    paths = 3 * kernel.TILE + 17
    got = {}
    for extra in (0, threads - 1):
        monkeypatch.setattr(kernel, "lent_cpus", lambda want, k=extra: contextlib.nullcontext(min(k, want)))
        got[extra] = run_block(spec, 0, paths)
    assert calls and set(calls) == {threads}  # the second run split the paths among the threads
    np.testing.assert_array_equal(got[0].vech, got[threads - 1].vech)
    np.testing.assert_array_equal(got[0].counts, got[threads - 1].counts)
    assert np.all(got[0].vech[:, 0].sum(axis=0) > 0)  # every path of every pair was advanced


def test_importing_the_packages_and_solving_loads_no_numba_but_a_simulation_does():
    probe = (
        "import json, sys\n"
        "import model, nash\n"
        "from nash.cli.main import main\n"
        f"code = main(['solve', {SCALAR!r}])\n"
        "before = 'numba' in sys.modules\n"
        "from model.policies import Threshold\n"
        f"model.cost_model(model.load_game({SCALAR!r})).estimate_batch([(Threshold(0.3), Threshold(0.3))], "
        "paths=10, steps=20, seed=1)\n"
        "print(json.dumps([code, before, 'numba' in sys.modules]), file=sys.stderr)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], check=False, capture_output=True, text=True, cwd=ROOT, timeout=300
    )
    assert json.loads(out.stderr.strip().splitlines()[-1]) == [0, False, True], out.stderr
