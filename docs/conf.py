"""Sphinx configuration of the relopush documentation: ``make docs`` builds it into ``docs/_build/html``.

The pages are reStructuredText. The reference pages (environments, planners, command line, API) are generated
from the code by the local extension ``_ext/relopush_docs.py``; ``make docs`` builds with ``-W`` (a warning is an
error) and ``-E`` (every page read afresh, so that generated pages follow the code).
"""

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path[:0] = [str(DOCS.parent), str(DOCS / "_ext")]
# Importing the modules for their docstrings must not open windows.
os.environ.setdefault("MPLBACKEND", "Agg")

import relopush_env  # noqa: E402 -- the path above makes the checkout importable without an install

project = "relopush"
author = "relopush developers"
copyright = "relopush developers"
release = version = relopush_env.__version__

extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.viewcode", "relopush_docs"]
exclude_patterns = ["_build", "_ext"]
# Command-line flags and ranges stay as typed (no "--" to an en dash, no "..." to an ellipsis).
smartquotes = False
# `x` in a docstring is code, as in Markdown (the README's habit).
default_role = "code"

napoleon_google_docstring = True
napoleon_numpy_docstring = False
autodoc_member_order = "bysource"
# Defaults as written in the source (`order=instance_order`, not `<function instance_order at 0x...>`).
autodoc_preserve_defaults = True
python_use_unqualified_type_names = True

html_theme = "alabaster"
html_title = "relopush"
html_theme_options = {
    "description": "Multi-object rearrangement with a car-like robot pusher",
    "fixed_sidebar": True,
    "page_width": "1240px",
    "sidebar_width": "250px",
}
html_static_path = ["_static"]
html_css_files = ["relopush.css"]
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}
