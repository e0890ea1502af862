"""PEP 562 lazy exports for pnskit's packages (model layer: imports nothing of pnskit).

A package lists its public names in a ``_LAZY`` table (name → module, relative to the
package) and installs::

    __getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)

The first access to a name imports its module and keeps the value in the package, so
later accesses cost nothing; a submodule not in the table (``pkg.sub``) is imported on
access too, as an eager ``__init__`` would have made it available.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable, Iterable, Mapping
from typing import Any


def lazy_exports(package: str, table: Mapping[str, str], public: Iterable[str]
                 ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``; see the module doc."""
    names = tuple(public)

    def __getattr__(name: str) -> Any:
        where = table.get(name)
        if where is not None:
            value = getattr(importlib.import_module(where, package), name)
        else:
            spec = None
            if not name.startswith("__"):
                try:
                    spec = importlib.util.find_spec(f"{package}.{name}")
                except (ImportError, ValueError):
                    spec = None
            if spec is None:
                raise AttributeError(f"module {package!r} has no attribute {name!r}")
            value = importlib.import_module(f"{package}.{name}")
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(names))

    return __getattr__, __dir__


class LazyModule:
    """A module imported on the first attribute access (``lapack = LazyModule("scipy.linalg.lapack")``).

    Each attribute read is then kept on the proxy, so later reads cost what a module
    attribute costs.
    """

    def __init__(self, name: str) -> None:
        self._name = name

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("__"):
            raise AttributeError(attr)
        value = getattr(importlib.import_module(self._name), attr)
        setattr(self, attr, value)
        return value

    def __repr__(self) -> str:
        return f"<lazy module {self._name!r}>"
