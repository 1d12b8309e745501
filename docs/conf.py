"""Sphinx configuration of the stiffchain documentation (built by .ci/run with ``sphinx-build -W``)."""

from __future__ import annotations

import os
from importlib.metadata import version as _version

os.environ.setdefault("MPLBACKEND", "Agg")

project = "stiffchain"
author = "the stiffchain developers"
copyright = "2026, the stiffchain developers"
release = _version("stiffchain")
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.doctest",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax served from the site itself, so pages read offline too
    "sphinx.ext.intersphinx",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip"]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

# numpydoc: the package's docstrings are numpy style; members are listed by autodoc itself
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpy docstrings say the types
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
suppress_warnings = ["ref.python", "ref.class", "ref.func", "ref.obj", "ref.meth", "ref.mod", "ref.attr"]
nitpicky = False
intersphinx_mapping: dict[str, tuple[str, None]] = {}

sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r".*\.py$",  # every example is executed
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "write_computation_times": False,  # its timing page loads a table script from a CDN
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "alabaster"
html_static_path: list[str] = []  # no local static files
html_title = f"stiffchain {release}"
