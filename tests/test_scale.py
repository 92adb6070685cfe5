"""Scale in n end to end: the shipped n = 30 formation game is what its script writes, and
``ccgame solve`` certifies an equilibrium of it with the backend it chose by size."""

from __future__ import annotations

import numpy as np
import pytest

from model import load_game
from nash import solve
from tests.helpers import EXAMPLES, formation_game, one_error_line, run_cli, write_game
from tests.reference import reference_equilibrium

#: The structured backend's equilibrium against the reference's brute-force one (brentq on
#: best responses to 1e-13, with grid-bracketed best responses).
EQUILIBRIUM_ATOL = 1e-8


def test_formation_30_file_is_what_its_script_generates():
    game = formation_game(30)
    assert (EXAMPLES / "formation_30.toml").read_text() == game.to_toml()
    assert load_game(EXAMPLES / "formation_30.toml").n == 30


@pytest.mark.slow
def test_cli_certifies_the_n30_formation_game_and_names_the_backend(capsys):
    # A 5x5 screening grid (default 11x11): one start suffices here, and the certificate is the same.
    code, out, err = run_cli(
        capsys, "solve", str(EXAMPLES / "formation_30.toml"), "--screen", "5", "--starts", "1"
    )
    assert code == 0, err
    assert "Sigma backend: structured (auto for n = 30)" in out
    assert "1 distinct equilibrium (certified)" in out and "CERTIFIED" in out


@pytest.mark.parametrize(
    "method, options", [("mcp-newton", {}), ("iterative", {}), ("exhaustive", {"grid": 11})]
)
def test_every_exact_method_finds_the_reference_equilibrium_with_the_structured_backend(
    scalar_game, method, options
):
    res = solve(scalar_game, method, "structured", options=options)
    assert res.sigma == "structured" and res.sigma_choice == "requested"
    (e,) = res.equilibria
    np.testing.assert_allclose((e.p, e.q), reference_equilibrium(scalar_game), atol=EQUILIBRIUM_ATOL)
    assert e.certified


def test_a_game_whose_solve_would_exceed_the_time_limit_is_refused_at_once_in_one_line(capsys, tmp_path):
    """The command line predicts a certified solve's time from the measured costs (model.budget) and
    refuses, before any work, one over the limit; the limit can be lifted."""
    from model.budget import stage_costs

    stages, _ = stage_costs()
    solve_cost = stages["certified_solve"]
    n = 3 * int(solve_cost.n_ref)  # predicted at 3^k times the measured solve: beyond 30 s
    path = write_game(tmp_path, formation_game(n))
    code, _, err = run_cli(capsys, "solve", path)
    assert code == 2
    line = one_error_line(err)
    assert f"ccgame solve on a game with n = {n} would take about" in line
    assert "more than the 30 s limit" in line and "CCGAME_TIME_LIMIT" in line
    assert f"at {solve_cost.n_ref:g} states" in line


def test_a_game_too_large_for_every_backend_is_refused_before_anything_is_built():
    from model import ProblemSizeError, cost_model

    with pytest.raises(
        ProblemSizeError, match=r"n = 400 is too large for every Sigma backend.*GiB of memory"
    ):
        cost_model(formation_game(400))


def test_an_analysis_of_many_solves_is_refused_by_its_own_measurement(capsys):
    """``analyse efficiency`` runs a hundred solves: the command line predicts it from its own
    measured line (benchmarks/bench_commands.py), not from one solve, and refuses the shipped
    30-state game at once."""
    from model.budget import stage_costs

    stages, _ = stage_costs()
    own = stages["command:analyse efficiency"]
    assert own.predict(30) > 30.0  # what the measurement says of this game
    code, _, err = run_cli(capsys, "analyse", "efficiency", str(EXAMPLES / "formation_30.toml"))
    assert code == 2
    line = one_error_line(err)
    assert line.startswith("ccgame analyse efficiency on a game with n = 30 would take about")
    assert "ccgame analyse efficiency as a whole process took" in line
