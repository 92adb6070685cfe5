"""nash.compare on a game above the dense size: the structured reference, and a backend too large not run.

Its own file, so that the test runner's workers can share the comparison's costliest tests.
"""

from __future__ import annotations

from nash.compare import compare_solvers

#: Agreement of exact-backend rows with the reference (max-norm in (p, q)), as in test_compare.py.
AGREE_ATOL = 1e-6


def test_a_large_game_is_compared_on_the_structured_reference_and_a_backend_too_large_is_not_run():
    from model.sigma import MAX_TRUNCATION
    from tests.helpers import random_game

    game = random_game(5, 9)  # above the size where the reference is exact, within exact's own
    # The series' MX graph is bounded by its work per evaluation: from n = 9 the largest t_p exceeds it.
    res = compare_solvers(game, repeat=1, methods=["mcp"], backends=["exact", f"truncated:{MAX_TRUNCATION}"])
    assert res.reference.sigma == "structured" and res.reference.certified
    exact, big = res.rows
    assert (exact.sigma, exact.certified) == ("exact", True)
    (want,) = res.reference.equilibria
    assert max(abs(exact.p - want[0]), abs(exact.q - want[1])) <= AGREE_ATOL
    assert (big.sigma, big.truncation, big.success) == ("truncated", MAX_TRUNCATION, False)
    assert big.notes[0].startswith(f"not run: n = 9 is too large for sigma='truncated(t_p={MAX_TRUNCATION})'")
