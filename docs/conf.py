"""Sphinx configuration of the uavsim documentation.

Built with Sphinx, numpydoc (the docstrings are numpydoc), MyST (Markdown pages),
sphinx-gallery (the scripts of ``examples/``, executed at build time) and the PyData
theme:

    pip install -e '.[docs]'
    sphinx-build -W --keep-going -b html docs docs/_build/html

``-W`` makes every warning an error (as CI builds it).
"""

from __future__ import annotations

import os

import uavsim

os.environ.setdefault("MPLBACKEND", "Agg")

project = "uavsim"
author = "uavsim developers"
copyright = "2026, uavsim developers"
release = uavsim.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py.md5"]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

autosummary_generate = True
autodoc_default_options = {"members": True, "inherited-members": False}
# the signatures and the dataclass fields (documented by their #: comments) show their
# annotations; members stay in the order of the source (a dataclass's fields as declared)
autodoc_typehints = "signature"
autodoc_typehints_format = "short"
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = False
numpydoc_xref_param_type = False

sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "min_reported_time": 1,
}

html_theme = "pydata_sphinx_theme"
html_title = f"uavsim {release}"
html_static_path = ["_static"]
html_theme_options = {
    "navigation_depth": 2,
    "show_toc_level": 2,
    "navbar_align": "left",
}
