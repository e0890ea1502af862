"""Singularity-distance layer (paper, section 4: eqs. 9–11, virtual joint limits).

* :mod:`.distance` — :class:`SingularityDistance`: d (eq. 9) and d_S (eq. 10)
  to every manifold of the map and the nearest one, single and batched.
* :mod:`.profiles` — the repulsion f(d) and the radial scaling s(d).
* :mod:`.force` — :class:`RepulsiveForce`, the virtual force −f(d)·d_S as a
  joint-velocity preference for the PNS criterion (eq. 6).
* :mod:`.sphere` — :class:`SafetySphere`, the radial safety-sphere rows of eq. (11).
* :mod:`.guard` — :class:`ConditioningGuard`, one inequality row keeping σ_min/σ_max ≥ r_min.
* :mod:`.collision` — :class:`CollisionAvoidance`, inequality rows keeping links and obstacles apart.
* :mod:`.virtual_limits` — :func:`virtual_joint_limits` (the paper's first option).
* :mod:`.manipulability` — analytic ∂J/∂q and the gradients of log det(JJᵀ)
  and σ_min; :func:`sigma_ratio_gradient` (σ_min/σ_max and its gradient, compiled);
  :class:`ManipulabilityGradient` for arms without a map.
* :mod:`.options` — :class:`AvoidanceOptions`, the layer's typed options.
* :mod:`.defaults` — :func:`terms` (and :func:`singularity_avoidance`, its keyword form): the
  preferences and constraints that ``PNS(arm, avoid_singularities=True)`` adds.
* :mod:`.fused` — those terms packed for the one-call control step (``fused_terms``):
  ``PNS.step`` runs envelope, query, force, core, rows and QP in one compiled call.
* ``PNS`` here is :class:`pnskit.pns.PNS` itself (one solver class; ``avoid_singularities=`` is in its
  signature).

The scenarios that use this layer (the L2 path of Fig. 7) are in :mod:`pnskit.scenarios`,
above the planner: nothing here imports them.

Names are loaded on first use (PEP 562, table ``_LAZY``): importing one submodule
does not import the others.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:
    from ..pns.solver import PNS
    from .collision import CollisionAvoidance
    from .defaults import (
        DEFAULT_D_CIRC,
        DEFAULT_D_SAFE,
        DEFAULT_GAIN,
        AvoidanceTerms,
        map_for_arm,
        singularity_avoidance,
        terms,
    )
    from .distance import ON_SINGULARITY, Nearest, SingularityDistance, default_manifolds
    from .force import RepulsiveForce
    from .guard import DEFAULT_RATIO_MIN, ConditioningGuard
    from .manipulability import (
        ManipulabilityGradient,
        jacobian_derivatives,
        log_det_gradient,
        manipulability_gradient,
        sigma_min_gradient,
        sigma_ratio_gradient,
    )
    from .options import AvoidanceOptions
    from .profiles import radial_scaling, repulsion
    from .sphere import SafetySphere
    from .virtual_limits import VirtualLimits, pinned_values, virtual_joint_limits

#: Public name → the module that defines it (relative to this package).
_LAZY = {
    "CollisionAvoidance": ".collision",
    "DEFAULT_D_CIRC": ".defaults",
    "DEFAULT_D_SAFE": ".defaults",
    "DEFAULT_GAIN": ".defaults",
    "map_for_arm": ".defaults",
    "singularity_avoidance": ".defaults",
    "terms": ".defaults",
    "AvoidanceTerms": ".defaults",
    "AvoidanceOptions": ".options",
    "ON_SINGULARITY": ".distance",
    "Nearest": ".distance",
    "SingularityDistance": ".distance",
    "default_manifolds": ".distance",
    "RepulsiveForce": ".force",
    "DEFAULT_RATIO_MIN": ".guard",
    "ConditioningGuard": ".guard",
    "ManipulabilityGradient": ".manipulability",
    "jacobian_derivatives": ".manipulability",
    "log_det_gradient": ".manipulability",
    "manipulability_gradient": ".manipulability",
    "sigma_min_gradient": ".manipulability",
    "sigma_ratio_gradient": ".manipulability",
    "radial_scaling": ".profiles",
    "repulsion": ".profiles",
    "SafetySphere": ".sphere",
    "PNS": "..pns.solver",
    "VirtualLimits": ".virtual_limits",
    "pinned_values": ".virtual_limits",
    "virtual_joint_limits": ".virtual_limits",
}

__all__ = [
    "PNS",
    "AvoidanceOptions",
    "AvoidanceTerms",
    "terms",
    "CollisionAvoidance",
    "DEFAULT_D_CIRC",
    "DEFAULT_D_SAFE",
    "DEFAULT_GAIN",
    "DEFAULT_RATIO_MIN",
    "ConditioningGuard",
    "ManipulabilityGradient",
    "Nearest",
    "ON_SINGULARITY",
    "RepulsiveForce",
    "SafetySphere",
    "SingularityDistance",
    "VirtualLimits",
    "default_manifolds",
    "jacobian_derivatives",
    "log_det_gradient",
    "manipulability_gradient",
    "map_for_arm",
    "pinned_values",
    "radial_scaling",
    "repulsion",
    "sigma_min_gradient",
    "sigma_ratio_gradient",
    "singularity_avoidance",
    "virtual_joint_limits",
]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
