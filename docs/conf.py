"""Sphinx configuration of the smarpod-pin documentation.

Build (warnings are errors), from the repository root::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

Markdown pages are MyST; the notebooks of ``notebooks/`` (``docs/notebooks`` is a symlink
to that folder, nothing is copied) are rendered from their stored outputs by myst-nb,
never executed here (``python notebooks/execute.py`` re-executes them); the API pages are
autodoc with napoleon (Google-style docstrings); maths is MathJax 3, served from the site's
``_static`` folder by the ``sphinx-mathjax-offline`` package (the site reads without a network).

``SMARPOD_DOCS_NITPICKY=1`` also reports every cross-reference that resolves to nothing
(external types such as numpy's and Pinocchio's aside: there is no network for
intersphinx), to find docstrings that name a wrong target.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging as std_logging
import os
import re
import sys
from pathlib import Path

from docutils import nodes
from sphinx.transforms import SphinxTransform
from sphinx.util import logging
from sphinx.util.inspect import TypeAliasForwardRef

ROOT = Path(__file__).resolve().parents[1]
try:
    import smarpod_pin
except ImportError:  # not installed: the checkout's
    sys.path.insert(0, str(ROOT))
    import smarpod_pin

LOG = logging.getLogger("smarpod_pin.docs")

project = "smarpod-pin"
author = "smarpod-pin developers"
copyright = "smarpod-pin developers, BSD-3-Clause"
version = release = smarpod_pin.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax 3 served from the site's _static, not from a CDN
    "sphinx.ext.viewcode",
    "myst_nb",  # MyST Markdown (myst_parser) and notebooks
]

exclude_patterns = [
    "_build",
    "jupyter_execute",
    "notebooks/output",
    "notebooks/.ipynb_checkpoints",
    "**/.ipynb_checkpoints",
]

# -- MyST and notebooks -------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "off"  # the stored outputs are shown: notebooks/execute.py makes them
nb_merge_streams = True

# -- autodoc and napoleon -----------------------------------------------------------------
autosummary_generate = False  # the summary tables link to the autodoc pages
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "signature"
autodoc_typehints_format = "short"
# numpy's array aliases by their names (not expanded to ndarray[tuple[Any, ...], dtype[...]] and
# a union of eight protocols). Inside a union or a tuple this Sphinx prints such an alias as
# "TypeAliasForwardRef('ArrayLike')" (the repr of its placeholder): printed by its name instead.
autodoc_type_aliases = {"NDArray": "NDArray", "ArrayLike": "ArrayLike"}
TypeAliasForwardRef.__repr__ = lambda self: self.name
autodoc_preserve_defaults = True
python_use_unqualified_type_names = True
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # "Attributes:" as fields: dataclass fields are not described twice
napoleon_use_rtype = False
napoleon_custom_sections = ["Threads and processes"]

# Cross-references that resolve to nothing are plain text, not warnings: without network
# there is no intersphinx inventory for numpy, Python or Pinocchio, whose types fill the
# signatures. SMARPOD_DOCS_NITPICKY=1 lists the package's own unresolved targets.
nitpicky = os.environ.get("SMARPOD_DOCS_NITPICKY", "") not in ("", "0")
nitpick_ignore_regex = [
    ("py:.*", r"(np|numpy|pin|pinocchio|casadi|coal|meshcat|matplotlib|scipy|dask|trimesh|tqdm)(\..*)?"),
    ("py:.*", r"(NDArray|ArrayLike|Any|Callable|Sequence|Iterable|Iterator|Mapping|Path|Figure|Axes)"),
    ("py:.*", r"(typing|collections|pathlib|argparse|concurrent|threading|types|dataclasses)\..*"),
    ("py:.*", r"(int|float|str|bool|bytes|tuple|list|dict|set|None|object|type|complex|slice)"),
    ("py:.*", r"(Exception|ValueError|TypeError|RuntimeError|Warning|UserWarning|OSError)"),
    ("py:.*", r"optional|array_like|callable"),
]

# -- HTML -----------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"smarpod-pin {release}"
html_static_path: list[str] = []


# -- pages that follow the package -----------------------------------------------------------
#: In ``api.md``, this line of the summary table stands for every name of ``smarpod_pin.__all__``.
PUBLIC_NAMES = "   smarpod-pin-public-names"
#: Pages of modules that may not be in every checkout (a feature being integrated): left out,
#: with their toctree line, when the module does not import.
OPTIONAL_PAGES = {"api/scene": "smarpod_pin.scene"}
_ABSENT = [doc for doc, module in OPTIONAL_PAGES.items() if importlib.util.find_spec(module) is None]
exclude_patterns += [f"{doc}.md" for doc in _ABSENT]


#: The packages whose ``__all__`` the API documents, and the page that takes a module defining
#: one of their names when no page names it yet (a module just added: see :func:`undocumented`).
API_PACKAGES = {
    "smarpod_pin": "api", "smarpod_pin.dgm": "api/dgm", "smarpod_pin.workspace": "api/workspace",
    "smarpod_pin.calibration": "api/calibration", "smarpod_pin.preview": "api/preview",
}
_AUTOMODULE = re.compile(r"^\.\. automodule:: (\S+)", re.M)


def documented_modules() -> set[str]:
    """The modules an ``automodule`` directive of an API page names."""
    pages = [Path(__file__).parent / "api.md", *sorted((Path(__file__).parent / "api").glob("*.md"))]
    return {m for page in pages for m in _AUTOMODULE.findall(page.read_text())}


def defining_module(package: str, name: str) -> str:
    """The module that defines ``package.name`` (a constant: by the package's lazy exports)."""
    pkg = importlib.import_module(package)
    exports = getattr(pkg, "_EXPORTS", {})
    if name in exports:
        return importlib.import_module(exports[name], package).__name__
    owner = getattr(getattr(pkg, name), "__module__", None)
    return owner if isinstance(owner, str) and owner.startswith("smarpod_pin") else package


def undocumented(package: str) -> list[str]:
    """Modules defining names of ``package.__all__`` that no API page names, in name order.

    The build documents them at the end of the package's page (and says so), so the site never
    lacks a public name; ``tests/test_docs.py`` asks for them to be placed on a page.
    """
    done = documented_modules()
    names = [n for n in importlib.import_module(package).__all__ if not n.startswith("__")]
    return list(dict.fromkeys(m for m in (defining_module(package, n) for n in names) if m not in done))


def _source_read(app, docname, source) -> None:
    if docname == "api":
        names = [n for n in smarpod_pin.__all__ if not n.startswith("__")]
        source[0] = source[0].replace(PUBLIC_NAMES, "\n".join(f"   smarpod_pin.{n}" for n in names))
        for doc in _ABSENT:
            source[0] = source[0].replace(f"\n{doc}\n", "\n")
    for package, page in API_PACKAGES.items():
        if docname != page:
            continue
        for module in undocumented(package):
            LOG.info(f"{page}.md names no automodule for {module} (public names of {package}): added")
            source[0] += f"\n## `{module}`\n\n```{{eval-rst}}\n.. automodule:: {module}\n```\n"


# -- the README's performance table ---------------------------------------------------------
PERF_START, PERF_END = "<!-- performance-table -->", "<!-- /performance-table -->"
PERF_MISSING = f"""{PERF_START}
```{{note}}
This build's `README.md` holds no performance table yet (between its two performance-table
markers); `python benchmarks/perf_table.py --write-readme` measures one and writes it there.
```
{PERF_END}"""


def _include_read(app, relative_path, parent_docname, content) -> None:
    """The README included by ``performance.md``: its table, or a note when it has none yet
    (no markers, or nothing between them)."""
    if Path(relative_path).name != "README.md" or parent_docname != "performance":
        return
    text = content[0]
    start, end = text.find(PERF_START), text.find(PERF_END)
    if start < 0 or end < 0:
        LOG.info("README.md has no performance-table markers: performance.md shows a note")
        content[0] = text + "\n\n" + PERF_MISSING + "\n"
    elif not text[start + len(PERF_START):end].strip():
        LOG.info("README.md's performance table is empty: performance.md shows a note")
        content[0] = text[:start] + PERF_MISSING + text[end + len(PERF_END):]


# -- re-exported names ---------------------------------------------------------------------
def _canonical(target: str) -> str | None:
    """Where ``target`` is documented: a re-export (``smarpod_pin.SmarPod``,
    ``smarpod_pin.dgm.DGMResult``) is documented in its defining module."""
    parts = target.split(".")
    if parts[0] != "smarpod_pin":
        return None
    for i in range(len(parts), 0, -1):
        try:
            module = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        if i == len(parts):
            return None  # a module: documented as itself
        head = parts[i]
        exports = getattr(module, "_EXPORTS", {})
        if head in exports:  # a lazy export: name -> ".submodule"
            owner = importlib.import_module(exports[head], module.__name__).__name__
            return ".".join([owner, *parts[i:]])
        obj = getattr(module, head, None)
        owner = getattr(obj, "__module__", None)
        if isinstance(owner, str) and owner != module.__name__ and owner.startswith("smarpod_pin"):
            return ".".join([owner, getattr(obj, "__qualname__", head), *parts[i + 1:]])
        return None
    return None


def _missing_reference(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    new = _canonical(target)
    if new is None and not target.startswith("smarpod_pin"):
        # a name of the current module or class (``Pose`` in a signature of smarpod_pin.dgm.result)
        for scope in (node.get("py:class"), None):
            module = node.get("py:module")
            if module:
                new = _canonical(".".join(p for p in (module, scope, target) if p))
            if new is not None:
                break
    if new is None or new == target:
        return None
    domain = env.get_domain("py")
    return domain.resolve_xref(env, node.get("refdoc", ""), app.builder, node.get("reftype", "obj"),
                               new, node, contnode)


# -- docstring problems known and reported -------------------------------------------------
#: Markup problems of the package's docstrings, reported for a fix in the docstrings (which
#: the documentation does not edit): (object whose docstring it is, start of the message).
#: Each is printed as a note instead of failing the build; every other warning, in a
#: docstring or a page, still fails it. A fixed entry is named at the end of the build
#: (``no longer seen``): delete it here.
KNOWN_DOCSTRING_WARNINGS: tuple[tuple[str, str], ...] = ()
_SEEN: set[tuple[str, str]] = set()


class _KnownDocstringWarnings(std_logging.Filter):
    """Turns the warnings of :data:`KNOWN_DOCSTRING_WARNINGS` into notes (first filter of
    Sphinx's warning handler, so they are not counted as warnings)."""

    def filter(self, record: std_logging.LogRecord) -> bool:
        if record.levelno < std_logging.WARNING:
            return True
        where = str(getattr(record, "location", "") or "")
        text = str(record.msg)
        for obj, start in KNOWN_DOCSTRING_WARNINGS:
            if f"docstring of {obj}:" in where and text.startswith(start):
                _SEEN.add((obj, start))
                LOG.info(f"known docstring problem (reported, to fix in the docstring): {where}: {text}")
                return False
        return True


def _install_known_warnings_filter() -> None:
    for handler in std_logging.getLogger("sphinx").handlers:
        if isinstance(handler, logging.WarningStreamHandler):
            handler.filters.insert(0, _KnownDocstringWarnings())


def _report_stale(app, exception) -> None:
    # Only a build that read the API pages can tell (an incremental one may read none).
    if exception is None and _SEEN:
        stale = [entry for entry in KNOWN_DOCSTRING_WARNINGS if entry not in _SEEN]
        if stale:
            LOG.info(f"KNOWN_DOCSTRING_WARNINGS no longer seen (fixed? delete them): {stale}")


# -- napoleon and the docstrings of constants and properties ---------------------------------
_SECTION = re.compile(r"^(Args|Arguments|Returns|Raises|Yields|Examples?|Notes?|Attributes|Warnings?):\s*$")


def _napoleon_for_prose(app) -> None:
    """Napoleon reads the first ``X: Y`` of a constant's or property's docstring as "type:
    description" (its inline-attribute rule), so ``#: Tolerance of every check [m]: a joint value
    ...`` would be typed "Tolerance of every check [m]". The package writes those docstrings as
    prose, its types being in the annotations: napoleon leaves them alone, and reads a property
    docstring with Google sections (``Raises:``) as a method's."""
    for listener in app.events.listeners["autodoc-process-docstring"]:
        if getattr(listener.handler, "__module__", "") != "sphinx.ext.napoleon":
            continue
        napoleon = listener.handler

        def handler(app, what, name, obj, options, lines, _napoleon=napoleon):
            if what in ("data", "attribute", "property"):
                if not any(_SECTION.match(line.strip()) for line in lines):
                    return None
                what = "method"
            return _napoleon(app, what, name, obj, options, lines)

        app.events.listeners["autodoc-process-docstring"][
            app.events.listeners["autodoc-process-docstring"].index(listener)
        ] = listener._replace(handler=handler)
        return
    raise RuntimeError("sphinx.ext.napoleon's autodoc-process-docstring listener not found")


# -- section titles of docstrings ------------------------------------------------------------
class DocstringSectionsImplicit(SphinxTransform):
    """Section titles of docstrings are not labels.

    MyST's ``{eval-rst}`` notes the top-level sections of the rST it parses as *explicit*
    targets, so two module docstrings with a "Closed form" section (``igm``, ``velocity``)
    would define the label ``closed form`` twice. In an ``.rst`` page they are implicit
    names; this makes them so here too (before the domains collect labels, priority 850).
    """

    default_priority = 800

    def apply(self, **kwargs) -> None:
        for section in self.document.findall(nodes.section):
            if "docstring of " not in (section.source or ""):
                continue
            for name in section["names"]:
                if self.document.nametypes.get(name):
                    self.document.nametypes[name] = False


def setup(app):
    _install_known_warnings_filter()
    _napoleon_for_prose(app)
    app.connect("build-finished", _report_stale)
    app.add_transform(DocstringSectionsImplicit)
    app.connect("include-read", _include_read)
    app.connect("source-read", _source_read)
    app.connect("missing-reference", _missing_reference)
    return {"parallel_read_safe": True}
