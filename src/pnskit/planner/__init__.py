"""Deprecated: the local control loop moved to :mod:`pnskit.control` (this path works for one release).

``import pnskit.planner`` warns once (:class:`DeprecationWarning`); its names are those of
:mod:`pnskit.control`, the same objects, loaded on first use as there. The old submodules
(``pnskit.planner.planner``, ``.log``, ``.plant``, ``.preview``, ``.stop``, ``.outcome``, ``.tasks``;
``.trajectory``, now :mod:`pnskit.control.reference`) are shims of the same kind.
"""

from __future__ import annotations

import importlib
from typing import Any

import pnskit.control as _control

from .._moved import warn_moved

MOVED_TO = "pnskit.control"

warn_moved(__name__, MOVED_TO)

__all__ = list(_control.__all__)


#: The old submodules, each a shim of its new module.
_SUBMODULES = ("log", "outcome", "planner", "plant", "preview", "stop", "tasks", "trajectory")


def __getattr__(name: str) -> Any:
    if name in __all__:
        return getattr(_control, name)  # loaded on first use, as pnskit.control does
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
