"""Methods as strategy classes: the registries, options=, and a method added from outside."""

from __future__ import annotations

import ast

import numpy as np
import pytest

from model import OptionError
from nash import best_response, solve
from nash.best_response.base import BestResponseMethod
from nash.best_response.registry import BEST_RESPONSE_METHODS, BR_METHODS, make_best_response_method
from nash.equilibrium import registry
from nash.equilibrium.base import EquilibriumMethod
from nash.equilibrium.registry import EQUILIBRIUM_METHODS, METHODS, method_class, register_method
from nash.equilibrium.results import Run
from tests.helpers import ROOT
from tests.reference import reference_equilibrium

EQUILIBRIUM_ATOL = 1e-8


@pytest.mark.parametrize("name", METHODS)
def test_every_equilibrium_method_name_is_its_class_and_its_options_have_defaults(name):
    cls = method_class(name)
    assert issubclass(cls, EquilibriumMethod) and cls.name == name and cls.summary
    m = cls()
    assert set(m.settings) == {o.name for o in cls.options}
    assert all(m.settings[o.name] == o.default for o in cls.options)


@pytest.mark.parametrize("name", BR_METHODS)
def test_every_best_response_method_name_is_its_class(name):
    m = make_best_response_method(name)
    assert isinstance(m, BestResponseMethod) and m.name == name and m.summary


def test_no_module_compares_a_method_name():
    """No ``method == "pgd"`` (or ``in (...)``) anywhere in nash: what differs between methods lives in their
    classes, which the registries name."""
    names = set(METHODS) | set(BR_METHODS)
    found = []
    for path in sorted((ROOT / "nash").rglob("*.py")):
        if path.name in ("registry.py", "names.py"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare) and any(
                isinstance(c, ast.Constant) and c.value in names for c in ast.walk(node)
            ):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} {ast.unparse(node)}")
    assert not found, found


class ToyMethod(EquilibriumMethod):
    """Finds the equilibrium by alternating the reference's own best responses from one start."""

    name = "toy"
    summary = "a method added from outside the package"
    default_starts = 1

    def run(self, context, start, known):
        p, q = start
        for _ in range(100):
            p = best_response(context.game, 1, q, "newton", context.sigma, context.truncation).x
            q = best_response(context.game, 2, p, "newton", context.sigma, context.truncation).x
        return Run(start, p, q, True, "converged", "toy", 200, 0, 0, 0.0)


def test_a_new_method_is_one_class_and_one_registry_entry(scalar_game, monkeypatch):
    monkeypatch.setattr(registry, "EQUILIBRIUM_METHODS", dict(EQUILIBRIUM_METHODS))  # undone after the test
    register_method("toy", f"{__name__}:ToyMethod")
    with pytest.raises(OptionError, match="method 'toy' is already registered"):
        register_method("toy", f"{__name__}:ToyMethod")
    with pytest.raises(OptionError, match="target must be 'module:Class'"):
        register_method("toy2", "ToyMethod")
    register_method("wrong", f"{__name__}:ToyMethod")
    with pytest.raises(OptionError, match="not an EquilibriumMethod subclass whose name is 'wrong'"):
        solve(scalar_game, "wrong")
    res = solve(scalar_game, "toy")
    assert res.method == "toy" and res.success
    (e,) = res.equilibria
    assert e.certified
    np.testing.assert_allclose((e.p, e.q), reference_equilibrium(scalar_game), atol=EQUILIBRIUM_ATOL)


def test_options_of_the_method_are_recorded_and_used(scalar_game):
    res = solve(scalar_game, "exhaustive", options={"grid": 11})
    assert res.options["grid"] == 11 and "11-point grid" in res.runs[0].message
    res = solve(scalar_game, "iterative", options={"tol": 1e-6})
    assert res.options["tol"] == 1e-6 and all("<= 1e-06" in r.message for r in res.runs if r.success)


def test_unknown_names_list_the_registry(scalar_game):
    with pytest.raises(
        OptionError,
        match=r"method must be one of \['mcp', 'mcp-newton', 'iterative', 'exhaustive', "
        r"'pgd'\], got 'toy'",
    ):
        solve(scalar_game, "toy")
    assert list(BEST_RESPONSE_METHODS) == list(BR_METHODS) == ["ipopt", "newton", "pgd"]


def test_pgd_takes_the_paper_series_up_to_its_size_and_the_automatic_backend_above():
    from nash.names import PGD_SERIES_MAX_N
    from tests.helpers import random_game

    small, large = random_game(1, PGD_SERIES_MAX_N), random_game(1, PGD_SERIES_MAX_N + 1)
    for cls in (method_class("pgd"), type(make_best_response_method("pgd"))):
        assert cls.default_sigma(small) == "truncated" and cls.default_sigma(large) is None
    assert method_class("mcp").default_sigma(small) is None
