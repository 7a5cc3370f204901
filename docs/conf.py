"""Sphinx configuration of the documentation site (``make docs`` builds it into out/docs/html).

Offline by design: no intersphinx (pydrake's inventory is not reachable without the network;
pages link to https://drake.mit.edu/pydrake/ instead), no notebook execution (the notebooks
are pages of their source, or of executed copies made beforehand: ``notebook_pages.py``), figures committed
under ``_static/figures/`` (``docs/make_figures.py`` regenerates them). Build warnings are errors
(``-W --keep-going`` in the Makefile and in tests/test_docs.py).
"""
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent))
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("DRAKE_ALLOW_NETWORK", "none")

import tomllib  # noqa: E402

project = "compliant-dynamic-manipulation"
author = "the compliant-dynamic-manipulation authors"
release = tomllib.loads((HERE.parent / "pyproject.toml").read_text())["project"]["version"]
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "plain_text_docstrings",
    "pydrake_system",
    "api_pages",
    "cli_reference",
    "scenario_reference",
    "notebook_pages",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_ext", "make_figures.py", "README.md"]
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
# pydrake's docstrings of overridden framework methods (DoCalcTimeDerivatives ...) are not this API
autodoc_inherit_docstrings = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True       # "Attributes:" as fields of the class, not duplicate attribute entries

html_theme = "furo"
html_title = f"compliant-dynamic-manipulation {release}"
html_static_path = ["_static"]
html_css_files = ["custom.css"]
html_show_sourcelink = False
