"""The optional dependencies of :mod:`pnskit.plan`: OMPL and TOPP-RA (``pip install "pnskit[plan]"``)."""

from __future__ import annotations

import importlib.util

__all__ = ["EXTRA", "require_plan_extra", "missing_modules"]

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
