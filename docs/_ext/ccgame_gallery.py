"""The example gallery: a page per ``examples/*.py`` script, written at build time.

Each page (``docs/gallery/generated/<script>.rst``) has the script's docstring,
the command that ran it, its source, its printed output and its figures.  The
output and figures are files the script made when ``docs/generate_gallery.py``
ran it (``docs/gallery/outputs/<script>.txt``, ``<script>.json`` with the
stamp and the command, ``<script>*.png``); nothing is executed at build time.
A script without recorded output is a build warning (an error under ``-W``):
run ``python docs/generate_gallery.py --only <script>``.
"""

from __future__ import annotations

import ast
from pathlib import Path

from ccgame_nodes import RecordError, load_record, sentence
from sphinx.util import logging

from benchmarks.stamp import stamp_line

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
EXAMPLES = ROOT / "examples"
GALLERY = DOCS / "gallery"
GENERATED = GALLERY / "generated"
OUTPUTS = GALLERY / "outputs"

logger = logging.getLogger(__name__)


def example_scripts() -> list[Path]:
    """Every example script, by name."""
    return sorted(EXAMPLES.glob("*.py"))


def script_docstring(path: Path) -> str:
    """The module docstring of a script (empty when it has none)."""
    return ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""


def page(script: Path) -> tuple[str, list[str]]:
    """The page of one script and the problems found (missing outputs)."""
    stem, problems = script.stem, []
    title = f"``{script.name}``"
    lines = [title, "=" * len(title), "", script_docstring(script), ""]
    out_txt, out_json = OUTPUTS / f"{stem}.txt", OUTPUTS / f"{stem}.json"
    record = None
    try:
        record = load_record(out_json)
    except RecordError as exc:
        problems.append(str(exc))
    if record is not None:
        lines += [
            "Run from the repository's root:",
            "",
            ".. code-block:: console",
            "",
            f"   $ {record['command']}",
            "",
        ]
    lines += [
        "Source",
        "------",
        "",
        f".. literalinclude:: ../../../examples/{script.name}",
        "   :language: python",
        "",
    ]
    if out_txt.exists():
        lines += [
            "Output",
            "------",
            "",
            f".. literalinclude:: ../outputs/{out_txt.name}",
            "   :language: text",
            "",
        ]
        if record is not None:
            lines += [".. rst-class:: ccgame-stamp", "", sentence(stamp_line(record["stamp"])) + ".", ""]
    else:
        problems.append(f"{out_txt} does not exist")
    figures = sorted(OUTPUTS.glob(f"{stem}*.png"))
    if figures:
        lines += ["Figures", "-------", ""]
        for fig in figures:
            lines += [f".. image:: ../outputs/{fig.name}", f"   :alt: {fig.stem}", "   :width: 100%", ""]
    return "\n".join(lines), problems


def write_gallery(app=None, config=None) -> None:
    """Write one page per example script (the ``config-inited`` hook)."""
    GENERATED.mkdir(parents=True, exist_ok=True)
    wanted = set()
    for script in example_scripts():
        text, problems = page(script)
        target = GENERATED / f"{script.stem}.rst"
        wanted.add(target.name)
        if not target.exists() or target.read_text(encoding="utf-8") != text:
            target.write_text(text, encoding="utf-8")
        for problem in problems:
            logger.warning(
                f"gallery: examples/{script.name}: {problem}; run python docs/generate_gallery.py "
                f"--only {script.stem}"
            )
    for stale in GENERATED.glob("*.rst"):
        if stale.name not in wanted:
            stale.unlink()


def setup(app):
    app.connect("config-inited", write_gallery)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
