"""The packages' faces: lazy namespaces that agree with their declarations, ``ccgame`` and its version.

Every package ``__init__`` declares its names three times (the table given to
:func:`model.lazy.attach`, the ``TYPE_CHECKING`` imports, ``__all__``); these
tests hold the three together and check that importing a package, or asking
the command line for help, loads none of the heavy libraries.
"""

from __future__ import annotations

import ast
import importlib
import importlib.metadata
import json
import os
import re
import subprocess
import sys
import types
from pathlib import Path

import pytest

import ccgame
import model
import nash
from model.lazy import attach
from tests.helpers import ROOT, SCALAR

#: Every lazy package of the project.
LAZY_PACKAGES = (
    "model",
    "model.sigma",
    "nash",
    "nash.analysis",
    "nash.analysis.results",
    "nash.best_response",
    "nash.cli",
    "nash.compare",
    "nash.equilibrium",
    "nash.gradient",
    "nash.plot",
    "nash.sweeps",
)
#: Libraries that ``--help``, a refused argument and ``import`` must not load.
HEAVY = ("casadi", "numpy", "scipy", "control", "matplotlib", "tqdm", "dask", "nashpy")


def _type_checking_names(package: str) -> set[str]:
    """The names the package's ``if TYPE_CHECKING:`` block imports (what type checkers see)."""
    path = Path(importlib.import_module(package).__file__)
    tree = ast.parse(path.read_text())
    block = next(
        node for node in tree.body if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING"
    )
    return {
        alias.asname or alias.name
        for node in ast.walk(block)
        if isinstance(node, ast.ImportFrom)
        for alias in node.names
    }


def _loaded_in_a_fresh_interpreter(code: str, env: dict[str, str] | None = None) -> list[str]:
    """The heavy top-level modules present in ``sys.modules`` after ``code`` runs in a new interpreter."""
    probe = (
        f"import sys, json\n{code}\n"
        f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & set({list(HEAVY)!r}))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe],
        check=False,
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
        env=None if env is None else {**os.environ, **env},
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_a_lazy_package_declares_each_name_once_in_all_three_places(package):
    mod = importlib.import_module(package)
    provided = set(mod.__dict__["_lazy_names"])
    assert _type_checking_names(package) == provided
    assert set(mod.__all__) <= provided
    assert list(mod.__all__) == sorted(set(mod.__all__), key=mod.__all__.index)  # no name twice
    assert set(mod.__all__) <= set(dir(mod))


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_every_name_a_lazy_package_provides_resolves(package):
    mod = importlib.import_module(package)
    for name in mod.__dict__["_lazy_names"]:
        assert getattr(mod, name) is not None, name


def test_an_unknown_name_is_an_attribute_error_naming_the_package():
    with pytest.raises(AttributeError, match="module 'model' has no attribute 'no_such_name'"):
        model.no_such_name  # noqa: B018


def test_a_submodule_never_hides_the_function_spelt_like_it():
    # model.simulate (module and function) and nash.analysis.design (module and function): importing the
    # module first, as any ``from model.simulate import ...`` does, must leave the package's name the function.
    code = (
        "import model.simulate, nash.analysis.design\n"
        "import model, nash.analysis\n"
        "assert callable(model.simulate) and model.simulate.__module__ == 'model.simulate'\n"
        "assert callable(nash.analysis.design) and nash.analysis.design.__module__ == 'nash.analysis.design'\n"
        "from model import simulate; assert simulate is model.simulate\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=False, capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert out.returncode == 0, out.stderr


def test_two_modules_providing_one_name_are_refused_when_the_package_is_imported(monkeypatch):
    monkeypatch.setitem(sys.modules, "lazy_probe", types.ModuleType("lazy_probe"))
    with pytest.raises(ImportError, match="'x' is provided by both lazy_probe.a and lazy_probe.b"):
        attach("lazy_probe", {".a": ["x"], ".b": ["x"]})


def test_a_subpackage_is_an_attribute_of_its_package_on_first_use():
    assert nash.plot.__name__ == "nash.plot" and model.sigma.__name__ == "model.sigma"


@pytest.mark.parametrize(
    "code",
    [
        "import model",
        "import nash",
        "import ccgame",
        "import model.names, nash.names",
        "import nash.cli.main",
    ],
)
def test_importing_a_package_loads_no_heavy_library(code):
    assert _loaded_in_a_fresh_interpreter(code) == []


def test_the_public_names_of_model_and_nash_are_distinct_and_all_in_ccgame():
    assert not set(model.__all__) & set(nash.__all__)
    assert set(ccgame.__all__) == {"__version__", *model.__all__, *nash.__all__}
    for name in ccgame.__all__[1:]:
        assert getattr(ccgame, name) is getattr(model if name in model.__all__ else nash, name)


def test_what_the_readme_python_api_imports_is_public():
    readme = (ROOT / "README.md").read_text()
    blocks = [b.split("```", 1)[0] for b in readme.split("```python")[1:]]
    imports = [
        m
        for block in blocks
        for m in re.findall(r"^from (model|nash) import (.+?)(?:\s*#.*)?$", block, flags=re.MULTILINE)
    ]
    assert imports
    for package, names in imports:
        public = importlib.import_module(package).__all__
        for name in (n.strip() for n in names.split(",")):
            assert name in public, f"README imports {name} from {package}"


def test_the_internals_are_not_public():
    for name in ("mask", "stein_reduced", "check_int", "check_probability", "resolve_sigma", "CostGraphs"):
        assert name not in model.__all__
    for name in ("DEFAULT_GAIN_RTOL", "CompareRow", "sylvester_derivatives"):
        assert name not in nash.__all__


def test_the_light_name_lists_are_those_the_methods_use():
    from nash.best_response.registry import BEST_RESPONSE_METHODS
    from nash.equilibrium import screening
    from nash.equilibrium.registry import EQUILIBRIUM_METHODS
    from nash.names import BR_METHODS, METHODS, SCREEN_GRID, SURFACE_STYLES
    from nash.plot import surface

    assert METHODS == tuple(EQUILIBRIUM_METHODS) and BR_METHODS == tuple(BEST_RESPONSE_METHODS)
    assert SCREEN_GRID == screening.SCREEN_GRID
    assert SURFACE_STYLES == surface.SURFACE_STYLES


def test_the_version_is_one_number_everywhere():
    out = subprocess.run(
        [sys.executable, "-m", "ccgame", "--version"],
        check=False,
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert out.returncode == 0
    installed = importlib.metadata.version("ccgame")
    assert out.stdout.strip() == f"ccgame {ccgame.__version__}" == f"ccgame {installed}"


def test_python_m_ccgame_runs_the_command_line():
    out = subprocess.run(
        [sys.executable, "-m", "ccgame", "check", SCALAR],
        check=False,
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert out.returncode == 0 and out.stderr == ""
    assert out.stdout.startswith(f"game: {SCALAR}") and "P (GARE solution):" in out.stdout


def test_reading_a_game_loads_numpy_alone_and_python_control_waits_for_the_riccati_step():
    read = "from model import load_game\ngame = load_game('examples/scalar.toml')"
    assert _loaded_in_a_fresh_interpreter(read) == ["numpy"]
    solve_gare = f"{read}\nfrom model import saddle_point\nsaddle_point(game)"
    # Built (the disk cache off): the Riccati step imports python-control; read from the cache: it does not.
    assert "control" in _loaded_in_a_fresh_interpreter(solve_gare, {"CCGAME_NO_CACHE": "1"})
    _loaded_in_a_fresh_interpreter(solve_gare)  # builds and writes, or reads
    assert "control" not in _loaded_in_a_fresh_interpreter(solve_gare)
