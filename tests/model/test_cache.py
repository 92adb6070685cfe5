"""The one owner of what the package keeps: bounded at every level, cleared at once, consistent."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np

from model import cache_info, clear_caches, cost_model, with_parameters
from model.cache import MAX_GAMES, MAX_STRUCTURES, BoundedMemo
from model.cost_graphs import cost_graphs
from nash import solve
from nash.best_response import player_problem
from nash.equilibrium.mcp import mcp_solver
from nash.kkt import kkt_system
from tests.helpers import ROOT


def test_a_bounded_memo_drops_the_least_recently_used_and_stores_nothing_on_failure():
    memo = BoundedMemo(2)
    memo.get("a", lambda: 1)
    memo.get("b", lambda: 2)
    memo.get("a", lambda: -1)  # a is now the most recent
    memo.get("c", lambda: 3)  # b goes
    assert memo.get("a", lambda: -1) == 1 and memo.get("b", lambda: 20) == 20 and len(memo) == 2

    def fail():
        raise ValueError("no")

    try:
        memo.get("d", fail)
    except ValueError:
        pass
    assert len(memo) == 2 and memo.get("d", lambda: 4) == 4


def test_structures_beyond_the_bound_are_dropped_with_everything_built_on_them(scalar_game):
    clear_caches()
    first = cost_model(scalar_game)
    system = kkt_system(first)
    for k in range(MAX_STRUCTURES + 2):
        cost_model(with_parameters(scalar_game, {"h": 0.01 * (1.5 + k)}))
    assert cache_info().graphs == MAX_STRUCTURES
    again = cost_model(scalar_game)
    # Rebuilt whole: the cost model and what hangs off it belong to the new graphs, never to the old ones.
    assert (
        again is not first and again.graphs is cost_graphs(scalar_game) and again.graphs is not first.graphs
    )
    assert kkt_system(again) is not system and kkt_system(again).cm is again
    np.testing.assert_allclose(again.evaluate(0.4, 0.5).J1, first.evaluate(0.4, 0.5).J1, rtol=1e-14)


def test_games_of_one_structure_share_graphs_and_solvers_and_are_bounded_per_structure(scalar_game):
    clear_caches()
    games = [with_parameters(scalar_game, {"lambda11": 10.0 + k}) for k in range(MAX_GAMES + 5)]
    models = [cost_model(g) for g in games]
    graphs = models[0].graphs
    assert all(m.graphs is graphs for m in models)
    assert mcp_solver(models[0].graphs) is mcp_solver(models[-1].graphs)
    assert len(graphs.games) == MAX_GAMES and cache_info().graphs == 1
    # Each game's own objects hang off its cost model.
    a, b = (
        player_problem(games[-1], graphs.backend.name, None, 1),
        player_problem(games[-2], graphs.backend.name, None, 1),
    )
    assert (
        a is player_problem(games[-1], graphs.backend.name, None, 1) and a is not b and a.graphs is b.graphs
    )


def test_clear_caches_drops_everything_and_the_next_solve_agrees(scalar_game):
    before = solve(scalar_game).equilibria[0]
    info = cache_info()
    assert info.graphs >= 1 and info.games >= 1 and info.derived > 0
    clear_caches()
    info = cache_info()
    assert (info.saddle_points, info.error_models, info.graphs, info.games, info.derived, info.tables) == (
        0,
    ) * 6
    after = solve(scalar_game).equilibria[0]
    assert (after.p, after.q) == (before.p, before.q)
    assert "graphs: 1" in cache_info().format()


def _module_level_caches(path: Path) -> list[str]:
    """Decorators and module-level containers that memoise, outside the owner."""
    found = []
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for d in node.decorator_list:
                text = ast.unparse(d)
                if "lru_cache" in text or text in ("cache", "functools.cache"):
                    found.append(f"{path.name}:{node.lineno} @{text} {node.name}")
    for node in tree.body:
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            value = node.value
            empty_literal = isinstance(value, (ast.Dict, ast.List, ast.Set)) and not (
                getattr(value, "keys", None) or getattr(value, "elts", None)
            )
            empty_call = isinstance(value, ast.Call) and ast.unparse(value.func) in (
                "OrderedDict",
                "dict",
                "list",
                "set",
                "WeakKeyDictionary",
                "weakref.WeakKeyDictionary",
                "WeakValueDictionary",
                "weakref.WeakValueDictionary",
            )
            if empty_literal or empty_call:
                found.append(f"{path.name}:{node.lineno} {ast.unparse(node)[:60]}")
    return found


def test_nothing_outside_the_owner_memoises_at_module_level():
    offenders = []
    for pkg in ("model", "nash", "ccgame"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if path.relative_to(ROOT).as_posix() != "model/cache.py":
                offenders += _module_level_caches(path)
    assert not offenders, offenders
