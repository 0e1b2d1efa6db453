"""Sphinx configuration of the API reference (``make docs``: HTML into docs/_build/html).

The pages are built from the docstrings (numpydoc style: Parameters, Returns, Examples) of the
installed packages; ``make docs`` installs this checkout into .venv with the ``docs`` extra.
"""

import warnings

from docutils import nodes
from sphinx.transforms import SphinxTransform

import bssrdf_ref

project = "bssrdf-ref"
author = "bssrdf-ref contributors"
release = version = bssrdf_ref.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.viewcode",
    "numpydoc",
]

root_doc = "index"
templates_path = ["_templates"]

# one page per object under generated/ (written at build time, ignored by git), as numpy's,
# scipy's and OpenMC's references have; __all__ says what a module offers
autosummary_generate = True
autosummary_ignore_module_all = False
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"  # the numpydoc Parameters section states the types

# numpydoc renders Parameters/Returns/Examples; the class template lists the members itself
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

html_theme = "pydata_sphinx_theme"
html_title = f"bssrdf-ref {release}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
html_static_path = []

# a docstring that numpydoc cannot parse (an unknown section, a section twice) fails the build
# like a Sphinx warning does
warnings.filterwarnings("error", category=UserWarning, module="numpydoc")


class AbsoluteBars(SphinxTransform):
    """The docstrings write an absolute value or a norm as plain-text math, ``|x|``, which
    reStructuredText reads as a substitution reference; one that names no substitution is put
    back as the text it was (before docutils' Substitutions transform, priority 220, would report
    it undefined). Defined substitutions (``|version|``) are untouched."""

    default_priority = 215

    def apply(self, **kwargs):
        defined = self.document.substitution_defs
        for ref in list(self.document.findall(nodes.substitution_reference)):
            if ref["refname"] not in defined and ref.astext() not in defined:
                ref.replace_self(nodes.Text(f"|{ref.astext()}|"))


def setup(app):
    app.add_transform(AbsoluteBars)
