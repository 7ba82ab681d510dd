"""Sphinx configuration of vtolftc's API reference (``pip install -e '.[docs]'``, then
``sphinx-build -W -b html docs/api docs/api/_build``; tests/test_docs.py builds it)."""

project = "vtolftc"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon"]
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_typehints = "none"  # the docstrings say the shapes and units; the signatures stay readable
autodoc_member_order = "bysource"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # dataclass fields are documented once, by their Attributes section
exclude_patterns = ["_build"]
html_theme = "alabaster"


def _plain_bars(app, what, name, obj, options, lines):
    """The docstrings write |x| for a norm or an absolute value, as a reader of the source expects;
    reStructuredText would take it for a substitution."""
    lines[:] = [line.replace("|", "\\|") for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _plain_bars)
