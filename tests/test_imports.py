"""The import graph of pnskit is one-way and acyclic, and importing it is cheap.

Layers, lowest first (a module may import its own layer or a lower one, never a
higher one — not even inside a function):

    model       arm, errors, validation, robots, kernel, collision
    map         singularity/
    solver      pns/
    avoidance   avoidance/
    control     control/ (the local control loop), sim/ (a plant); planner/ (its old path, deprecated)
    plan        plan/ (global planning: OMPL, TOPP-RA)
    scenarios   scenarios
    top         viewer/, figures, cli/, and the package facade ``pnskit/__init__.py``

Every ``import``/``from … import`` of every module is read with :mod:`ast`
(module level and inside functions, relative and absolute); only the bodies of
``if TYPE_CHECKING:`` are left out (they never run). Edges:

* ``import a.b.c`` and ``from a.b import c`` (c a submodule) → the module imported;
* ``from pkg import name`` (name not a submodule) → ``pkg/__init__.py`` and, when
  ``pkg`` exports ``name`` lazily through a ``_LAZY`` table (PEP 562), the module
  the table names;
* importing a submodule of *another* package also runs that package's
  ``__init__.py``: an edge to it (the root ``pnskit/__init__.py`` is excluded:
  it runs for every module and is checked at run time below instead).
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
ROOT = SRC / "pnskit"

LAYERS = ("model", "map", "solver", "avoidance", "control", "plan", "scenarios", "top")

#: First path component under src/pnskit (file stem or package) → layer.
LAYER_OF = {
    "arm": "model", "errors": "model", "validation": "model", "robots": "model", "kernel": "model", "state": "model",
    "collision": "model", "urdf_check": "model",
    "singularity": "map",
    "pns": "solver",
    "avoidance": "avoidance",
    "control": "control", "sim": "control", "planner": "control",  # planner/: the old path of control/
    "plan": "plan",
    "scenarios": "scenarios", "_lazy": "model", "_extension": "model", "_moved": "model",
    "viewer": "top", "figures": "top", "cli": "top", "__init__": "top", "__main__": "top",
}


def module_name(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES: dict[str, Path] = {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def is_package(mod: str) -> bool:
    return MODULES[mod].name == "__init__.py"


def layer(mod: str) -> str:
    parts = mod.split(".")
    if len(parts) == 1:
        return LAYER_OF["__init__"]
    if parts[1] not in LAYER_OF:
        raise AssertionError(f"{MODULES[mod]}: module {mod} has no layer; add it to LAYER_OF in {__file__}")
    return LAYER_OF[parts[1]]


@dataclass(frozen=True)
class Edge:
    src: str
    dst: str
    line: int
    lazy: bool = False  # from a package's _LAZY table: an attribute, not run by the package body

    def where(self) -> str:
        return f"{MODULES[self.src].relative_to(SRC.parent)}:{self.line}"

    def __str__(self) -> str:
        return f"{self.where()}: {self.src} ({layer(self.src)}) imports {self.dst} ({layer(self.dst)})"


def _type_checking_test(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """Every Import/ImportFrom node outside ``if TYPE_CHECKING:`` bodies (their ``else`` is kept)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _type_checking_test(node):
            stack.extend(node.orelse)
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        stack.extend(ast.iter_child_nodes(node))


def lazy_table(mod: str) -> dict[str, str]:
    """A package's ``_LAZY = {"name": "module", …}`` (module relative to the package), absolutised."""
    tree = ast.parse(MODULES[mod].read_text(encoding="utf-8"))
    for node in tree.body:
        target = node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1 else (
            node.target if isinstance(node, ast.AnnAssign) else None)
        if isinstance(target, ast.Name) and target.id == "_LAZY" and node.value is not None:
            table = ast.literal_eval(node.value)
            return {name: _absolute(mod, where) for name, where in table.items()}
    return {}


def _absolute(package: str, where: str) -> str:
    level = len(where) - len(where.lstrip("."))
    base = package.split(".")
    if level > 1:
        base = base[: len(base) - (level - 1)]
    rest = where[level:]
    return ".".join(base + ([rest] if rest else []))


def _resolve(mod: str, node: ast.ImportFrom) -> str:
    package = mod if is_package(mod) else mod.rpartition(".")[0]
    if node.level == 0:
        return node.module or ""
    return _absolute(package, "." * node.level + (node.module or ""))


def _targets(mod: str, node: ast.Import | ast.ImportFrom) -> list[str]:
    """pnskit modules a statement runs (or reads a lazy name from)."""
    out: list[str] = []
    if isinstance(node, ast.Import):
        out = [a.name for a in node.names if a.name.split(".")[0] == "pnskit"]
    else:
        base = _resolve(mod, node)
        if base.split(".")[0] != "pnskit":
            return []
        if base not in MODULES:
            raise AssertionError(f"{MODULES[mod]}:{node.lineno}: {base} is not a module of pnskit")
        out.append(base)
        lazy = lazy_table(base) if is_package(base) else {}
        for alias in node.names:
            sub = f"{base}.{alias.name}"
            if sub in MODULES:
                out.append(sub)
            elif alias.name in lazy:
                out.append(lazy[alias.name])
    # the __init__ of every package entered on the way (other than the importer's own and the root)
    own = mod.split(".")
    for target in list(out):
        parts = target.split(".")
        for n in range(2, len(parts)):
            pkg = ".".join(parts[:n])
            if own[:n] != parts[:n]:
                out.append(pkg)
    return [t for t in dict.fromkeys(out) if t != mod]


def import_edges() -> list[Edge]:
    edges = []
    for mod, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in _imports(tree):
            for dst in _targets(mod, node):
                if dst not in MODULES:
                    raise AssertionError(f"{path}:{node.lineno}: {dst} is not a module of pnskit")
                edges.append(Edge(mod, dst, node.lineno))
        if is_package(mod):  # a lazy table may only name modules its package could import directly
            for dst in dict.fromkeys(lazy_table(mod).values()):
                if dst not in MODULES:
                    raise AssertionError(f"{path}: _LAZY names {dst}, not a module of pnskit")
                edges.append(Edge(mod, dst, _lazy_line(path), lazy=True))
    return sorted(set(edges), key=lambda e: (e.src, e.line, e.dst))


def _lazy_line(path: Path) -> int:
    for i, text in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if text.startswith("_LAZY"):
            return i
    return 1


EDGES = import_edges()


def cycles(edges: list[Edge]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), each sorted.

    Lazy-table edges are part of a package's *attributes*, not of its body: importing a
    submodule of a package does not follow them, so they are left out here.
    """
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for e in edges:
        if not e.lazy:
            graph[e.src].add(e.dst)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph)))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_every_module_has_a_layer():
    assert len(MODULES) > 50  # the walk found the package
    for mod in MODULES:
        assert layer(mod) in LAYERS


def test_no_import_of_a_higher_layer():
    upward = [e for e in EDGES if LAYERS.index(layer(e.dst)) > LAYERS.index(layer(e.src))]
    assert not upward, "imports of a higher layer:\n" + "\n".join(map(str, upward))


def test_no_import_cycle():
    found = cycles(EDGES)
    lines = []
    for comp in found:
        members = set(comp)
        lines.append("cycle among " + ", ".join(comp) + ":")
        lines += [f"    {e}" for e in EDGES if e.src in members and e.dst in members and not e.lazy]
    assert not found, "\n".join(lines)


def test_the_checker_sees_function_level_relative_and_lazy_imports():
    """The parser is not vacuous: a known function-level import, a known relative one, a lazy name."""
    pairs = {(e.src, e.dst) for e in EDGES}
    # module level, relative
    assert ("pnskit.arm", "pnskit.validation") in pairs
    # inside a function (planner.py's _default_monitor), relative, two levels up; package init included
    assert ("pnskit.control.planner", "pnskit.avoidance.distance") in pairs
    assert ("pnskit.control.planner", "pnskit.avoidance") in pairs
    # the root facade's lazy table
    assert ("pnskit", "pnskit.pns.solver") in pairs
    # a synthetic upward function-level import is caught
    tree = ast.parse("def f():\n    from ..control.planner import Planner\n")
    node = next(_imports(tree))
    assert set(_targets("pnskit.pns.step_qp", node)) == {"pnskit.control", "pnskit.control.planner"}
    # a name of a lazy package resolves to the module that defines it
    tree = ast.parse("from ..avoidance import SafetySphere\n")
    assert set(_targets("pnskit.pns.step_qp", next(_imports(tree)))) == {"pnskit.avoidance", "pnskit.avoidance.sphere"}
    # an `if TYPE_CHECKING:` body is skipped, its else branch is not
    tree = ast.parse("if TYPE_CHECKING:\n    import pnskit.cli\nelse:\n    import pnskit.figures\n")
    assert [a.name for n in _imports(tree) for a in n.names] == ["pnskit.figures"]
    # a synthetic cycle is found
    fake = [Edge("pnskit.arm", "pnskit.errors", 1), Edge("pnskit.errors", "pnskit.arm", 1)]
    assert cycles(fake) == [["pnskit.arm", "pnskit.errors"]]


# ----------------------------------------------------------------------------- run time

def _run(code: str) -> str:
    env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                          text=True).stdout


def _loaded(statement: str) -> set[str]:
    out = _run(f"import sys\n{statement}\nprint('\\n'.join(sorted(sys.modules)))")
    return set(out.split())


def test_import_pnskit_loads_no_submodule():
    mods = {m for m in _loaded("import pnskit") if m.startswith("pnskit")}
    assert mods == {"pnskit", "pnskit._lazy", "pnskit._extension"}


def test_import_arm_loads_only_the_model():
    mods = _loaded("import pnskit.arm")
    ours = {m for m in mods if m.startswith("pnskit")}
    assert ours <= {"pnskit", "pnskit._lazy", "pnskit._extension", "pnskit.arm", "pnskit.errors",
                    "pnskit.urdf_check",
                    "pnskit.validation"}, sorted(ours)
    assert "scipy" not in mods and "scipy.linalg" not in mods


def test_importing_the_map_parses_no_urdf():
    """Importing every package (PUBLISHED, COMPLETE, scenarios, viewer, CLI) builds no model;
    PUBLISHED and COMPLETE are built on first access, once."""
    out = _run(
        "import pinocchio as pin\n"
        "calls = []\n"
        "for name in ('buildModelFromUrdf', 'buildModelFromXML', 'buildGeomFromUrdf'):\n"
        "    f = getattr(pin, name)\n"
        "    setattr(pin, name, lambda *a, _f=f, **k: (calls.append(1), _f(*a, **k))[1])\n"
        "import pnskit, pnskit.singularity as s, pnskit.singularity.complete as c\n"
        "import pnskit.avoidance, pnskit.pns, pnskit.control, pnskit.scenarios, pnskit.figures\n"
        "import pnskit.viewer, pnskit.cli\n"
        "from pnskit import PNS, SafetySphere, SingularityDistance\n"
        "print(len(calls))\n"
        "P = s.PUBLISHED\n"
        "print(len(calls), len(P), s.PUBLISHED is P, len(s.COMPLETE) > len(P), c.COMPLETE is s.COMPLETE)\n")
    assert out.split() == ["0", "1", "10", "True", "True", "True"]


def test_no_lazy_name_is_also_a_submodule():
    """``pkg.name`` would become the submodule as soon as anything imports it (``discover``)."""
    clashes = [f"{MODULES[pkg]}: _LAZY name {name!r} is also the module {pkg}.{name}"
               for pkg in MODULES if is_package(pkg)
               for name in lazy_table(pkg) if f"{pkg}.{name}" in MODULES]
    assert not clashes, "\n".join(clashes)


LAZY_PACKAGES = sorted(m for m in MODULES if is_package(m) and lazy_table(m))


def _type_checking_names(mod: str) -> set[str]:
    tree = ast.parse(MODULES[mod].read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.If) and _type_checking_test(node):
            for sub in ast.walk(node):
                if isinstance(sub, ast.ImportFrom):
                    names |= {a.asname or a.name for a in sub.names}
    return names


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_lazy_packages_match_their_tables(package):
    """Each lazy name resolves to its module's object; ``__all__`` and the TYPE_CHECKING imports
    (what type checkers see) name the same things as the table."""
    import importlib

    pkg = importlib.import_module(package)
    table = lazy_table(package)
    assert set(table) <= set(pkg.__all__)
    assert set(pkg.__all__) - set(table) <= set(vars(pkg)) | {"PUBLISHED"}  # defined in the package itself
    assert _type_checking_names(package) == set(table)
    for name, where in table.items():
        assert getattr(pkg, name) is getattr(importlib.import_module(where), name), name
    with pytest.raises(AttributeError):
        getattr(pkg, "no_such_name")  # noqa: B009 - a lookup of a name the module lacks is what is tested
    assert set(pkg.__all__) <= set(dir(pkg))


def test_lazy_facade_matches_its_table():
    import pnskit

    assert LAZY_PACKAGES == ["pnskit", "pnskit.avoidance", "pnskit.control", "pnskit.plan", "pnskit.pns",
                             "pnskit.singularity"]
    assert set(pnskit.__all__) == set(lazy_table("pnskit"))
    assert pnskit.avoidance.PNS is pnskit.PNS  # a subpackage is an attribute on first use, as it was when eager
    assert issubclass(pnskit.PNS, pnskit.pns.PNS)  # the core, with the avoidance layer's option
