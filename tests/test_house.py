"""The house rules the code keeps, checked on its source: imports run one way, nothing private crosses a
module, no function body is longer than a reader can hold."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from tests.helpers import ROOT

#: The longest function body allowed (lines, its docstring not counted).
MAX_BODY_LINES = 100
PACKAGES = ("model", "nash", "ccgame")
#: Everything else of the project's Python that a reader opens: the rule on function length holds there too.
SCRIPTS = ("benchmarks", "examples", "docs")


def _sources(*packages: str) -> list[Path]:
    return sorted(
        p
        for pkg in packages
        if (ROOT / pkg).is_dir()
        for p in (ROOT / pkg).rglob("*.py")
        if "_build" not in p.parts
    )


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


def _body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    body = node.body
    first = body[0]
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        if len(body) == 1:
            return 0
        first = body[1]
    return node.end_lineno - first.lineno + 1


def test_no_function_body_is_longer_than_the_limit():
    long = [
        f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({_body_lines(node)} lines)"
        for path in _sources(*PACKAGES, *SCRIPTS)
        for node in ast.walk(_tree(path))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _body_lines(node) > MAX_BODY_LINES
    ]
    assert not long, long


def _imported_modules(tree: ast.Module, path: Path) -> list[str]:
    """Absolute names of the modules a file imports (relative imports resolved against its package)."""
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                out.append(".".join([*base, node.module] if node.module else base))
            elif node.module:
                out.append(node.module)
    return out


@pytest.mark.parametrize("lower, upper", [("model", "nash"), ("model", "ccgame"), ("nash", "ccgame")])
def test_imports_run_one_way(lower, upper):
    """The model never imports the solvers, and neither imports the facade that re-exports them."""
    wrong = [
        f"{path.relative_to(ROOT)} imports {name}"
        for path in _sources(lower)
        for name in _imported_modules(_tree(path), path)
        if name == upper or name.startswith(upper + ".")
    ]
    assert not wrong, wrong


#: Names that begin with an underscore and are public all the same (documented, the only way to
#: do what they do): a forked copy leaves by ``os._exit``, without the parent's exit handlers.
PUBLIC_UNDERSCORED = {"os._exit"}


def test_nothing_private_is_imported_from_another_module():
    private = []
    for path in _sources(*PACKAGES, "tests", "benchmarks", "examples", "docs"):
        tree = _tree(path)
        modules = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module != "__future__":
                private += [
                    f"{path.relative_to(ROOT)}:{node.lineno} from {node.module} import {a.name}"
                    for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")
                ]
            if isinstance(node, ast.Import):
                modules |= {(a.asname or a.name).split(".")[0] for a in node.names}
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and node.attr.startswith("_")
                and not node.attr.startswith("__")
                and isinstance(node.value, ast.Name)
                and node.value.id in modules
                and ast.unparse(node) not in PUBLIC_UNDERSCORED
            ):
                private.append(f"{path.relative_to(ROOT)}:{node.lineno} {ast.unparse(node)}")
    assert not private, private
