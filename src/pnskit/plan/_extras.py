"""The optional dependencies of :mod:`pnskit.plan`: OMPL and TOPP-RA (``pip install "pnskit[plan]"``)."""

from __future__ import annotations

import importlib.util

__all__ = ["EXTRA", "require_plan_extra", "missing_modules", "import_toppra"]

#: The extra that installs them.
EXTRA = "plan"

#: Import name → distribution name.
_MODULES = {"ompl": "ompl", "toppra": "toppra"}


def missing_modules() -> list[str]:
    """Distributions of the extra that cannot be imported here."""
    missing = []
    for module, dist in _MODULES.items():
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):  # a module set to None in sys.modules (tests) or a broken install
            found = False
        if not found:
            missing.append(dist)
    return missing


def require_plan_extra() -> None:
    """Raise ``ImportError`` naming the extra when OMPL or TOPP-RA is missing."""
    missing = missing_modules()
    if missing:
        raise ImportError(
            f"pnskit.plan needs the optional extra [{EXTRA}] ({', '.join(missing)} not installed): "
            f'pip install "pnskit[{EXTRA}]"'
        )


def import_toppra():
    """``import toppra`` without importing ``matplotlib.pyplot`` (about 1 s of the first plan).

    TOPP-RA imports pyplot when it is imported, for its plotting helpers only. While it loads,
    ``matplotlib`` and ``matplotlib.pyplot`` stand in ``sys.modules`` as placeholders (removed
    after): its ``plt`` is then a proxy that imports the real pyplot on first use. Where
    matplotlib is already imported, toppra is imported as it is."""
    import sys

    if "toppra" in sys.modules or "matplotlib" in sys.modules:
        return importlib.import_module("toppra")
    import types

    from .._lazy import LazyModule

    pyplot = LazyModule("matplotlib.pyplot")
    package = types.ModuleType("matplotlib")
    package.__path__ = []  # a package, so that "matplotlib.pyplot" resolves to the proxy
    package.pyplot = pyplot  # type: ignore[attr-defined]
    sys.modules["matplotlib"], sys.modules["matplotlib.pyplot"] = package, pyplot  # type: ignore[assignment]
    try:
        return importlib.import_module("toppra")
    finally:
        for name, placeholder in (("matplotlib", package), ("matplotlib.pyplot", pyplot)):
            if sys.modules.get(name) is placeholder:
                del sys.modules[name]
