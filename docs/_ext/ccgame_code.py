"""Values of the code on the site, read from the code itself so that the prose cannot drift.

A role and a directive:

``:ccgame-const:`model.sigma.base.MAX_MEMORY|GiB```
    The value of a constant, formatted, linked to its entry in the API
    reference.  After ``|``: a Python format spec (``.0e``, ``.0%``, ``g``),
    or a binary unit (``KiB``, ``MiB``, ``GiB``: the value, a number of bytes,
    in that unit), or a unit then ``:`` and a spec (``GiB:.1f``).  Numbers in
    ``e`` notation are written the way the rest of the site writes them:
    ``2e10``, ``1e-4`` (not ``2e+10``, ``1e-04``).

``.. ccgame-method-options:: equilibrium`` (or ``best-response``)
    A table of every method of :func:`nash.solve` (or of
    :func:`nash.best_response`), in the registry's order, and each of its
    options (:class:`nash.options.MethodOption`): name, default and the
    option's one line of documentation.  A method without options has one
    row saying so.

A name that does not import is a build error.
"""

from __future__ import annotations

import importlib
import re
from typing import Any

from ccgame_nodes import cell_text, table_node
from docutils import nodes
from sphinx import addnodes
from sphinx.util.docutils import SphinxDirective, SphinxRole

#: Binary units a byte count may be shown in, by their power of two.
BYTE_UNITS = {"KiB": 10, "MiB": 20, "GiB": 30}
#: A default format spec for a unit given without one.
UNIT_FORMAT = "g"
E_NOTATION = re.compile(r"e([+-])0*(\d)")


def import_value(name: str) -> Any:
    """The object a dotted name names: the longest importable module prefix, then attributes.

    Raises
    ------
    ImportError
        If no prefix imports or an attribute is missing.
    """
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                raise ImportError(f"{'.'.join(parts[:k])} has no {'.'.join(parts[k:])!r}")
            obj = getattr(obj, attr)
        return obj
    raise ImportError(f"no module of {name!r} imports")


def format_value(value: Any, spec: str) -> str:
    """``value`` formatted by a spec of the role (see the module docstring).

    Parameters
    ----------
    value : object
        The constant.
    spec : str
        ``""``, a format spec, a unit of :data:`BYTE_UNITS`, or ``UNIT:SPEC``.

    Returns
    -------
    str

    Examples
    --------
    >>> format_value(2 * 2**30, "GiB"), format_value(2e10, ".0e"), format_value(0.1, ".0%")
    ('2 GiB', '2e10', '10%')
    """
    unit, _, fmt = spec.partition(":") if spec.split(":")[0] in BYTE_UNITS else ("", "", spec)
    if unit:
        value = value / 2 ** BYTE_UNITS[unit]
        fmt = fmt or UNIT_FORMAT
    text = format(value, fmt) if fmt else str(value)
    if isinstance(value, (int, float)):
        text = E_NOTATION.sub(lambda m: "e" + ("-" if m.group(1) == "-" else "") + m.group(2), text)
    return f"{text} {unit}" if unit else text


class CodeConstant(SphinxRole):
    """``:ccgame-const:`module.NAME|spec``` — a constant's value in running text, linked to its entry."""

    def run(self) -> tuple[list[nodes.Node], list[nodes.system_message]]:
        name, _, spec = self.text.partition("|")
        name, spec = name.strip(), spec.strip()
        try:
            text = format_value(import_value(name), spec)
        except (ImportError, ValueError, TypeError) as exc:
            msg = self.inliner.reporter.error(f"ccgame-const {self.text!r}: {exc}", line=self.lineno)
            return [self.inliner.problematic(self.rawtext, self.rawtext, msg)], [msg]
        ref = addnodes.pending_xref(
            self.rawtext, refdomain="py", reftype="data", reftarget=name, refexplicit=True, refwarn=True
        )
        ref += nodes.Text(text)
        self.set_source_info(ref)
        return [ref], []


def method_options(kind: str) -> list[tuple[str, list[Any]]]:
    """``(method, options)`` of every equilibrium or best-response method, in the registry's order.

    Parameters
    ----------
    kind : {"equilibrium", "best-response"}
        Which registry.

    Returns
    -------
    list of (str, list of MethodOption)

    Raises
    ------
    ValueError
        For another ``kind``.
    """
    if kind == "equilibrium":
        from nash.equilibrium.registry import METHODS, method_class

        return [(name, list(method_class(name).options)) for name in METHODS]
    if kind == "best-response":
        from nash.best_response.registry import BR_METHODS, make_best_response_method

        return [(name, list(make_best_response_method(name).options)) for name in BR_METHODS]
    raise ValueError(f"the kind must be 'equilibrium' or 'best-response', got {kind!r}")


def short_float(value: float) -> str:
    """A float as the site writes it: ``0.01``, ``41``, ``1e-4``, ``2e10`` (no ``+`` nor leading zeros)."""
    if value == 0 or 1e-3 <= abs(value) < 1e6:
        return f"{value:g}"
    mantissa, exponent = f"{value:.12e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"


def default_text(value: Any) -> str:
    """An option's default as the table shows it (an empty one as "none", floats by :func:`short_float`)."""
    if value is None or (isinstance(value, (tuple, list, dict)) and not value):
        return "none"
    if isinstance(value, float):
        return short_float(value)
    return cell_text(value)


class MethodOptions(SphinxDirective):
    """``.. ccgame-method-options:: equilibrium`` — every method's options, from the method classes."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        try:
            methods = method_options(self.arguments[0])
        except ValueError as exc:
            raise self.error(str(exc)) from exc
        rows = []
        for name, options in methods:
            if not options:
                rows.append([name, "", "", "no options of its own"])
            rows += [[name, o.name, default_text(o.default), o.doc] for o in options]
        return [
            table_node(["method", "option", "default", "meaning"], rows, None, (0, 1, 2), ["ccgame-data"])
        ]


def setup(app):
    app.add_role("ccgame-const", CodeConstant())
    app.add_directive("ccgame-method-options", MethodOptions)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
