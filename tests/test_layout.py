"""The source tree's names: no module file name three times, and the moved modules' old paths.

``pnskit.planner`` (the local control loop) is now :mod:`pnskit.control`, its ``trajectory`` module
:mod:`pnskit.control.reference`, and ``pnskit.viewer.trajectory`` is :mod:`pnskit.viewer.playback`.
Each old path still imports for one release: it warns (a ``DeprecationWarning`` naming the new
path, attributed to the importing line) and its names are the new module's objects, not copies.
Nothing of the project itself uses an old path any more.
"""

from __future__ import annotations

import collections
import importlib
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "pnskit"

#: Old module path → the module it moved to.
MOVED = {
    "pnskit.planner": "pnskit.control",
    "pnskit.planner.planner": "pnskit.control.planner",
    "pnskit.planner.trajectory": "pnskit.control.reference",
    "pnskit.planner.log": "pnskit.control.log",
    "pnskit.planner.plant": "pnskit.control.plant",
    "pnskit.planner.preview": "pnskit.control.preview",
    "pnskit.planner.stop": "pnskit.control.stop",
    "pnskit.planner.outcome": "pnskit.control.outcome",
    "pnskit.planner.tasks": "pnskit.control.tasks",
    "pnskit.viewer.trajectory": "pnskit.viewer.playback",
}


def _is_shim(path: Path) -> bool:
    return re.search(r"^MOVED_TO = ", path.read_text(encoding="utf-8"), re.M) is not None


SHIMS = sorted(p for p in SRC.rglob("*.py") if _is_shim(p))


def test_the_shims_are_the_moved_modules():
    names = {".".join(p.relative_to(SRC.parent).with_suffix("").parts).removesuffix(".__init__") for p in SHIMS}
    assert names == set(MOVED)


def test_no_module_file_name_three_times():
    """A file name (``trajectory.py``) names one concept: at most two modules share one
    (``__init__.py`` aside; the old paths' shims, removed next release, aside)."""
    counts = collections.Counter(p.name for p in SRC.rglob("*.py") if p.name != "__init__.py" and p not in SHIMS)
    assert len(counts) > 50  # the walk found the package
    repeated = {name: sorted(str(p.relative_to(SRC)) for p in SRC.rglob(name)) for name, n in counts.items() if n >= 3}
    assert not repeated, repeated


def _forget(old: str) -> None:
    """Drop the shim ``old`` (and the shims below it) so that the next import runs its body again."""
    for name in [m for m in sys.modules if m == old or m.startswith(old + ".")]:
        if name in MOVED:
            del sys.modules[name]
            parent, _, attr = name.rpartition(".")
            if parent in sys.modules and attr in vars(sys.modules[parent]):
                delattr(sys.modules[parent], attr)


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_path_warns_and_gives_the_same_objects(old):
    new = importlib.import_module(MOVED[old])
    _forget(old)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        __import__(old)  # the import statement's own machinery: the warning's frame is this line
    mine = [w for w in caught if issubclass(w.category, DeprecationWarning) and f"{old} is deprecated" in str(w.message)]
    assert len(mine) == 1, [str(w.message) for w in caught]
    assert f"import {MOVED[old]} instead" in str(mine[0].message)
    assert mine[0].filename == __file__
    shim = sys.modules[old]
    assert shim.MOVED_TO == MOVED[old]
    assert list(shim.__all__) == list(new.__all__) and len(new.__all__) > 0
    for name in new.__all__:
        assert getattr(shim, name) is getattr(new, name), name
    with warnings.catch_warnings(record=True) as again:  # once: a second import is the cached module
        warnings.simplefilter("always")
        __import__(old)
    assert not [w for w in again if issubclass(w.category, DeprecationWarning)]
    with pytest.raises(AttributeError):
        getattr(shim, "no_such_name")  # noqa: B009 - a lookup of a name the module lacks is what is tested


def test_old_paths_reach_private_names_and_submodules():
    """What code written against the old tree reached: a private helper, a submodule as an attribute."""
    import pnskit.control.planner as planner_module
    import pnskit.control.reference as reference_module

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import pnskit.planner as old
        import pnskit.planner.planner as old_planner

        assert old_planner._default_monitor is planner_module._default_monitor
        assert old.trajectory.PosesOnly is reference_module.PosesOnly  # loaded through the package's attribute
        assert old.Planner is planner_module.Planner
        assert "Planner" in dir(old)


def test_old_package_stays_lazy_and_its_warning_can_be_an_error():
    """``import pnskit.planner`` imports no more than ``import pnskit.control`` (the loop on first use),
    and under ``-W error::DeprecationWarning`` it fails, naming the new path."""
    code = ("import sys, warnings\n"
            "warnings.simplefilter('ignore', DeprecationWarning)\n"
            "import pnskit.planner\n"
            "print('pnskit.control.planner' in sys.modules, pnskit.planner.StraightLine.__module__)\n")
    env = dict(os.environ, PYTHONPATH=str(SRC.parent) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True).stdout
    assert out.split() == ["False", "pnskit.control.reference"]
    failed = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", "import pnskit.planner"],
                            env=env, capture_output=True, text=True)
    assert failed.returncode != 0 and "import pnskit.control instead" in failed.stderr


#: The project's own files: none names an old path (the shims and this test aside; a line that
#: says "old path" explains the deprecation).
OLD_PATH = re.compile(r"pnskit[./]planner\b|pnskit[./]viewer[./]trajectory\b|from \.\.planner\b")
SEARCHED = ("src", "tests", "benchmarks", "docs", "notebooks", "tools")


def _project_files():
    # the files under version control (a checkout also holds build output: egg-info, generated API pages)
    tracked = subprocess.run(["git", "ls-files", "--", *SEARCHED], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    for name in sorted(tracked):
        path = ROOT / name
        if path.suffix in (".py", ".md", ".rst", ".txt", ".toml", ".cfg") and path.is_file():
            yield path
    yield ROOT / "README.md"
    yield ROOT / "Makefile"
    yield ROOT / "pyproject.toml"


def test_nothing_uses_an_old_path():
    skip = set(SHIMS) | {Path(__file__).resolve()}
    found = []
    for path in _project_files():
        if path in skip:
            continue
        for i, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if OLD_PATH.search(line) and "old path" not in line:
                found.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    # relative imports of an old path from its own parent package
    for package, old in ((SRC, "planner"), (SRC / "viewer", "trajectory")):
        for path in sorted(package.glob("*.py")):
            if path not in skip and re.search(rf"^\s*from \.{old}\b", path.read_text(encoding="utf-8"), re.M):
                found.append(f"{path.relative_to(ROOT)}: from .{old} import ...")
    assert not found, "old paths still used:\n" + "\n".join(found)


def test_the_old_path_search_is_not_vacuous():
    assert OLD_PATH.search("from pnskit.planner import Planner")
    assert OLD_PATH.search("    from ..planner.log import Log")
    assert OLD_PATH.search("{py:class}`~pnskit.planner.trajectory.Reference`")
    assert OLD_PATH.search("import pnskit.viewer.trajectory")
    assert not OLD_PATH.search("from pnskit.control import Planner")
    assert not OLD_PATH.search("from .planner import Planner")  # pnskit.control.planner, from pnskit.control
