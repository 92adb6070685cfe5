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

#: The packages whose __all__ is the public API the reference must cover.
PUBLIC_PACKAGES = ("ccgame", "model", "nash")
#: Packages whose modules' docstring examples run as doctests.
DOCTEST_PACKAGES = ("model", "nash", "ccgame")
README_MAX_LINES = 250
DOCTEST_FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def public_objects() -> list[tuple[str, object]]:
    """``(full name, object)`` of every class and function in the public packages' __all__, once each."""
    seen: set[int] = set()
    out = []
    for modname in PUBLIC_PACKAGES:
        module = ccgame_api.import_optional(modname)
        if module is None:
            continue
        for name in module.__all__:
            obj = getattr(module, name)
            if ccgame_api.classify(obj) in ccgame_api.PAGE_KINDS and id(obj) not in seen:
                seen.add(id(obj))
                out.append((f"{modname}.{name}", obj))
    return out


PUBLIC = public_objects()


# ----------------------------------------------------------------------------- reference pages


def test_every_public_class_and_function_has_a_reference_page():
    entries = ccgame_api.api_entries()
    pages = ccgame_api.reference_pages()
    documented = ccgame_api.documented_names(pages)
    missing = []
    for modname in PUBLIC_PACKAGES:
        if modname not in entries:
            assert ccgame_api.import_optional(modname) is None, f"{modname} is importable but has no page"
            continue
        for kind in ccgame_api.PAGE_KINDS:
            for name, home in entries[modname][kind]:
                target = home or f"{modname}.{name}"
                if target not in documented:
                    missing.append(f"{modname}.{name}")
                if home is not None:
                    assert f":`{home}`" in pages[modname], f"{modname}.{name} does not link to {home}"
    assert not missing, f"public names without a reference page: {missing}"


def test_the_reference_covers_every_module_and_is_in_the_site_s_table_of_contents():
    pages = ccgame_api.reference_pages()
    for modname in ccgame_api.API_MODULES:
        if modname not in ccgame_api.OPTIONAL_MODULES:
            assert modname in pages, modname
    index = ccgame_api.index_page(list(pages))
    assert all(f"   {m}" in index.splitlines() for m in pages)
    assert re.search(r"^reference/index$", (DOCS / "index.md").read_text(encoding="utf-8"), re.MULTILINE)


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
    module = ccgame_api.import_optional(package)
    if module is None:
        return []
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
