"""Sphinx configuration of the singscan documentation site.

Build: ``sphinx-build -W --keep-going -n -b html docs build/docs`` (what CI runs).  The
pages are MyST Markdown; the API reference is generated from the docstrings
(autosummary + napoleon), the CLI reference from the Typer application
(``docs/_ext/cli_reference.py``), the JSON reference from the shipped schemas, and the examples are
executed while the site is built (``docs/_ext/execute.py``), so a page whose code no
longer runs fails the build.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))
# The checkout's package, whether or not it is installed (a clean checkout builds too).
sys.path.insert(0, str(DOCS.parent / "src"))

import singscan  # noqa: E402

project = "singscan"
author = "the singscan developers"
copyright = "the singscan developers"  # noqa: A001 (Sphinx's name)
release = singscan.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "execute",
    "schemas",
    "public_api",
    "cli_reference",
    "reexports",
    "bars",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_templates", "_ext", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]

# MyST: heading anchors for `[text](page.md#heading)` links and the catalogue's own
# table of contents; `$…$` maths; `:::` fences.
myst_enable_extensions = ["colon_fence", "dollarmath", "deflist"]
myst_heading_anchors = 3

# The API reference: one page per module, generated at build time.  A page left from a
# module that no longer exists (a rename) would be an orphan, so it goes first.
for _stub in (DOCS / "reference" / "api").glob("singscan*.rst"):
    if importlib.util.find_spec(_stub.stem) is None:
        _stub.unlink()
autosummary_generate = True
autosummary_ignore_module_all = True  # list every submodule, not only __all__
autodoc_default_options = {"show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented_params"
autodoc_preserve_defaults = True
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_attr_annotations = True

# Nitpicky mode checks every cross-reference; only references into singscan are ours to
# keep: the site is built offline (no intersphinx inventories of numpy, Pinocchio, …),
# so names outside the package cannot resolve and are not errors.
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(?!singscan\b).*"),
    # Type aliases and TypeVars written in annotations are not documented objects.
    (r"py:.*", r"singscan\..*\.([A-Z]|_[A-Za-z].*)"),
]

html_theme = "furo"
html_title = f"singscan {release}"
html_static_path = ["_static"]
html_css_files = ["singscan.css"]
html_show_sourcelink = False
pygments_style = "friendly"
