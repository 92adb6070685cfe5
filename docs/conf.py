"""Sphinx configuration of the ccgame documentation site.

Build (no network needed):  pip install -e ".[docs]" && sphinx-build -W docs docs/_build

The API reference (``docs/reference/``) and the gallery pages (``docs/gallery/generated/``)
are written at build time by the extensions in ``docs/_ext/``, from the packages' ``__all__``
and from ``examples/*.py``; the tables of measured numbers are rendered from the records in
``docs/data/`` that the benchmarks and example scripts write.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

project = "ccgame"
author = "the ccgame developers"
copyright = "2026, the ccgame developers"
try:
    from importlib.metadata import version as _version

    release = _version("ccgame")
except Exception:  # noqa: BLE001 - not installed: the source tree's version
    import tomllib

    release = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "ccgame_api",
    "ccgame_xref",
    "ccgame_cli",
    "ccgame_tables",
    "ccgame_code",
    "ccgame_gallery",
]

# Cross-links to numpy, scipy, python-control and CasADi need their inventories from the
# network; the build must not, so intersphinx is only switched on when asked for.
if os.environ.get("CCGAME_DOCS_INTERSPHINX"):
    extensions.append("sphinx.ext.intersphinx")
    intersphinx_mapping = {
        "python": ("https://docs.python.org/3", None),
        "numpy": ("https://numpy.org/doc/stable", None),
        "scipy": ("https://docs.scipy.org/doc/scipy", None),
    }

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "data", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]
html_static_path = ["_static"]
html_css_files = ["ccgame.css"]
html_theme = "alabaster"
html_theme_options = {
    "description": "Nash equilibria of communication–control co-design games",
    "fixed_sidebar": True,
    "page_width": "1240px",
    "sidebar_width": "250px",
}
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}
html_title = f"ccgame {release}"

# autodoc / autosummary / numpydoc
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
numpydoc_show_class_members = False  # members are listed by the class template instead
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()  # tests/test_docs.py checks the sections instead

# MyST: $...$ and $$...$$ maths, ::: fences, definition lists, header anchors.
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

pygments_style = "sphinx"
# Curly quotes, but "--option" stays two hyphens (no en dashes from "--").
smartquotes_action = "qe"
# Every cross-reference must resolve (``-W`` makes a dead one an error): names of model and nash
# resolve under any name the code gives them (docs/_ext/ccgame_xref.py).  Outside names have no
# page without intersphinx, which needs the network: the base classes and types of the libraries
# below appear in signatures and class headers ("Bases: abc.ABC") and are not links.
nitpicky = True
OUTSIDE_PACKAGES = ("abc", "argparse", "collections", "os", "pathlib", "types", "typing")
OUTSIDE_PACKAGES += ("casadi", "control", "dask", "matplotlib", "numpy", "scipy")
nitpick_ignore_regex = [(r"py:(class|obj|data|func|mod)", rf"({'|'.join(OUTSIDE_PACKAGES)})(\..*)?")]
