"""Deprecated: moved to :mod:`pnskit.control.stop` (this path works for one release)."""

from __future__ import annotations

from typing import Any

from .._moved import warn_moved
from ..control import stop as _moved
from ..control.stop import *  # noqa: F403  (the same objects, not copies)

MOVED_TO = "pnskit.control.stop"

warn_moved(__name__, MOVED_TO)

__all__ = list(_moved.__all__)


def __getattr__(name: str) -> Any:
    return getattr(_moved, name)  # the old module's other names (private ones too)
