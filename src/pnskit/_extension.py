"""The solver core's one extension point: who builds ``avoid_singularities=True``.

:class:`~pnskit.pns.PNS` knows nothing of singular maps: the distance layer
(:mod:`pnskit.avoidance`) sits above it and imports it, never the reverse. Its
``avoid_singularities=True`` is sugar for the preferences and constraints that layer builds
(:func:`pnskit.avoidance.terms`). The package root, which composes the layers, installs that
builder here (:func:`pnskit.avoidance.defaults.solver_terms`, loaded on first use) when
``import pnskit`` runs — which Python does before any submodule, so every ``PNS`` finds it.
This module imports nothing: it is loaded with the root.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["AvoidanceBuilder", "install_avoidance", "avoidance_builder"]

#: ``(arm, options, paper) -> (preferences, constraints)``: ``options`` as the caller gave them
#: (an ``AvoidanceOptions``, a dict or None), ``paper`` true for ``PNS.paper``'s own layer.
AvoidanceBuilder = Callable[[Any, Any, bool], tuple[tuple, tuple]]

_builder: AvoidanceBuilder | None = None


def install_avoidance(builder: AvoidanceBuilder) -> None:
    """Install the builder of ``avoid_singularities=True`` (the package root does, on import)."""
    global _builder
    _builder = builder


def avoidance_builder() -> AvoidanceBuilder | None:
    """The installed builder (``None`` only if the package root was bypassed)."""
    return _builder
