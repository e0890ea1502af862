"""Sphinx configuration of pnskit's documentation (``make docs``; built with warnings as errors).

Sources: the Markdown pages of ``docs/`` (MyST), the notebooks of ``notebooks/`` (through the
``docs/notebooks`` link, executed at build time by myst-nb), the API from the docstrings
(autodoc + napoleon, Google style), and the benchmark page rendered from
``benchmarks/results/`` by ``tools/bench_report.py``. Math is typeset by MathJax served from
the build itself (sphinx-mathjax-offline): the site needs no network.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
BUILD = Path(os.environ.get("PNSKIT_DOCS_BUILD", ROOT / "build" / "docs"))
sys.path.insert(0, str(ROOT / "tools"))

project = "pnskit"
author = "the pnskit authors"
copyright = "the pnskit authors"  # noqa: A001  (Sphinx's name)
release = version = "0.1.0"

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"
exclude_patterns = ["_build", "_generated", "notebooks/out", "notebooks/.ipynb_checkpoints", "notebooks/*.py",
                    "figures/*.py"]
templates_path = ["_templates"]

# MyST: $…$ and $$…$$ math, ::: fences, definition lists; headings get anchors for links.
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# Notebooks: executed on every build (make docs reads every page anew), any error fails the build.
# PNSKIT_NB_EXECUTION=cache reuses the executions of unchanged notebooks (a faster local rebuild).
nb_execution_mode = os.environ.get("PNSKIT_NB_EXECUTION", "force")
nb_execution_cache_path = str(BUILD / "jupyter_cache")
nb_execution_timeout = 900
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True

# API: Google-style docstrings, members in source order, type hints in the description.
autosummary_generate = True
autodoc_default_options: dict[str, object] = {}
autodoc_typehints = "description"
autodoc_mock_imports: list[str] = []
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False

# MathJax 3 from the files sphinx-mathjax-offline ships, copied into the build (no CDN).
mathjax_path = "mathjax/tex-chtml.js"

html_theme = "furo"
html_title = "pnskit"
html_static_path: list[str] = []


def _benchmark_page(app) -> None:
    """``_generated/benchmarks.md``: the benchmark tables, rendered from ``benchmarks/results/``."""
    import bench_report

    out = DOCS / "_generated" / "benchmarks.md"
    out.parent.mkdir(exist_ok=True)
    text = bench_report.docs_page()
    if not out.exists() or out.read_text() != text:
        out.write_text(text)


def _foreign_docstring(app, what, name, obj, options, lines) -> None:
    """An instance of another library's class (e.g. the typer application ``pnskit.cli.app``)
    documented as what it is, not with that class's own docstring."""
    cls = type(obj)
    if what in ("data", "attribute") and not cls.__module__.startswith(("pnskit", "builtins", "numpy")):
        lines[:] = [f"An instance of ``{cls.__module__}.{cls.__qualname__}``."]


def _copy_mathjax(app, exc) -> None:
    """Copy MathJax into ``_static/mathjax`` of the build (what sphinx-mathjax-offline does, declared
    parallel-safe here)."""
    import importlib

    from sphinx.util.fileutil import copy_asset

    if exc is None and app.builder.format == "html":
        source = Path(importlib.import_module("sphinx-mathjax-offline").__file__).parent / "static" / "mathjax"
        copy_asset(str(source), str(Path(app.outdir) / "_static" / "mathjax"))


_LITERAL = re.compile(r"(``.*?``|:\w+:`[^`]*`|`[^`]*`)")
_LIST_ITEM = re.compile(r"^(\s*)([*+-]|\d+[.)]|#[.)])\s+")
_RELATIVE_REF = re.compile(r"(:(?:py:)?(?:mod|func|class|meth|attr|data|obj|exc):`)(~?)\.([\w.]+)`")


def _content_indent(line: str) -> int:
    """Where the text of ``line`` starts: after a list marker for a list item."""
    m = _LIST_ITEM.match(line)
    return m.end() if m else len(line) - len(line.lstrip())


def _literal_formulas(lines: list[str]) -> None:
    """An indented block after a blank line that follows a paragraph is a formula laid out in
    unicode (``v = …`` aligned by hand): make it a literal block, as the author sees it, instead
    of a reST block quote (whose indentation rules it rarely meets)."""
    i = 1
    while i < len(lines) - 1:
        prev = next((k for k in range(i - 1, -1, -1) if lines[k].strip()), None)
        if lines[i].strip() == "" and prev is not None and lines[i + 1].strip():
            head = lines[prev]
            base = _content_indent(head)
            block = len(lines[i + 1]) - len(lines[i + 1].lstrip())
            plain = not (head.rstrip().endswith("::") or head.lstrip().startswith(("..", ">>>", ":"))
                         or lines[i + 1].lstrip().startswith((">>>", "..", "*", "-", "+")))
            if plain and block > base and prev == i - 1:
                lines[i:i + 1] = ["", " " * base + "::", ""]
                i += 3
                continue
        i += 1


def _absolute_refs(lines: list[str], module: str) -> None:
    """``:mod:`.qp``` means the sibling module, as in a relative import: resolve it against the
    docstring's own module, then its package (Sphinx would search every module for the suffix)."""
    import importlib

    def exists(path: str) -> bool:
        parts = path.split(".")
        for k in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:k]))
            except ImportError:
                continue
            try:
                for attr in parts[k:]:
                    obj = getattr(obj, attr)
            except AttributeError:
                return False
            return True
        return False

    package = module.rsplit(".", 1)[0]

    def absolute(m: re.Match) -> str:
        for base in (module, package):
            if exists(f"{base}.{m[3]}"):
                return f"{m[1]}{m[2]}{base}.{m[3]}`"
        return m[0]

    for i, line in enumerate(lines):
        if ":`" in line:
            lines[i] = _RELATIVE_REF.sub(absolute, line)


def _escape_bars(lines: list[str]) -> None:
    """Absolute values and norms written ``|x|`` in docstrings are text, not reST substitutions:
    escape every ``|`` outside inline literals, roles and literal blocks."""
    in_block, block_indent = False, 0
    for i, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if in_block:
            if line.strip() and indent <= block_indent:
                in_block = False
            else:
                continue
        if "|" in line:
            parts = _LITERAL.split(line)
            lines[i] = "".join(p if k % 2 else p.replace("|", "\\|") for k, p in enumerate(parts))
        if line.rstrip().endswith("::"):
            in_block, block_indent = True, indent


def _plain_docstring(app, what, name, obj, options, lines) -> None:
    """Docstrings are written as plain text with unicode math: before napoleon reads them, hand-laid
    formulas become literal blocks, ``|x|`` stays text, relative references resolve like imports."""
    module = name if what == "module" else getattr(obj, "__module__", None) or name.rsplit(".", 1)[0]
    _literal_formulas(lines)
    _escape_bars(lines)
    _absolute_refs(lines, module)


def _copy_notebook_exports(app, exc) -> None:
    """The standalone HTML replays the notebooks write to ``out/`` and show in an iframe
    (``IFrame("out/….html")``): copied beside the notebook pages so that the frames load."""
    import shutil

    exports = DOCS / "notebooks" / "out"
    if exc is None and app.builder.format == "html" and exports.is_dir():
        target = Path(app.outdir) / "notebooks" / "out"
        target.mkdir(parents=True, exist_ok=True)
        for page in exports.glob("*.html"):
            shutil.copy2(page, target / page.name)


def setup(app):
    app.connect("builder-inited", _benchmark_page)
    app.connect("autodoc-process-docstring", _foreign_docstring)
    app.connect("autodoc-process-docstring", _plain_docstring, priority=400)  # before napoleon (500)
    app.connect("build-finished", _copy_mathjax)
    app.connect("build-finished", _copy_notebook_exports)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
