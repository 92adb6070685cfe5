"""The API reference, written at build time from each public module's ``__all__``.

When the configuration is read (before Sphinx lists the sources), :func:`write_reference` writes ``docs/reference/index.rst``
and one page per module of :data:`API_MODULES`: the module's docstring, then
its ``__all__`` sorted into classes, functions and exceptions (each an
autosummary entry with a generated page of its own, under
``docs/reference/generated/``) and constants (their value and ``#:`` comment).
Names are looked up with ``getattr`` on the module, so names a package
exports lazily (a module ``__getattr__``) are documented like the others.
Generated pages of names no longer exported are removed, so a narrowed
``__all__`` never leaves an orphan page behind.

``tests/test_docs.py`` reads :func:`reference_pages` to check that every public
class and function has a page.
"""

from __future__ import annotations

import importlib
import inspect
import sys
from pathlib import Path
from types import ModuleType

#: The documented modules, in the order of the reference's table of contents.
API_MODULES = (
    "ccgame",
    "model",
    "model.sigma",
    "nash",
    "nash.best_response",
    "nash.equilibrium",
    "nash.analysis",
    "nash.sweeps",
    "nash.compare",
    "nash.gradient",
    "nash.plot",
    "nash.cli",
)
#: Modules documented when they can be imported (the facade is optional in a source tree without it).
OPTIONAL_MODULES = frozenset({"ccgame"})
#: The kinds of public name, in the order of a module's page; those in PAGE_KINDS get a page each.
KINDS = ("classes", "functions", "exceptions", "constants", "modules")
PAGE_KINDS = ("classes", "functions", "exceptions")
KIND_TITLES = {
    "classes": "Classes",
    "functions": "Functions",
    "exceptions": "Exceptions",
    "constants": "Constants",
    "modules": "Submodules",
}
VALUE_WIDTH = 70

DOCS = Path(__file__).resolve().parents[1]
REFERENCE = DOCS / "reference"
GENERATED = REFERENCE / "generated"

INDEX_INTRO = """\
API reference
=============

Every public name of the packages, generated from their ``__all__``: the
facade :mod:`ccgame` (where present), the model (:mod:`model`, up to the
costs) and the solving side (:mod:`nash`), with the subpackages users call
directly.  The guide to using them is :doc:`../api_guide`.
"""


def classify(obj: object) -> str:
    """The kind of a public name: one of :data:`KINDS`."""
    if inspect.ismodule(obj):
        return "modules"
    if inspect.isclass(obj):
        return "exceptions" if issubclass(obj, BaseException) else "classes"
    if callable(obj):
        return "functions"
    return "constants"


def import_optional(modname: str) -> ModuleType | None:
    """The module, or ``None`` for an optional one that is not there."""
    try:
        return importlib.import_module(modname)
    except ModuleNotFoundError as exc:
        if modname in OPTIONAL_MODULES and exc.name == modname:
            return None
        raise


def public_names(module: ModuleType) -> dict[str, list[str]]:
    """The module's ``__all__`` by kind, each list sorted (case-insensitively).

    Raises
    ------
    AttributeError
        If the module has no ``__all__`` or lists a name it does not export.
    """
    names = getattr(module, "__all__", None)
    if names is None:
        raise AttributeError(f"{module.__name__} has no __all__: the reference lists exactly its __all__")
    out: dict[str, list[str]] = {k: [] for k in KINDS}
    for name in names:
        try:
            obj = getattr(module, name)
        except AttributeError as exc:
            raise AttributeError(
                f"{module.__name__}.__all__ lists {name!r}, which it does not export"
            ) from exc
        out[classify(obj)].append(name)
    return {k: sorted(v, key=str.lower) for k, v in out.items()}


def constant_comment(module: ModuleType, name: str) -> str:
    """The ``#:`` comment of a constant, searched in the module and its loaded submodules."""
    from sphinx.pycode import ModuleAnalyzer, PycodeError

    prefix = module.__name__ + "."
    candidates = [module.__name__] + sorted(m for m in list(sys.modules) if m.startswith(prefix))
    for modname in candidates:
        try:
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except PycodeError:
            continue
        if ("", name) in docs:
            return "\n".join(docs[("", name)]).strip()
    return ""


def _value_text(value: object) -> str:
    text = " ".join(repr(value).split())
    return text if len(text) <= VALUE_WIDTH else text[: VALUE_WIDTH - 4] + " ..."


ROLES = {"classes": "class", "functions": "func", "exceptions": "exc"}


def api_entries() -> dict[str, dict[str, list[tuple[str, str | None]]]]:
    """Every documented module's public names by kind, each with the page that documents it.

    An object exported by several modules (``model.ExactSigma`` and
    ``model.sigma.ExactSigma``) gets one page, under the first module of
    :data:`API_MODULES` that exports it; the others link to that page.

    Returns
    -------
    dict
        ``{module name: {kind: [(name, home), ...]}}`` where ``home`` is
        ``None`` for a name documented on a page of its own, else the full
        name whose page documents the same object.
    """
    homes: dict[int, str] = {}
    out = {}
    for modname in API_MODULES:
        module = import_optional(modname)
        if module is None:
            continue
        kinds = public_names(module)
        entries: dict[str, list[tuple[str, str | None]]] = {}
        for kind, names in kinds.items():
            entries[kind] = []
            for name in names:
                home = None
                if kind in PAGE_KINDS:
                    key = id(getattr(module, name))
                    home = homes.get(key)
                    if home is None:
                        homes[key] = f"{modname}.{name}"
                entries[kind].append((name, home))
        out[modname] = entries
    return out


def module_page(modname: str, entries: dict[str, list[tuple[str, str | None]]], page_names: set[str]) -> str:
    """The reStructuredText of one module's reference page.

    ``page_names`` are the full names with a page of their own: a module
    whose name is also one of them (``nash.best_response`` is a subpackage and
    a function) is described without an index entry, so that the two do not
    collide.
    """
    module = importlib.import_module(modname)
    lines = [f"``{modname}``", "=" * (len(modname) + 4), "", f".. automodule:: {modname}", "   :no-members:"]
    if modname in page_names:
        lines.append("   :no-index:")
    lines += ["", f".. currentmodule:: {modname}", ""]
    for kind in KINDS:
        items = entries.get(kind, [])
        if not items:
            continue
        lines += [KIND_TITLES[kind], "-" * len(KIND_TITLES[kind]), ""]
        if kind in PAGE_KINDS:
            own = [name for name, home in items if home is None]
            if own:
                lines += [".. autosummary::", "   :toctree: generated/", "   :nosignatures:", ""]
                lines += [f"   {name}" for name in own]
                lines.append("")
            aliases = [(name, home) for name, home in items if home is not None]
            if aliases:
                lines += ["Also exported here, documented under another name:", ""]
                lines += [f"* ``{name}``: :{ROLES[kind]}:`{home}`" for name, home in aliases]
                lines.append("")
        elif kind == "modules":
            lines += [f"* :mod:`{getattr(module, name).__name__}`" for name, _ in items]
            lines.append("")
        else:
            for name, _ in items:
                comment = constant_comment(module, name)
                lines += [f".. py:data:: {name}", f"   :value: {_value_text(getattr(module, name))}", ""]
                if comment:
                    lines += ["   " + ln if ln else "" for ln in comment.splitlines()]
                    lines.append("")
    return "\n".join(lines)


def own_pages(entries: dict[str, dict[str, list[tuple[str, str | None]]]]) -> set[str]:
    """The full names documented on a page of their own."""
    return {
        f"{modname}.{name}"
        for modname, kinds in entries.items()
        for kind in PAGE_KINDS
        for name, home in kinds.get(kind, [])
        if home is None
    }


def reference_pages() -> dict[str, str]:
    """``{module name: page text}`` for every importable module of :data:`API_MODULES`."""
    entries = api_entries()
    pages = own_pages(entries)
    return {modname: module_page(modname, kinds, pages) for modname, kinds in entries.items()}


def documented_names(pages: dict[str, str]) -> set[str]:
    """The full names given a page of their own by the autosummary lists of ``pages``."""
    out = set()
    for modname, text in pages.items():
        inside = False
        for line in text.splitlines():
            if line.startswith(".. autosummary::"):
                inside = True
                continue
            if inside and line.startswith("   ") and not line.strip().startswith(":"):
                out.add(f"{modname}.{line.strip()}")
            elif inside and line and not line.startswith(" "):
                inside = False
    return out


def _write_if_changed(path: Path, text: str) -> None:
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def index_page(modnames: list[str]) -> str:
    """The reference's index: the introduction and a table of contents of the module pages."""
    return "\n".join(
        [INDEX_INTRO, ".. toctree::", "   :maxdepth: 1", ""] + [f"   {m}" for m in modnames] + [""]
    )


def write_reference(app=None, config=None) -> None:
    """Write the reference pages (the ``config-inited`` hook: before Sphinx lists the sources)."""
    REFERENCE.mkdir(exist_ok=True)
    GENERATED.mkdir(exist_ok=True)
    pages = reference_pages()
    _write_if_changed(REFERENCE / "index.rst", index_page(list(pages)))
    for modname, text in pages.items():
        _write_if_changed(REFERENCE / f"{modname}.rst", text)
    keep = {f"{m}.rst" for m in pages} | {"index.rst"}
    for stale in REFERENCE.glob("*.rst"):
        if stale.name not in keep:
            stale.unlink()
    wanted = {f"{name}.rst" for name in documented_names(pages)}
    for stale in GENERATED.glob("*.rst"):
        if stale.name not in wanted:
            stale.unlink()


def setup(app):
    app.connect("config-inited", write_reference)  # before the sources are listed
    return {"parallel_read_safe": True, "parallel_write_safe": True}
