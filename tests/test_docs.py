"""The documentation: every public name has a reference page and a numpydoc docstring, the
docstring examples run, the data the site renders exists, and README's commands run as shown.

No Sphinx build here (CI runs ``sphinx-build -W`` beside the suite): the reference's
autosummary lists come from the same generator the build uses (``docs/_ext/ccgame_api.py``),
and the docstrings are parsed with ``numpydoc.docscrape``.
"""

from __future__ import annotations

import ast
import doctest
import fnmatch
import importlib
import inspect
import json
import os
import pkgutil
import re
import shlex
import sys
import textwrap

import pytest
from numpydoc import docscrape

from tests.helpers import ROOT

DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

import ccgame_api  # the site's own generator, from docs/_ext

#: Packages whose modules' docstring examples run as doctests.
DOCTEST_PACKAGES = ("model", "nash", "ccgame")
README_MAX_LINES = 250
DOCTEST_FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
#: The packages whose code the numpydoc checks cover (a method inherited from elsewhere is not ours).
OWN_PACKAGES = ("model", "nash", "ccgame")


def public_objects() -> list[tuple[str, object]]:
    """``(full name, object)`` of every class and function of the reference's public modules, once each.

    Each under the name the reference documents it as (its home: ``model.Game``,
    not ``ccgame.Game``), whichever module of :data:`ccgame_api.API_MODULES`
    exports it.
    """
    ref = ccgame_api.reference()
    out = {}
    for modname in ccgame_api.API_MODULES:
        module = importlib.import_module(modname)
        for kind in ccgame_api.PAGE_KINDS:
            for name, home in ref.entries[modname][kind]:
                out.setdefault(home or f"{modname}.{name}", getattr(module, name))
    return sorted(out.items())


def _own_function(obj) -> object | None:
    """The plain function behind a method, classmethod or staticmethod defined in our packages."""
    func = obj.__func__ if isinstance(obj, (classmethod, staticmethod)) else obj
    if not inspect.isfunction(func):
        return None
    return func if func.__module__.split(".")[0] in OWN_PACKAGES else None


def public_methods(objects) -> list[tuple[str, object]]:
    """``(Class.method, function)`` of every public method of the public classes, once each.

    A method is public when its name has no leading underscore; properties are
    attributes (their docstring is the attribute's description) and are left out.
    A method inherited from a base class is checked once, under the first class
    listed that has it.
    """
    seen: set[int] = set()
    out = []
    for full, cls in objects:
        if not inspect.isclass(cls):
            continue
        for name in sorted(dir(cls)):
            if name.startswith("_"):
                continue
            owner = next((k for k in cls.__mro__ if name in vars(k)), None)
            func = _own_function(vars(owner)[name]) if owner is not None else None
            if func is None or id(func) in seen:
                continue
            seen.add(id(func))
            out.append((f"{full}.{name}", func))
    return out


PUBLIC = public_objects()
METHODS = public_methods(PUBLIC)


# ----------------------------------------------------------------------------- reference pages


def test_every_public_class_and_function_has_a_reference_page():
    ref = ccgame_api.reference()
    pages = ccgame_api.reference_pages()
    documented = ccgame_api.documented_names(pages)
    missing = []
    for modname in ccgame_api.API_MODULES:
        for kind in ccgame_api.PAGE_KINDS:
            for name, home in ref.entries[modname][kind]:
                target = home or f"{modname}.{name}"
                if target not in documented:
                    missing.append(f"{modname}.{name}")
                if home is not None:
                    assert f":`{home}`" in pages[modname], f"{modname}.{name} does not link to {home}"
    assert not missing, f"public names without a reference page: {missing}"


def test_the_model_and_nash_pages_are_the_homes_and_the_facade_links_to_them():
    """``model.Game`` and ``nash.solve`` are the documented names; ``ccgame.Game`` is an alias of one."""
    import ccgame
    import model
    import nash

    ref = ccgame_api.reference()
    for modname in ("model", "nash"):
        for kind in ccgame_api.PAGE_KINDS:
            assert all(home is None for _, home in ref.entries[modname][kind]), (modname, kind)
    facade = ref.entries[ccgame_api.FACADE]
    assert all(home is not None for kind in ccgame_api.PAGE_KINDS for _, home in facade[kind])
    for name in ("Game", "load_game", "CcgameError"):
        assert (
            getattr(ccgame, name) is getattr(model, name)
            and ref.canonical(f"ccgame.{name}") == f"model.{name}"
        )
    assert ref.canonical("ccgame.solve") == ref.canonical("nash.equilibrium.solve") == "nash.solve"
    assert ref.canonical(f"{nash.solve.__module__}.solve") == "nash.solve"
    assert ref.canonical("ccgame.Game.replace") == "model.Game.replace"  # members follow their class
    # A name only a subpackage exports is documented there.
    assert "nash.sweeps.read_rows" in ref.homes and "read_rows" not in nash.__all__


def test_every_module_of_the_packages_has_a_page_and_every_alias_a_documented_home():
    ref = ccgame_api.reference()
    pages = ccgame_api.reference_pages()
    for package in ccgame_api.MODULE_PACKAGES:
        for info in pkgutil.walk_packages(importlib.import_module(package).__path__, prefix=package + "."):
            if not info.name.startswith(tuple(f"{p}." for p in ccgame_api.UNDOCUMENTED_PACKAGES)):
                assert info.name in pages, f"{info.name} has no reference page"
    for name in ("model.cache", "model.lazy", "nash.options", "nash.equilibrium.registry"):
        assert name in pages, name
    assert all(home in ref.homes for home in ref.aliases.values())
    # A constant is documented where it is assigned unless a public module exports it.
    assert ref.canonical("model.cache.MAX_STRUCTURES") == "model.cache.MAX_STRUCTURES"
    assert ref.canonical("nash.equilibrium.registry.METHODS") == "nash.METHODS"


def test_a_function_reference_never_lands_on_a_module_page():
    """``:func:`nash.compare``` names no function (the module is not one): it stays unresolved."""
    from types import SimpleNamespace

    import ccgame_xref

    entry = SimpleNamespace(docname="reference/nash.compare", node_id="module-nash.compare", objtype="module")
    domain = SimpleNamespace(objects={"nash.compare": entry}, modules={"nash.compare": entry})
    assert ccgame_xref.documented_entry(domain, "nash.compare", "mod") == (
        "reference/nash.compare",
        "module-nash.compare",
    )
    assert ccgame_xref.documented_entry(domain, "nash.compare", "func") is None
    assert ccgame_xref.undocumented_by_design("model.riccati._scaled_problem")
    assert not ccgame_xref.undocumented_by_design("model.riccati.saddle_point")


def test_the_reference_covers_every_module_and_is_in_the_site_s_table_of_contents():
    pages = ccgame_api.reference_pages()
    assert all(m in pages for m in ccgame_api.API_MODULES)
    index = ccgame_api.index_page(list(pages))
    assert all(f"   {m}" in index.splitlines() for m in pages)
    assert re.search(r"^reference/index$", (DOCS / "index.md").read_text(encoding="utf-8"), re.MULTILINE)


def test_a_docstring_role_is_read_in_the_namespace_of_its_module():
    import ccgame_xref

    # model.sigma.exact imports SigmaBackend from model.sigma.base; a sibling module by its short name.
    text = ":meth:`SigmaBackend.estimate` and :mod:`structured` and :data:`~LU_SOLVES`"
    out = ccgame_xref.qualify_roles(text, "model.sigma.exact")
    assert ":meth:`SigmaBackend.estimate() <model.sigma.base.SigmaBackend.estimate>`" in out
    assert ":mod:`structured <model.sigma.structured>`" in out
    assert ":data:`LU_SOLVES <model.sigma.exact.LU_SOLVES>`" in out
    # A name the module does not have is left for Sphinx (and its warning).
    assert ccgame_xref.qualify_roles(":func:`no_such_name`", "model.game") == ":func:`no_such_name`"


def test_lazily_exported_names_are_documented_like_the_others():
    """A package whose __init__ exports through a module ``__getattr__`` gets the same lists."""
    lazy = type(sys)("lazy_package")
    targets = {"solve": ccgame_api.classify, "Thing": ValueError, "LIMIT": 3}

    def lazy_getattr(name):
        try:
            return targets[name]
        except KeyError:
            raise AttributeError(name) from None

    lazy.__all__ = list(targets)
    lazy.__getattr__ = lazy_getattr
    assert "solve" not in vars(lazy)
    kinds = ccgame_api.public_names(lazy)
    assert (
        kinds["functions"] == ["solve"]
        and kinds["exceptions"] == ["Thing"]
        and kinds["constants"] == ["LIMIT"]
    )


def test_a_name_missing_from_its_module_is_an_error_not_a_silent_gap():
    fake = type(sys)("fake_module")
    fake.__all__ = ["absent"]
    with pytest.raises(AttributeError, match="absent"):
        ccgame_api.public_names(fake)


# ----------------------------------------------------------------------------- numpydoc sections


def _documented(section) -> set[str]:
    names = set()
    for entry in section:
        for part in entry.name.split(","):
            names.add(part.strip().lstrip("*"))
    return names


def _returns_something(func) -> bool:
    """Whether a function returns a value: its annotation, else a ``return value`` or ``yield`` in its body."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return False
    ann = sig.return_annotation
    if ann is not inspect.Signature.empty:
        return ann not in (None, "None", "NoReturn", "Never") and ann is not type(None)
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):
        return False
    body = tree.body[0]
    for node in ast.walk(body):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)) and node is not body:
            continue
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        if (
            isinstance(node, ast.Return)
            and node.value is not None
            and not (isinstance(node.value, ast.Constant) and node.value.value is None)
        ):
            return True
    return False


def _parameters(obj) -> list[str]:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]


def _own_init(cls) -> bool:
    """Whether the class takes constructor arguments of its own (not an exception's inherited *args)."""
    return any(
        "__init__" in vars(k)
        for k in cls.__mro__
        if k not in (object, BaseException, Exception)
        and not (issubclass(k, BaseException) and k.__module__ == "builtins")
    )


def docstring_problems(obj) -> list[str]:
    """What a public class or function's docstring lacks, by numpydoc's sections."""
    if not inspect.getdoc(obj):
        return ["no docstring"]
    problems = []
    try:
        doc = (
            docscrape.ClassDoc(obj, config={"show_class_members": False})
            if inspect.isclass(obj)
            else docscrape.FunctionDoc(obj)
        )
    except Exception as exc:  # noqa: BLE001 - numpydoc's parse errors are the finding
        return [f"docstring does not parse as numpydoc: {exc}"]
    if inspect.isclass(obj):
        params = _parameters(obj) if _own_init(obj) else []
        documented = _documented(doc["Parameters"]) | _documented(doc["Attributes"])
        if params and not (doc["Parameters"] or doc["Attributes"]):
            problems.append("no Parameters (or, for a dataclass, Attributes) section")
    else:
        params = _parameters(obj)
        documented = _documented(doc["Parameters"])
        if params and not doc["Parameters"]:
            problems.append("no Parameters section")
        if _returns_something(obj) and not (doc["Returns"] or doc["Yields"]):
            problems.append("no Returns section")
    undocumented = [p for p in params if p not in documented]
    if documented and undocumented:
        problems.append(f"parameters not documented: {', '.join(undocumented)}")
    return problems


@pytest.mark.parametrize("name, obj", PUBLIC, ids=[name for name, _ in PUBLIC])
def test_public_docstring_has_its_numpydoc_sections(name, obj):
    problems = docstring_problems(obj)
    assert not problems, f"{name}: {'; '.join(problems)}"


@pytest.mark.parametrize("name, func", METHODS, ids=[name for name, _ in METHODS])
def test_public_method_docstring_has_its_numpydoc_sections(name, func):
    """A public method of a public class: a docstring, Parameters for its arguments, Returns where it returns."""
    problems = docstring_problems(func)
    assert not problems, f"{name}: {'; '.join(problems)}"


def test_the_checks_cover_every_public_module_and_the_methods_of_its_classes():
    names = {name for name, _ in PUBLIC}
    for expected in (
        "model.Game",
        "model.sigma.resolve_sigma",
        "nash.sweeps.read_rows",
        "nash.plot.save_figure",
    ):
        assert expected in names, expected
    assert not any(name.startswith("ccgame.") for name in names)  # the facade's names are checked at home
    methods = {name for name, _ in METHODS}
    for expected in ("model.Game.replace", "model.Game.from_dict", "nash.SolveResult.format"):
        assert expected in methods, expected
    assert not any(name.rpartition(".")[2].startswith("_") for name in methods)


def test_the_docstring_check_finds_missing_sections():
    def undocumented(a, b):
        return a + b

    def documented(a, b):
        """Add.

        Parameters
        ----------
        a, b : float
            Terms.

        Returns
        -------
        float
        """
        return a + b

    assert docstring_problems(undocumented) == ["no docstring"]
    undocumented.__doc__ = "Add two numbers."
    assert docstring_problems(undocumented) == ["no Parameters section", "no Returns section"]
    assert docstring_problems(documented) == []


# ----------------------------------------------------------------------------- doctests


def _package_modules(package: str) -> list[str]:
    module = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(module.__path__, prefix=package + "."):
        names.append(info.name)
    return names


def _doctests() -> list[tuple[str, doctest.DocTest]]:
    finder = doctest.DocTestFinder(exclude_empty=True)
    out = []
    for package in DOCTEST_PACKAGES:
        for modname in _package_modules(package):
            module = importlib.import_module(modname)
            for test in finder.find(module):
                runnable = [ex for ex in test.examples if not ex.options.get(doctest.SKIP, False)]
                if runnable:
                    out.append((test.name, test))
    return sorted(out, key=lambda t: t[0])


DOCTESTS = _doctests()


def test_some_docstring_examples_run():
    assert DOCTESTS, "no docstring example outside +SKIP was found in model or nash"


@pytest.mark.parametrize("name, test", DOCTESTS, ids=[name for name, _ in DOCTESTS])
def test_docstring_examples_run(name, test, monkeypatch):
    monkeypatch.chdir(ROOT)  # examples name files as examples/scalar.toml
    runner = doctest.DocTestRunner(optionflags=DOCTEST_FLAGS)
    out: list[str] = []
    runner.run(test, out=out.append)
    assert runner.failures == 0, "".join(out)


# ----------------------------------------------------------------------------- the site's data


def _directives(pattern: str) -> list[tuple[str, str, str]]:
    """``(page, argument, options block)`` of every use of a directive in the site's Markdown pages."""
    found = []
    for page in sorted(DOCS.glob("*.md")):
        text = page.read_text(encoding="utf-8")
        for m in re.finditer(rf"```{{{pattern}}} (\S+)\n((?::[^\n]*\n)*)```", text):
            found.append((page.name, m.group(1), m.group(2)))
    return found


def test_every_table_the_site_renders_exists_with_its_stamp():
    uses = _directives("ccgame-table")
    assert uses
    for page, arg, options in uses:
        path = DOCS / arg
        assert path.exists(), f"{page}: {arg} does not exist"
        record = json.loads(path.read_text(encoding="utf-8"))
        assert record["format"] == "ccgame-data/1" and {"date", "cpu", "cores"} <= set(record["stamp"])
        m = re.search(r":table: (\S+)", options)
        name = m.group(1) if m else None
        tables = record["tables"]
        assert (name in tables) if name else len(tables) == 1, f"{page}: {arg} table {name}"
        for t in tables.values():
            assert all(len(row) == len(t["columns"]) for row in t["rows"])


def test_constants_the_site_quotes_are_formatted_from_the_code():
    import ccgame_code

    from model.sigma.base import MAX_FLOPS, MAX_MEMORY

    assert ccgame_code.import_value("model.sigma.base.MAX_MEMORY") == MAX_MEMORY
    assert ccgame_code.format_value(MAX_MEMORY, "GiB") == f"{MAX_MEMORY / 2**30:g} GiB"
    mantissa, exponent = f"{MAX_FLOPS:.0e}".split("e")
    assert ccgame_code.format_value(MAX_FLOPS, ".0e") == f"{mantissa}e{int(exponent)}"
    assert ccgame_code.format_value(0.1, ".0%") == "10%" and ccgame_code.short_float(1e-4) == "1e-4"
    with pytest.raises(ImportError, match="NO_SUCH"):
        ccgame_code.import_value("model.sigma.base.NO_SUCH")
    uses = _roles("ccgame-const")
    assert uses
    for _, name in uses:
        ccgame_code.import_value(name.partition("|")[0])  # every constant a page quotes exists


def test_the_option_tables_list_every_method_and_option_the_classes_declare():
    import ccgame_code

    from nash.best_response.registry import BR_METHODS, make_best_response_method
    from nash.equilibrium.registry import METHODS, method_class

    eq = dict(ccgame_code.method_options("equilibrium"))
    assert list(eq) == list(METHODS)
    assert all([o.name for o in eq[m]] == [o.name for o in method_class(m).options] for m in METHODS)
    br = dict(ccgame_code.method_options("best-response"))
    assert list(br) == list(BR_METHODS)
    assert all(br[m] == list(make_best_response_method(m).options) for m in BR_METHODS)
    with pytest.raises(ValueError, match="equilibrium"):
        ccgame_code.method_options("sweep")
    assert {arg for _, arg, _ in _directives("ccgame-method-options")} == {"equilibrium", "best-response"}


def _roles(name: str) -> list[tuple[str, str]]:
    """``(page, text)`` of every use of a role in the site's Markdown pages."""
    return [
        (page.name, m.group(1))
        for page in sorted(DOCS.glob("*.md"))
        for m in re.finditer(rf"{{{name}}}`([^`]+)`", page.read_text(encoding="utf-8"))
    ]


def test_every_transcript_the_site_shows_was_recorded():
    uses = _directives("ccgame-transcript")
    assert uses
    index = json.loads((DOCS / "data" / "transcripts" / "transcripts.json").read_text(encoding="utf-8"))
    for page, name, _ in uses:
        assert name in index["results"], f"{page}: transcript {name} is not recorded"
        text = (DOCS / "data" / "transcripts" / f"{name}.txt").read_text(encoding="utf-8")
        assert text.startswith(f"$ {index['results'][name]['command']}\n")


def test_every_example_script_has_a_gallery_run_and_its_recorded_output():
    sys.path.insert(0, str(DOCS))
    runs = importlib.import_module("generate_gallery").RUNS
    for script in sorted((ROOT / "examples").glob("*.py")):
        assert script.stem in runs, f"examples/{script.name} is not in docs/generate_gallery.py RUNS"
        assert (DOCS / "gallery" / "outputs" / f"{script.stem}.txt").exists(), script.name
        assert (DOCS / "gallery" / "outputs" / f"{script.stem}.json").exists(), script.name


# ----------------------------------------------------------------------------- README


README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_readme_is_the_front_door_not_the_manual():
    assert len(README.splitlines()) <= README_MAX_LINES
    for word in ("this session", "goal met", "previous session", "an earlier version"):
        assert word not in README.lower(), word


def test_readme_first_solve_is_the_recorded_transcript():
    recorded = (DOCS / "data" / "transcripts" / "solve_scalar.txt").read_text(encoding="utf-8")
    assert f"```console\n{recorded}```" in README


def test_readme_commands_and_python_run_in_order_on_a_clean_tree(tmp_path, monkeypatch, capsys):
    """Every ``ccgame`` command and Python block README shows runs as shown, in README's order,
    from a directory that holds only ``examples/`` (a fresh clone's files; nothing left by a
    previous command but what README's own commands wrote)."""
    from nash.cli import main

    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    steps = []
    for m in re.finditer(r"```(console|sh|python)\n(.*?)```", README, re.DOTALL):
        lang, body = m.groups()
        if lang == "python":
            steps.append(("python", body))
            continue
        for line in body.splitlines():
            if lang == "console" and not line.startswith("$ "):
                continue  # a command's output
            cmd = line.removeprefix("$ ").split("#")[0].strip()
            for part in cmd.split("&&"):
                part = part.strip()
                if part.startswith("ccgame "):
                    steps.append(("ccgame", part))
    assert any(kind == "python" for kind, _ in steps) and any(kind == "ccgame" for kind, _ in steps)
    for kind, body in steps:
        if kind == "python":
            exec(compile(body, "README.md", "exec"), {"__name__": "__readme__"})  # noqa: S102 - README's own code
        else:
            status = main(shlex.split(body)[1:])
            _, err = capsys.readouterr()
            assert status == 0, f"{body}: exit {status}\n{err}"
    # What README's commands write stays out of a clone's `git status`: each file is ignored.
    written = sorted(set(os.listdir(tmp_path)) - {"examples"})
    ignored = [ln.strip().lstrip("/") for ln in (ROOT / ".gitignore").read_text().splitlines()]
    ignored = [pat for pat in ignored if pat and not pat.startswith("#")]
    assert written, "README's commands wrote nothing"
    for name in written:
        assert any(fnmatch.fnmatch(name, pat.rstrip("/")) for pat in ignored), f"{name} is not in .gitignore"


PAGES_WITH_PYTHON = sorted(
    p.name for p in DOCS.glob("*.md") if "```python\n" in p.read_text(encoding="utf-8")
)


@pytest.mark.parametrize("page", PAGES_WITH_PYTHON)
def test_the_python_blocks_of_a_page_run_in_order(page, tmp_path, monkeypatch):
    """Each guide page's Python blocks run as shown, in order, in one namespace, from a directory
    that holds only ``examples/``."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    text = (DOCS / page).read_text(encoding="utf-8")
    namespace: dict = {"__name__": f"__docs_{page}__"}
    for body in re.findall(r"```python\n(.*?)```", text, re.DOTALL):
        exec(compile(body, page, "exec"), namespace)  # noqa: S102 - the page's own code
