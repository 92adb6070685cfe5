"""The API reference, written at build time from each module's ``__all__``.

When the configuration is read (before Sphinx lists the sources),
:func:`write_reference` writes ``docs/reference/index.rst`` and one page per
module:

* the public modules (:data:`API_MODULES`): the module's docstring, then its
  ``__all__`` sorted into classes, functions and exceptions (each an
  autosummary entry with a generated page of its own, under
  ``docs/reference/generated/``) and constants (their value and ``#:``
  comment);
* every other module of :data:`MODULE_PACKAGES` (``model.cache``,
  ``nash.options``, ...): its docstring, its constants, and the classes and
  functions of its ``__all__`` that no public module exports, documented on
  the page itself.

Each object is documented once, on its *home*: the first public module of
:data:`API_MODULES` that exports it (``model.Game``, ``nash.solve``,
``nash.sweeps.read_rows``), the facade :data:`FACADE` last, then the module
that defines it.  Every other module that exports it links to that page, and
every other name of it (``ccgame.Game``, ``model.game.Game``,
``nash.equilibrium.solve``) is an *alias* that :mod:`ccgame_xref` resolves to
the home, so a cross-reference may use any of them.

Names are looked up with ``getattr`` on the module, so names a package exports
lazily (a module ``__getattr__``) are documented like the others.  Pages of
names no longer exported are removed, so a narrowed ``__all__`` never leaves
an orphan page behind.  ``tests/test_docs.py`` reads :func:`reference` to check
that every public class and function has a page.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import importlib
import importlib.util
import inspect
import pkgutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

#: The public modules, in the order of the reference's table of contents (the facade first).
API_MODULES = (
    "ccgame",
    "model",
    "model.sigma",
    "model.policies",
    "nash",
    "nash.best_response",
    "nash.equilibrium",
    "nash.schedules",
    "nash.analysis",
    "nash.sweeps",
    "nash.compare",
    "nash.gradient",
    "nash.plot",
    "nash.cli",
)
#: The facade: it re-exports ``model`` and ``nash``, so its names are homed on their pages, never here.
FACADE = "ccgame"
#: The packages every module of which gets a page.
MODULE_PACKAGES = ("model", "nash")
#: Packages whose modules get no page of their own: the command modules, which the command-line
#: reference (``docs/cli.md``) documents from the parser they build.
UNDOCUMENTED_PACKAGES = ("nash.cli",)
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
#: The role that links to a name of each kind.
ROLES = {"classes": "class", "functions": "func", "exceptions": "exc", "constants": "data", "modules": "mod"}
#: The autodoc directive that documents an internal name of each kind on its module's page.
AUTODOC = {"classes": "autoclass", "functions": "autofunction", "exceptions": "autoexception"}
VALUE_WIDTH = 70

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
REFERENCE = DOCS / "reference"
GENERATED = REFERENCE / "generated"

INDEX_INTRO = """API reference
=============

Every public name of the packages, generated from their ``__all__``: the
model (:mod:`model`, up to the costs) and the solving side (:mod:`nash`), with
the subpackages users call directly, and the facade :mod:`ccgame`, which
re-exports both (its page links to theirs).  The guide to using them is
:doc:`../api_guide`.

.. toctree::
   :maxdepth: 1
"""

MODULES_INTRO = """
Every module
------------

Each module of :mod:`model` and :mod:`nash` has a page of its own: its
docstring, its constants, and the names of its ``__all__``.  A name one of the
modules above exports links to its page there; the others are internal
helpers, documented for readers of the code (they may change without notice).
The command modules of :mod:`nash.cli` are documented by :doc:`../cli`,
generated from the parser they build.

.. toctree::
   :maxdepth: 1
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


def internal_modules() -> list[str]:
    """Every module of :data:`MODULE_PACKAGES` but those of :data:`API_MODULES` and :data:`UNDOCUMENTED_PACKAGES`."""
    out = []
    for package in MODULE_PACKAGES:
        path = importlib.import_module(package).__path__
        out += [info.name for info in pkgutil.walk_packages(path, prefix=package + ".")]
    skip = tuple(f"{p}." for p in UNDOCUMENTED_PACKAGES)
    return sorted(m for m in out if m not in API_MODULES and not m.startswith(skip))


# ----------------------------------------------------------------------------- where constants live


@functools.cache
def _module_tree(modname: str) -> ast.Module | None:
    module = importlib.import_module(modname)
    file = getattr(module, "__file__", None)
    if not file or not file.endswith(".py"):
        return None
    return ast.parse(Path(file).read_text(encoding="utf-8"))


def _assigns(tree: ast.Module, name: str) -> bool:
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
        if isinstance(node, (ast.Assign, ast.AnnAssign)) and any(
            isinstance(t, ast.Name) and t.id == name for t in targets
        ):
            return True
    return False


def _imported_from(modname: str, tree: ast.Module, name: str) -> str | None:
    """The module ``modname`` imports ``name`` from (``from X import name``, also under TYPE_CHECKING)."""
    package = modname if _is_package(modname) else modname.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and any(a.name == name and a.asname is None for a in node.names):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                return f"{base}.{node.module}" if node.module else base
            return node.module
    return None


def _is_package(modname: str) -> bool:
    return hasattr(importlib.import_module(modname), "__path__")


def constant_origin(modname: str, name: str) -> str:
    """The module whose source assigns the constant ``name`` that ``modname`` exports.

    Follows ``from X import name`` from module to module; where that chain ends
    (a star import), the module of :data:`MODULE_PACKAGES` that assigns a name
    spelt alike to the very same value; else ``modname`` itself.
    """
    start, seen = modname, set()
    while modname not in seen:
        seen.add(modname)
        tree = _module_tree(modname)
        if tree is None:
            break
        if _assigns(tree, name):
            return modname
        source = _imported_from(modname, tree, name)
        if source is None or importlib.util.find_spec(source) is None:
            break
        modname = source
    value = getattr(importlib.import_module(start), name)
    for other in _package_modules():
        tree = _module_tree(other)
        if tree is not None and _assigns(tree, name) and getattr(sys.modules[other], name, None) is value:
            return other
    return start


@functools.cache
def _package_modules() -> tuple[str, ...]:
    for package in MODULE_PACKAGES:
        importlib.import_module(package)
    return tuple(API_MODULES[1:]) + tuple(internal_modules())


def constant_comment(modname: str, name: str) -> str:
    """The ``#:`` comment of a constant in the module that assigns it ("" when it has none)."""
    from sphinx.pycode import ModuleAnalyzer, PycodeError

    try:
        docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
    except PycodeError:
        return ""
    return "\n".join(docs.get(("", name), [])).strip()


def commented_constants(modname: str) -> list[str]:
    """The module's own constants outside ``__all__`` that have a ``#:`` comment (the docstrings name them)."""
    from sphinx.pycode import ModuleAnalyzer, PycodeError

    module = importlib.import_module(modname)
    try:
        docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
    except PycodeError:
        return []
    exported = set(getattr(module, "__all__", ()))
    names = [
        name
        for scope, name in docs
        if scope == "" and not name.startswith("_") and name not in exported and hasattr(module, name)
    ]
    return sorted((n for n in names if classify(getattr(module, n)) == "constants"), key=str.lower)


def _value_text(value: object) -> str:
    text = " ".join(repr(value).split())
    return text if len(text) <= VALUE_WIDTH else text[: VALUE_WIDTH - 4] + " ..."


def summary_line(obj: object) -> str:
    """The first sentence line of an object's docstring ("" when it has none)."""
    doc = inspect.getdoc(obj) if not isinstance(obj, (int, float, str, tuple, dict, frozenset)) else None
    return doc.strip().splitlines()[0].strip() if doc else ""


# ----------------------------------------------------------------------------- homes and aliases


@dataclass
class Reference:
    """Every documented module's names, where each is documented, and every other name it goes by.

    Attributes
    ----------
    modules : list of str
        The public modules present, then :func:`internal_modules`.
    entries : dict
        ``{module: {kind: [(name, home), ...]}}``; ``home`` is ``None`` where
        this module documents the name, else the full name it is documented as.
    homes : dict
        ``{full name documented: kind}``.
    aliases : dict
        ``{other full name: full name documented}``: the name under every
        module that exports it, and for classes and functions the real
        ``__module__.__qualname__``.
    """

    modules: list[str] = field(default_factory=list)
    entries: dict[str, dict[str, list[tuple[str, str | None]]]] = field(default_factory=dict)
    homes: dict[str, str] = field(default_factory=dict)
    aliases: dict[str, str] = field(default_factory=dict)

    def canonical(self, name: str) -> str:
        """The documented full name of ``name``, or of its longest aliased prefix with the rest kept."""
        if name in self.homes:
            return name
        parts = name.split(".")
        for k in range(len(parts), 0, -1):
            head = ".".join(parts[:k])
            if head in self.aliases:
                return ".".join([self.aliases[head], *parts[k:]])
        return name


def _key(module: ModuleType, name: str, kind: str) -> tuple:
    if kind == "constants":
        return ("constant", constant_origin(module.__name__, name), name)
    return ("object", id(getattr(module, name)))


def _home_order(modnames: list[str]) -> list[str]:
    """Public modules but the facade, then the facade, then the internal ones (the defining module first)."""
    public = [m for m in modnames if m in API_MODULES and m != FACADE]
    return public + [m for m in modnames if m == FACADE] + [m for m in modnames if m not in API_MODULES]


def _real_name(obj: object) -> str | None:
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    return f"{module}.{qualname}" if module and qualname and "<" not in qualname else None


@functools.cache
def reference() -> Reference:
    """The reference's names, homes and aliases (computed once per build)."""
    modnames = list(API_MODULES) + internal_modules()
    kinds = {m: public_names(importlib.import_module(m)) for m in modnames}
    for m in modnames:
        kinds[m]["constants"] = sorted(kinds[m]["constants"] + commented_constants(m), key=str.lower)
    homes: dict[tuple, str] = {}
    # The defining module documents an internal object before any other internal module that re-exports it.
    for modname in _home_order(modnames):
        module = importlib.import_module(modname)
        for kind in (*PAGE_KINDS, "constants"):
            for name in kinds[modname][kind]:
                key = _key(module, name, kind)
                defined_here = (
                    constant_origin(modname, name) == modname
                    if kind == "constants"
                    else getattr(getattr(module, name), "__module__", None) == modname
                )
                if key not in homes and (modname in API_MODULES or defined_here):
                    homes[key] = f"{modname}.{name}"
    ref = Reference(modules=modnames)
    for modname in _home_order(modnames):
        module = importlib.import_module(modname)
        for kind in (*PAGE_KINDS, "constants"):
            for name in kinds[modname][kind]:
                full = f"{modname}.{name}"
                home = homes.setdefault(_key(module, name, kind), full)
                ref.homes.setdefault(home, kind)
                if home != full:
                    ref.aliases[full] = home
                real = _real_name(getattr(module, name)) if kind != "constants" else None
                if real and real != home:
                    ref.aliases.setdefault(real, home)
                if kind == "constants":
                    origin = f"{constant_origin(modname, name)}.{name}"
                    if origin != home:
                        ref.aliases.setdefault(origin, home)
    for modname in modnames:  # in table-of-contents order
        module = importlib.import_module(modname)
        ref.entries[modname] = {
            kind: [
                (name, None if (home := ref.canonical(f"{modname}.{name}")) == f"{modname}.{name}" else home)
                for name in kinds[modname][kind]
            ]
            for kind in KINDS
        }
    return ref


# ----------------------------------------------------------------------------- the pages


def _alias_lines(module: ModuleType, kind: str, aliases: list[tuple[str, str]]) -> list[str]:
    if module.__name__ == FACADE:
        lines = ["Each is documented where the code lives:", ""]
    else:
        lines = ["Also exported here, documented under another name:", ""]
    from ccgame_xref import qualify_roles  # the summary's roles, read where the object is defined

    for name, home in aliases:
        obj = getattr(module, name)
        summary = summary_line(obj) if kind != "constants" else ""
        if summary and getattr(obj, "__module__", None):
            summary = qualify_roles(summary, obj.__module__)
        lines.append(f"* ``{name}``: :{ROLES[kind]}:`{home}`" + (f" — {summary}" if summary else ""))
    return [*lines, ""]


def module_page(modname: str, entries: dict[str, list[tuple[str, str | None]]], page_names: set[str]) -> str:
    """The reStructuredText of one module's reference page.

    ``page_names`` are the full names documented as objects: a module whose
    name is also one of them (``nash.best_response`` is a subpackage and a
    function) is described without an index entry, so that the two do not
    collide (:mod:`ccgame_xref` links to the page itself).
    """
    module = importlib.import_module(modname)
    public = modname in API_MODULES
    lines = [f"``{modname}``", "=" * (len(modname) + 4), "", f".. automodule:: {modname}", "   :no-members:"]
    if modname in page_names:
        lines.append("   :no-index:")
    lines += ["", f".. currentmodule:: {modname}", ""]
    for kind in KINDS:
        items = entries.get(kind, [])
        if not items:
            continue
        lines += [KIND_TITLES[kind], "-" * len(KIND_TITLES[kind]), ""]
        own = [name for name, home in items if home is None]
        aliases = [(name, home) for name, home in items if home is not None]
        if kind == "modules":
            lines += [f"* :mod:`{getattr(module, name).__name__}`" for name, _ in items]
            lines.append("")
            continue
        if kind in PAGE_KINDS and own and public:
            lines += [".. autosummary::", "   :toctree: generated/", "   :nosignatures:", ""]
            lines += [f"   {name}" for name in own]
            lines.append("")
        elif kind in PAGE_KINDS:
            for name in own:
                lines += [f".. {AUTODOC[kind]}:: {name}"]
                if kind != "functions":
                    lines.append("   :members:")
                    if getattr(module, name).__bases__ != (object,):  # "Bases: object" says nothing
                        lines.append("   :show-inheritance:")
                lines.append("")
        else:
            for name in own:
                lines += [f".. py:data:: {name}", f"   :value: {_value_text(getattr(module, name))}", ""]
                comment = constant_comment(modname, name)
                if comment:
                    lines += ["   " + ln if ln else "" for ln in comment.splitlines()]
                    lines.append("")
        if aliases:
            lines += _alias_lines(module, kind, aliases)
    return "\n".join(lines)


def reference_pages() -> dict[str, str]:
    """``{module name: page text}`` for every documented module."""
    ref = reference()
    return {modname: module_page(modname, ref.entries[modname], set(ref.homes)) for modname in ref.modules}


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
    """The reference's index: the public modules, then every other module."""
    public = [m for m in modnames if m in API_MODULES]
    internal = [m for m in modnames if m not in API_MODULES]
    lines = [INDEX_INTRO, *(f"   {m}" for m in public)]
    if internal:
        lines += [MODULES_INTRO, *(f"   {m}" for m in internal)]
    return "\n".join([*lines, ""])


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


def dataclass_signature(app, what, name, obj, options, signature, return_annotation):
    """The ``autodoc-process-signature`` hook: a dataclass's ``<factory>`` defaults as the call they make.

    ``inspect.signature`` shows a ``field(default_factory=dict)`` default as
    ``<factory>``, which is not Python: Sphinx's parser then misreads the whole
    signature.  It is shown as ``dict()``.
    """
    if what != "class" or not signature or "<factory>" not in signature or not dataclasses.is_dataclass(obj):
        return None
    for f in dataclasses.fields(obj):
        if f.init and f.default_factory is not dataclasses.MISSING:
            factory = getattr(f.default_factory, "__qualname__", "factory")
            signature = signature.replace("<factory>", f"{factory}()", 1)
    return signature, return_annotation


def setup(app):
    app.connect("autodoc-process-signature", dataclass_signature)
    app.connect("config-inited", write_reference)  # before the sources are listed
    return {"parallel_read_safe": True, "parallel_write_safe": True}
