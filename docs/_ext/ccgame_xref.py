"""Cross-references to the packages' names resolve under any name the code gives them.

Each object is documented once, under its home (``model.Game``, ``nash.solve``;
see :mod:`ccgame_api`).  Two hooks make the other names lead there:

* ``autodoc-process-docstring``: a role in a docstring whose target Python
  would find in the namespace of the module that defines the docstring (a
  name that module imports, like ``SigmaBackend`` in ``model/sigma/exact.py``;
  one of its own names, like ``:data:`MAX_POINTS```; a submodule of its
  package, like ``:mod:`surface``` in ``nash/sweeps/__init__.py``) gets that
  object's full name as its target, the text shown unchanged.  The summary
  lines autosummary takes from docstrings are rewritten alike.
* ``missing-reference``: a target Sphinx does not find is looked up again as
  the reference's home of that name (``ccgame.Game``, ``nash.equilibrium.solve``,
  ``model.game.Game`` → ``model.Game``), also relative to the page's current
  module and class and as Python would import it (``model.CostGraphs``); a
  member is also looked up on the class's bases, and an attribute without an
  entry of its own (a dataclass field, an instance attribute) links to its
  class; a module (for ``:mod:`` only: a ``:func:`` never lands on a module)
  links to its page.

A name the code has but the reference leaves out by design (a ``_private``
name, a name of a command module of :data:`ccgame_api.UNDOCUMENTED_PACKAGES`)
is shown as code without a link.  Anything else not found stays a warning, and
under ``nitpicky`` with ``-W`` an error: a dead link to an internal name fails
the build.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
import textwrap

from ccgame_api import UNDOCUMENTED_PACKAGES, constant_origin, reference
from sphinx.util.nodes import make_refnode

#: Where the generated module pages live, relative to the documentation's root.
REFERENCE_DIR = "reference"
#: A Python-domain role with a plain target: ``:func:`name``` (group 4 the target, with ``~`` or ``.``).
ROLE = re.compile(r"(:(?:py:)?(func|class|meth|data|attr|mod|exc|obj):`)([~.]*)([\w.]+)(`)")
#: Roles whose text Sphinx ends with "()".
CALL_ROLES = frozenset({"func", "meth"})


def _import(modname: str):
    try:
        return importlib.import_module(modname)
    except ImportError:
        return None


def python_name(modname: str, target: str, module_first: bool = False) -> str | None:
    """The full name of the object ``target`` names in the namespace of module ``modname``.

    Parameters
    ----------
    modname : str
        The module whose namespace is read (its submodules count as its names).
    target : str
        A dotted name; its first part is looked up, the rest kept.
    module_first : bool, optional
        Read the first part as a submodule of the package before its other
        names (for ``:mod:``: ``nash.analysis.efficiency`` is a module and a
        function the package exports).

    Returns
    -------
    str or None
        ``module.qualname`` of a class or function (its real name, wherever it
        is imported from), a module's name, ``origin.NAME`` of a constant;
        ``None`` when the namespace has no such name.
    """
    module = _import(modname)
    if module is None:
        return None
    first, _, rest = target.partition(".")
    tail = f".{rest}" if rest else ""
    package = modname if hasattr(module, "__path__") else modname.rpartition(".")[0]
    sub = _import(f"{package}.{first}") if package and (module_first or not hasattr(module, first)) else None
    if sub is not None:
        return sub.__name__ + tail
    try:
        obj = getattr(module, first)
    except AttributeError:
        return None
    if inspect.ismodule(obj):
        return obj.__name__ + tail
    qualname = getattr(obj, "__qualname__", None)
    if (inspect.isclass(obj) or inspect.isfunction(obj)) and qualname and "<" not in qualname:
        return f"{obj.__module__}.{qualname}{tail}"
    if callable(obj):
        return None
    return f"{constant_origin(modname, first)}.{first}{tail}"


def qualify_roles(text: str, modname: str) -> str:
    """``text`` with every role's target that the module's namespace knows made absolute.

    The text shown is kept: ``:func:`solve``` becomes
    ``:func:`solve() <nash.equilibrium.dispatch.solve>```.
    """

    def repl(m: re.Match) -> str:
        head, role, prefix, target, tail = m.groups()
        full = python_name(modname, target, module_first=role == "mod")
        if full is None or full == target:
            return m.group(0)
        shown = target.rpartition(".")[2] if "~" in prefix else target
        if role in CALL_ROLES:
            shown += "()"
        return f"{head}{shown} <{full}>{tail}"

    return ROLE.sub(repl, text)


def _defining_module(what: str, obj: object) -> str | None:
    if what == "module":
        return getattr(obj, "__name__", None)
    target = inspect.unwrap(obj.fget) if isinstance(obj, property) and obj.fget else obj
    module = inspect.getmodule(target)
    return module.__name__ if module is not None else None


def process_docstring(app, what, name, obj, options, lines) -> None:
    """The ``autodoc-process-docstring`` hook: :func:`qualify_roles` in the defining module."""
    modname = _defining_module(what, obj)
    if not modname or not lines:
        return
    lines[:] = qualify_roles("\n".join(lines), modname).split("\n")


# ----------------------------------------------------------------------------- missing references


def import_name(target: str) -> str | None:
    """``target`` as Python would import it (``model.CostGraphs`` → ``model.cost_graphs.CostGraphs``)."""
    parts = target.split(".")
    for k in range(len(parts) - 1, 0, -1):
        modname = ".".join(parts[:k])
        if _import(modname) is not None:
            return python_name(modname, ".".join(parts[k:]))
    return None


def candidates(node) -> list[str]:
    """Every full name the reference's target may mean, in the order they are tried."""
    target = node["reftarget"]
    module, cls = node.get("py:module"), node.get("py:class")
    out = [target]
    if module and cls:
        out.append(f"{module}.{cls}.{target}")
    if module:
        out.append(f"{module}.{target}")
        parts = module.split(".")
        out += [".".join([*parts[:k], target]) for k in range(len(parts) - 1, 0, -1)]
    out += [name for name in (import_name(c) for c in list(out)) if name]
    return list(dict.fromkeys(out))


def _instance_attributes(cls: type) -> set[str]:
    """Dataclass fields, annotated names and every ``self.NAME = ...`` in the class's source."""
    names = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    names |= set(getattr(cls, "__annotations__", {}))
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError, SyntaxError):
        return names
    for node in ast.walk(tree):
        targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
        for target in targets:
            for t in target.elts if isinstance(target, ast.Tuple) else [target]:
                if isinstance(t, ast.Attribute) and isinstance(t.value, ast.Name) and t.value.id == "self":
                    names.add(t.attr)
    return names


def _member_entry(domain, name: str):
    """A member documented on a base class, or an attribute without an entry linked to its class."""
    ref = reference()
    owner, _, member = name.rpartition(".")
    entry = domain.objects.get(owner)
    if entry is None or entry.objtype not in ("class", "exception"):
        return None
    modname, _, clsname = owner.rpartition(".")
    cls = getattr(_import(modname), clsname, None)
    if not inspect.isclass(cls):
        return None
    for base in cls.__mro__[1:]:
        inherited = domain.objects.get(f"{ref.canonical(f'{base.__module__}.{base.__qualname__}')}.{member}")
        if inherited is not None:
            return inherited.docname, inherited.node_id
    if member in _instance_attributes(cls):
        return entry.docname, entry.node_id
    return None


def documented_entry(domain, name: str, reftype: str):
    """Where ``name`` is documented, for a role of type ``reftype``: a module only for ``:mod:``."""
    ref = reference()
    if reftype in ("mod", "obj"):
        entry = domain.modules.get(name)
        if entry is not None:
            return entry.docname, entry.node_id
        if name in ref.modules:
            return f"{REFERENCE_DIR}/{name}", ""
        if reftype == "mod":
            return None
    entry = domain.objects.get(name)
    if entry is not None and entry.objtype != "module":
        return entry.docname, entry.node_id
    return _member_entry(domain, name)


def undocumented_by_design(name: str) -> bool:
    """Whether ``name`` is a real object the reference leaves out on purpose (private, or a command module's)."""
    if not name.startswith(("model.", "nash.", "ccgame.")):
        return False
    private = any(part.startswith("_") and not part.startswith("__") for part in name.split("."))
    command = name.startswith(tuple(f"{p}." for p in UNDOCUMENTED_PACKAGES))
    return private or command


def resolve(app, env, node, contnode):
    """The ``missing-reference`` handler: the first candidate the Python domain documents."""
    if node.get("refdomain") != "py":
        return None
    domain = env.get_domain("py")
    ref = reference()
    names = candidates(node)
    for candidate in names:
        name = ref.canonical(candidate)
        hit = documented_entry(domain, name, node["reftype"])
        if hit is not None:
            docname, anchor = hit
            return make_refnode(app.builder, node["refdoc"], docname, anchor or None, contnode, name)
    if any(undocumented_by_design(n) and import_name(n) for n in names):
        return contnode
    return None


def setup(app):
    app.connect("autodoc-process-docstring", process_docstring)
    app.connect("missing-reference", resolve)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
