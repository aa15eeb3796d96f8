"""Sphinx configuration of deltamix's documentation: the Markdown guides (MyST) and an API
reference generated from the docstrings (autodoc + napoleon). Built by ``make docs``:

    sphinx-build -W --keep-going -b html docs docs/_build/html

with warnings as errors. The package (with its compiled core) must be importable: ``make docs``
installs it with the ``docs`` extra into the project's virtual environment first.
"""

import importlib.util
import re

# autodoc imports the installed package (with its compiled core, deltamix._core): the source
# tree alone has no compiled core, so it is not put on sys.path here.

project = "deltamix"
author = "The deltamix developers"
copyright = "2026, The deltamix developers"
try:
    from deltamix import __version__ as release
except ImportError:  # pragma: no cover - autodoc will then report every page it cannot import
    release = "unknown"
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

# MyST: the guides are plain GitHub-flavoured Markdown; headings get anchors for links.
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

# autodoc + napoleon: numpy-style docstrings, members in source order, signatures as written.
napoleon_google_docstring = False
napoleon_numpy_docstring = True
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
# Methods that override the standard library (e.g. Executor.submit) keep their own docstrings
# only: the inherited ones are not written for this reference.
autodoc_inherit_docstrings = False
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}

html_theme = "furo" if importlib.util.find_spec("furo") else "alabaster"
html_title = f"deltamix {release}"

# --- Before the redesign's layout is merged (issue 17) -------------------------------------
# The API pages name the modules of the new layout (deltamix.engines.md, deltamix.sweeps, ...).
# Until those exist, each page's automodule is pointed at the module(s) that hold the same API
# today, so that the build can be checked now. Remove this block once deltamix.engines exists.
_PRE_MERGE_MODULES = {
    "deltamix.theory": ["deltamix.theory", "deltamix.sonine"],
    "deltamix.engines.dsmc": ["deltamix.dsmc"],
    "deltamix.engines.md": ["deltamix.md"],
    "deltamix.engines.results": ["deltamix.results"],
    "deltamix.engines.statistics": ["deltamix.analysis"],
    "deltamix.sweeps": ["deltamix.sweep", "deltamix.store"],
    "deltamix.paper": ["deltamix.paper"],
    "deltamix.paper.cases": [],
    "deltamix.paper.figures": [],
    "deltamix.paper.quoted": [],
    "deltamix.paper.report": ["deltamix.report"],
    "deltamix.paper.reproduce": ["deltamix.reproduce"],
}


def _new_layout_present() -> bool:
    try:
        return importlib.util.find_spec("deltamix.engines") is not None
    except ImportError:
        return False


def _point_at_current_modules(app, docname, source):
    if not docname.startswith("api/") or _new_layout_present():
        return

    def replace(match):
        modules = _PRE_MERGE_MODULES.get(match.group(1), [match.group(1)])
        if not modules:  # nothing holds this part yet: a note instead of an import error
            return f"({match.group(1)} arrives with the layout of issue 17.)\n"
        return "\n".join(f".. automodule:: {name}\n{match.group(2)}" for name in modules)

    source[0] = re.sub(r"^\.\. automodule:: (\S+)\n((?:   :[^\n]*\n)*)", replace, source[0], flags=re.M)


def setup(app):
    app.connect("source-read", _point_at_current_modules)
