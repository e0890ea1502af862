"""The solver core's extension points: who builds ``avoid_singularities=True``, and who packs it for one call.

:class:`~pnskit.pns.PNS` knows nothing of singular maps: the distance layer
(:mod:`pnskit.avoidance`) sits above it and imports it, never the reverse. Its
``avoid_singularities=True`` is sugar for the preferences and constraints that layer builds
(:func:`pnskit.avoidance.terms`). The package root, which composes the layers, installs that
builder here (:func:`pnskit.avoidance.defaults.solver_terms`, loaded on first use) when
``import pnskit`` runs — which Python does before any submodule, so every ``PNS`` finds it.
The second point is the same layer's pack of those terms for the one-call control step
(:func:`pnskit.avoidance.fused.fused_terms`): the solver asks it, at its first control step and
whenever its terms change, whether its preferences and constraints are exactly that layer's.
This module imports nothing: it is loaded with the root.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["AvoidanceBuilder", "FusedBuilder", "install_avoidance", "avoidance_builder", "install_fused",
           "fused_builder"]

#: ``(arm, options, paper) -> (preferences, constraints)``: ``options`` as the caller gave them
#: (an ``AvoidanceOptions``, a dict or None), ``paper`` true for ``PNS.paper``'s own layer.
AvoidanceBuilder = Callable[[Any, Any, bool], tuple[tuple, tuple]]

#: ``(preferences, constraints, frame_id, m) -> pack or None``: the terms packed for the compiled step.
FusedBuilder = Callable[[list, list, int, int], Any]

_builder: AvoidanceBuilder | None = None
_fused: FusedBuilder | None = None


def install_avoidance(builder: AvoidanceBuilder) -> None:
    """Install the builder of ``avoid_singularities=True`` (the package root does, on import)."""
    global _builder
    _builder = builder


def avoidance_builder() -> AvoidanceBuilder | None:
    """The installed builder (``None`` only if the package root was bypassed)."""
    return _builder


def install_fused(builder: FusedBuilder) -> None:
    """Install the packer of the one-call control step (the package root does, on import)."""
    global _fused
    _fused = builder


def fused_builder() -> FusedBuilder | None:
    """The installed packer (``None``: every step is composed term by term)."""
    return _fused
