"""Old import paths kept for one release: a module that moved warns once and re-exports the new one.

A shim module calls :func:`warn_moved` at import (a :class:`DeprecationWarning` naming the new path,
attributed to the importing line) and star-imports the new module, so its public names are the same
objects, not copies; its ``MOVED_TO`` names the new path (for the docs build and the tests, which
leave shims out). Model layer: imports nothing of pnskit.
"""

from __future__ import annotations

import warnings

__all__ = ["warn_moved"]


def warn_moved(old: str, new: str) -> None:
    """Warn that module ``old`` moved to ``new`` (once per process: a module body runs once)."""
    # stacklevel 3: past this function and the shim's body to the line importing it
    # (Python skips importlib's own frames when it counts).
    warnings.warn(f"{old} is deprecated and will be removed in the next release: import {new} instead",
                  DeprecationWarning, stacklevel=3)
