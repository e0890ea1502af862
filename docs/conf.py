"""Sphinx configuration of pnskit's documentation (``make docs``; built with warnings as errors).

Sources: the Markdown pages of ``docs/`` (MyST), the notebooks of ``notebooks/`` (MyST Markdown
notebooks, read through the ``docs/notebooks`` link and executed at build time by myst-nb), the API
from the docstrings (autodoc + napoleon, Google style), and the benchmark page rendered from
``benchmarks/results/`` by ``tools/bench_report.py``. Math is typeset by MathJax served from
the build itself (sphinx-mathjax-offline): the site needs no network.
"""

from __future__ import annotations

import functools
import os
import re
import sys
from pathlib import Path

from sphinx.pycode import PycodeError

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

# The notebooks are Markdown (a page whose header names ``format_name: myst`` is a notebook to
# myst-nb); an ``.ipynb`` that jupytext writes beside one is not read (one page per notebook).
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb"}
root_doc = "index"
exclude_patterns = ["_build", "_generated", "notebooks/out", "notebooks/.ipynb_checkpoints", "figures/*.py"]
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
# What the notebooks print as Markdown (their tables) is read as MyST, tables included
# (myst-nb's default, CommonMark, has none).
nb_render_markdown_format = "myst"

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
html_static_path = ["_static"]
html_css_files = ["pnskit.css"]

# Every reference resolves (warnings as errors): pnskit's names are links; only other libraries'
# names (no intersphinx: the build has no network) stay text. Python's builtins need no entry.
nitpicky = True
_EXTERNAL = re.compile(r"(numpy|np|collections\.abc|pathlib|pinocchio|pin|sympy|rich|typer|meshcat|scipy"
                       r"|matplotlib|mujoco|ompl|toppra|coal|enum|xml)(\..+)?")
nitpick_ignore_regex = [(r"py:.*", _EXTERNAL.pattern)]


# ---------------------------------------------------------------------------------------------
# The API where users import it. A class or function a package exports (its ``__all__``) is
# documented once, at the package (``pnskit.plan.plan_motion``), the nearest package above its
# module that exports it; the page of the module that defines it lists it there. References
# written the way the code imports (``Trajectory`` in ``pnskit.plan.motion``, type hints such
# as ``pnskit.plan.trajectory.Trajectory``) resolve to that one entry (``_resolve_public``).


def _walk_pnskit() -> tuple[dict[str, object], list[str]]:
    """Every module of pnskit, imported (autodoc imports them all anyway), and the old paths of
    moved modules (shims with a ``MOVED_TO``, which warn on import): those have no page."""
    import importlib
    import pkgutil
    import warnings

    import pnskit

    modules: dict[str, object] = {"pnskit": pnskit}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for info in pkgutil.walk_packages(pnskit.__path__, "pnskit."):
            modules[info.name] = importlib.import_module(info.name)
    moved = sorted(name for name, module in modules.items() if hasattr(module, "MOVED_TO"))
    return {n: m for n, m in modules.items() if n not in moved}, moved


def _public_api() -> tuple[dict[str, str], dict[str, list[str]], dict[str, list[str]]]:
    """``(canonical, moved, summary)``: the documented path of every exported class or function
    (by the path of its definition, ``module.name``); per module, the names documented elsewhere;
    per package, the documented paths of its ``__all__``."""
    import inspect

    modules = _MODULES
    packages = {n: m for n, m in modules.items() if hasattr(m, "__path__") and hasattr(m, "__all__")}
    exporters: dict[str, list[str]] = {}
    data: dict[tuple[str, str], str] = {}
    for pkg_name, pkg in packages.items():
        for name in pkg.__all__:
            obj = getattr(pkg, name)
            module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
            if ((inspect.isclass(obj) or inspect.isroutine(obj)) and qualname == name
                    and str(module).startswith("pnskit")):
                exporters.setdefault(f"{module}.{name}", []).append(pkg_name)
            elif not inspect.ismodule(obj):
                data[pkg_name, name] = _defining_module(modules, name, obj) or pkg_name

    def place(defined: str) -> str:
        module = defined.rsplit(".", 1)[0]
        enclosing = [p for p in exporters[defined] if module == p or module.startswith(p + ".")]
        if enclosing:
            return max(enclosing, key=len)
        return min(exporters[defined], key=lambda p: (p.count("."), p))

    canonical = {defined: f"{place(defined)}.{defined.rsplit('.', 1)[1]}" for defined in exporters}
    canonical = {d: c for d, c in canonical.items() if d != c}
    moved: dict[str, list[str]] = {}
    # A name that is also a submodule's (pnskit.kernel.pns_core) has autosummary's page of that
    # name, which documents the function: the package page leaves it out.
    for c in canonical.values():
        package, name = c.rsplit(".", 1)
        if c in modules:
            moved.setdefault(package, []).append(name)
    for module in modules:
        for name in sorted(set(dir(modules[module])) | set(getattr(modules[module], "__all__", ()))):
            obj = getattr(modules[module], name, None)
            key = f"{getattr(obj, '__module__', None)}.{getattr(obj, '__qualname__', None)}"
            if key in canonical and canonical[key] != f"{module}.{name}" and (
                    key == f"{module}.{name}" or name in getattr(modules[module], "__all__", ())):
                moved.setdefault(module, []).append(name)
    summary = {pkg_name: _package_rows(pkg_name, pkg, canonical, data, moved) for pkg_name, pkg in packages.items()}
    return canonical, moved, summary




def _constants() -> dict[str, list[str]]:
    """Per page, the public constants autodoc would leave out (no ``#:`` comment, or not in the
    module's ``__all__``), written there with ``autodata`` so that references to them resolve: a
    module's ALL_CAPS constants and ``#:``-documented names; a private module's, on the page of
    the package that exports them."""

    from sphinx.pycode import ModuleAnalyzer

    pages: dict[str, list[str]] = {}
    for module_name, module in _MODULES.items():
        try:
            source = _source(module_name)
            docs = ModuleAnalyzer.for_module(module_name).find_attr_docs()
        except PycodeError:
            continue
        exported = getattr(module, "__all__", None)
        names = [m for m in re.findall(r"^([A-Z][A-Z0-9_]*)\s*(?::[^=\n]*)?=", source, re.M)]
        names += [n for ns, n in docs if ns == "" and not n.startswith("_")]
        for name in dict.fromkeys(names):
            if len(name) < 2 or _defining_module(_MODULES, name, getattr(module, name, None)) != module_name:
                continue
            if _private(module_name):
                page = next((p for p in _MODULES if name in getattr(_MODULES[p], "__all__", ())
                             and module_name.startswith(p + ".")), None)
                if page is not None:
                    pages.setdefault(page, []).append(name)
            elif not (("", name) in docs and (exported is None or name in exported)):
                pages.setdefault(module_name, []).append(name)
    return pages


def _package_rows(pkg_name: str, pkg, canonical: dict[str, str], data: dict[tuple[str, str], str],
                  moved: dict[str, list[str]]) -> list[str]:
    """The documented paths of a package's ``__all__`` (its table); ``moved`` gains the names
    documented elsewhere."""
    import inspect

    rows = []
    for name in pkg.__all__:
        obj = getattr(pkg, name)
        if inspect.ismodule(obj):
            continue
        key = f"{getattr(obj, '__module__', None)}.{getattr(obj, '__qualname__', None)}"
        if key in canonical or key.startswith("pnskit") and inspect.isclass(obj) | inspect.isroutine(obj):
            row = canonical.get(key, key)
        elif f"{pkg_name}.{name}" in _MODULES or _private(data[pkg_name, name]):
            row = f"{pkg_name}.{name}"  # documented here (a private module has no page)
        else:
            row = f"{data[pkg_name, name]}.{name}"
        rows.append(row)
        if row != f"{pkg_name}.{name}" and name not in moved.get(pkg_name, []):
            moved.setdefault(pkg_name, []).append(name)
    return rows


def _private(module: str) -> bool:
    return any(part.startswith("_") for part in module.split("."))


def _defining_module(modules: dict[str, object], name: str, value: object) -> str | None:
    """The pnskit module whose source assigns ``name`` (a constant re-exported elsewhere)."""
    assignment = re.compile(rf"^{re.escape(name)}\s*[:=]", re.M)
    for module_name, module in modules.items():
        if getattr(module, name, None) is value and assignment.search(_source(module_name)):
            return module_name
    return None


@functools.cache
def _source(module_name: str) -> str:
    import inspect

    try:
        return inspect.getsource(sys.modules[module_name])
    except (OSError, TypeError):
        return ""


_MODULES, _OLD_PATHS = _walk_pnskit()
_CANONICAL, _MOVED, _SUMMARY = _public_api()
autosummary_context = {"moved": _MOVED, "summary": _SUMMARY, "constants": _constants(), "old_paths": _OLD_PATHS}


def _object_path(module: str, dotted: str) -> str | None:
    """The documented path of ``dotted`` as the code of ``module`` sees it (its globals, else an
    absolute path); ``None`` when it names nothing."""
    import importlib
    import inspect

    parts = dotted.split(".")
    try:
        scope = importlib.import_module(module)
    except ImportError:
        return None
    if parts[0] in vars(scope):
        obj, path, rest = vars(scope)[parts[0]], f"{module}.{parts[0]}", parts[1:]
    else:
        for k in range(len(parts) - 1, 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:k]))
            except ImportError:
                continue
            path, rest = ".".join(parts[:k]), parts[k:]
            break
        else:
            return None
    head = None  # the path of the last class or function met, members appended to it
    for attr in [None, *rest]:
        if attr is not None:
            if not hasattr(obj, attr):
                return None
            obj, path = inspect.getattr_static(obj, attr, getattr(obj, attr)), f"{path}.{attr}"
            if head is not None:
                head = f"{head}.{attr}"
        if inspect.ismodule(obj):
            path, head = obj.__name__, None
        elif (inspect.isclass(obj) or inspect.isroutine(obj)) and isinstance(
                getattr(obj, "__qualname__", None), str) and isinstance(getattr(obj, "__module__", None), str):
            defined = f"{obj.__module__}.{obj.__qualname__}"
            top = defined.split(".")
            owner = ".".join(top[:len(top) - obj.__qualname__.count(".")])
            head = _CANONICAL.get(owner, owner) + defined[len(owner):]
    if head is None and not rest and not inspect.ismodule(obj) and parts[0] in vars(scope):
        return f"{_defining_module(_MODULES, parts[0], obj) or module}.{parts[0]}"  # a constant
    return head or path


def _described_scopes(node) -> list[tuple[str, str]]:
    """``(module, class)`` pairs the code around a reference sees: the object whose description
    holds it (a docstring documented at its package is written in its defining module), or, in
    an autosummary table, the object of the row."""
    import importlib
    import inspect

    from docutils import nodes
    from sphinx import addnodes

    names = []
    parent = node.parent
    while parent is not None:
        if isinstance(parent, addnodes.desc):
            sig = next(iter(parent.findall(addnodes.desc_signature)), None)
            if sig is not None and sig.get("module") and sig.get("fullname"):
                names.append(f"{sig['module']}.{sig['fullname']}")
        elif isinstance(parent, nodes.row):
            first = next(iter(parent.findall(nodes.reference)), None)
            if first is not None and first.get("reftitle"):
                names.append(first["reftitle"])
        parent = parent.parent
    scopes = []
    for name in names:
        parts = name.split(".")
        for k in range(len(parts) - 1, 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:k]))
            except ImportError:
                continue
            owner = None
            for attr in parts[k:]:
                if inspect.isclass(obj):
                    owner = obj
                obj = getattr(obj, attr, None)
            obj = getattr(obj, "fget", obj)
            owner = obj if inspect.isclass(obj) else owner
            module = getattr(owner or obj, "__module__", None)
            if module:
                scopes.append((module, owner.__qualname__ if owner else ""))
            break
    return scopes


def _resolve_public(app, env, node, contnode):
    """A Python reference Sphinx did not find: the name as the docstring's module imports it, or
    a class or function by the path of its definition, resolved to where it is documented; an
    object of another library (``Path`` imported from pathlib) or a private class of a signature
    is left as text, not a link. Anything else stays unresolved (an error with ``-W``)."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    candidates = [_CANONICAL.get(target), _object_path("pnskit", target) if target.startswith("pnskit.") else None]
    for module, cls in [(node.get("py:module") or "", node.get("py:class") or ""), *_described_scopes(node)]:
        if module:
            if cls:
                candidates.append(_object_path(module, f"{cls}.{target}"))
            candidates.append(_object_path(module, target))
    domain = env.get_domain("py")
    for path in dict.fromkeys(c for c in candidates if c):
        if path.startswith("pnskit") and any(part.startswith("_") for part in path.split(".")):
            return contnode  # a private class in a signature (``-> _Solver``): documented nowhere
        if not path.startswith("pnskit"):
            if _EXTERNAL.fullmatch(path):
                return contnode
            continue
        ref = domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], path, node, contnode)
        if ref is not None:
            return ref
    return None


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


def _prose_attribute(self) -> list[str]:
    """An attribute's or constant's docstring is prose (its type is its annotation): napoleon
    would read a first line "Default bound on σ_min/σ_max: …" as "type: text"."""
    return type(self)(self._consume_to_end(), self._config).lines()


def _constant_docstring(app, what, name, obj, options, lines) -> None:
    """A constant documented at the package that exports it: the ``#:`` comment of its module."""
    import inspect

    from sphinx.pycode import ModuleAnalyzer

    own = type(obj).__doc__
    if what == "data" and own and "\n".join(lines).strip() == inspect.cleandoc(own).strip():
        lines[:] = []  # no docstring of its own: not that of its type (dict, str, …)
    package, _, short = name.rpartition(".")
    if what == "data" and not lines and package in _MODULES:
        defined = _defining_module(_MODULES, short, getattr(_MODULES[package], short, None))
        if defined and defined != package:
            lines[:] = list(ModuleAnalyzer.for_module(defined).find_attr_docs().get(("", short), []))


def _public_bases(app, name, obj, options, bases) -> None:
    """``Bases:`` names public classes: a private base (``_Baseline``) by its own bases."""
    i = 0
    while i < len(bases):
        base = bases[i]
        if getattr(base, "__name__", "").startswith("_") and str(base.__module__).startswith("pnskit"):
            bases[i:i + 1] = [b for b in base.__bases__ if b is not object]
        else:
            i += 1


_EXPONENT = r"(?:[eE][-+−]?\d+)?"
# a number, a range of numbers ("409–598") or a ratio ("50/50"), kept on one line
_NUMBER_TOKEN = re.compile(rf"([-−+]?\d[\d.,]*{_EXPONENT}(?:[–/-][-−+]?\d[\d.,]*{_EXPONENT})*%?)")


def _table_numbers(app, doctree, docname) -> None:
    """Tables: a number (``1.5e-03``, ``409–598``) stays on one line, where the browser would
    break it after its hyphen; a table of 10 or more columns is set smaller
    (``pnskit.css``; 13 or more, smaller still) and its headers may break after an underscore."""
    from docutils import nodes

    for table in doctree.findall(nodes.table):
        cols = max((g.get("cols", 0) for g in table.findall(nodes.tgroup)), default=0)
        if cols >= 13:
            table["classes"].append("wider")
        if cols >= 10:
            table["classes"].append("wide")
            for head in table.findall(nodes.thead):  # headers such as rss_before_MB may break after "_"
                for text in list(head.findall(nodes.Text)):
                    if "_" in text and not isinstance(text.parent, nodes.literal):
                        parts: list[nodes.Node] = []
                        for k, piece in enumerate(str(text).split("_")):
                            if k:
                                parts += [nodes.Text("_"), nodes.raw("", "<wbr>", format="html")]
                            parts.append(nodes.Text(piece))
                        text.parent.replace(text, parts)
        for entry in table.findall(nodes.entry):
            for text in list(entry.findall(nodes.Text)):
                if isinstance(text.parent, (nodes.literal, nodes.math)) or not _NUMBER_TOKEN.search(text):
                    continue
                parts = [nodes.inline(p, p, classes=["nowrap"]) if k % 2 else nodes.Text(p)
                         for k, p in enumerate(_NUMBER_TOKEN.split(str(text))) if p]
                text.parent.replace(text, parts)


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


def _column_properties(app, what, name, obj, skip, options):
    """Skip the Log's column properties (``_column_property``): its class docstring's Attributes
    section documents those columns already (two entries of one name are a duplicate)."""
    fget = getattr(obj, "fget", None)
    if isinstance(obj, property) and "_column_property" in getattr(fget, "__qualname__", ""):
        return True
    return None


def setup(app):
    app.connect("autodoc-skip-member", _column_properties)
    from sphinx.ext.napoleon.docstring import GoogleDocstring

    GoogleDocstring._parse_attribute_docstring = _prose_attribute
    app.connect("builder-inited", _benchmark_page)
    app.connect("autodoc-process-docstring", _foreign_docstring)
    app.connect("autodoc-process-docstring", _plain_docstring, priority=400)  # before napoleon (500)
    app.connect("autodoc-process-bases", _public_bases)
    app.connect("autodoc-process-docstring", _constant_docstring, priority=300)
    app.connect("missing-reference", _resolve_public)
    app.connect("doctree-resolved", _table_numbers)
    app.connect("build-finished", _copy_mathjax)
    app.connect("build-finished", _copy_notebook_exports)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
