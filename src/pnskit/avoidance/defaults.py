"""Default singularity avoidance for the PNS solver: ``PNS(arm, avoid_singularities=True)``.

:func:`terms` returns the motion preferences (summed into the criterion's z_r, eq. 6) and the
constraints (rows of eq. 7) that the solver adds, built from an
:class:`~pnskit.avoidance.AvoidanceOptions`; ``avoid_singularities=True`` is sugar over exactly that
(``PNS(arm, preferences=t.preferences, constraints=t.constraints)`` gives the same solver).
The defaults come from the L2 scenario (:mod:`.scenarios`; Fig. 7):

* ``d_safe = 0.3 rad`` — the zone where force and sphere act. Smaller than
  half the distance between two branches of any Table 1 manifold
  (π/(2√2) ≈ 1.11 rad), so the nearest branch never switches inside a zone,
  and wide enough that the radial deceleration stays gentle at the speeds of
  the scenario (max |q̈| ≈ 0.7 rad/s² at 0.1 m/s of E).
* ``d_circ = 0.1 rad`` — the circumvention distance: the sphere rows stop the
  radial approach before it (min d ≈ 0.12–0.15 rad in the scenario).
* ``gain = 0.5 rad/s`` — f(0) of the repulsion, comparable to the joint speeds
  of the scenario (≤ 0.3 rad/s); with the force alone the scenario keeps
  d ≥ 0.106 rad.
* ``mode = "both"``: the force pushes early and softly, the sphere guarantees
  d ≥ d_circ; ``"force"`` spends no redundant DOF; ``"sphere"`` spends one DOF
  only while a sphere is entered *and* approached.

An arm without the RTR⁶ joint names is avoided with its
:class:`~pnskit.singularity.singular_map.SingularMap` (:func:`map_for_arm`, cached
on disk). On every arm the sphere is *braking-aware* by default (``braking`` =
:data:`DEFAULT_BRAKING`; :class:`.SafetySphere`): in a control loop the envelope
outranks the sphere, and the paper's row lets fast approaches pass d_circ (measured
on seeded Panda and xArm7 tasks through the Planner: min d 0.062–0.112 rad with the
paper's row; on the bundled arm 0.059 rad); its speed cap makes d ≥ 0.9 d_circ
invariant under the acceleration limits. ``braking=None`` gives the paper's row
(eq. 11) alone. An arm that cannot be mapped gets the manipulability-gradient
preference of :mod:`.manipulability` (Pinocchio's kinematic Hessian) and no sphere rows.
The control period reaches every term through the step (``state.dt``), never through
these options.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any, NamedTuple

from ..arm import Arm
from ..errors import MapWarning
from .distance import SingularityDistance, default_manifolds
from .force import RepulsiveForce
from .guard import ConditioningGuard
from .manipulability import ManipulabilityGradient
from .options import DEFAULT_BRAKING, DEFAULT_D_CIRC, DEFAULT_D_SAFE, DEFAULT_GAIN, AvoidanceOptions
from .sphere import SafetySphere

__all__ = ["terms", "AvoidanceTerms", "singularity_avoidance", "solver_terms", "DEFAULT_D_SAFE", "DEFAULT_D_CIRC",
           "DEFAULT_GAIN", "DEFAULT_BRAKING", "map_for_arm", "avoidance_locks"]

_MAP_JOINTS = ("SH", "UA", "EL", "LA", "WT")


def map_for_arm(arm: Arm, cache_dir=None):
    """The singularity map used for ``arm``'s avoidance layer.

    * The bundled arm (same joint names and lengths d3, d4, d5, d8) gets
      :func:`~.distance.default_manifolds` (complete map if available, else
      Table 1); an RTR⁶ arm with other lengths gets Table 1 rebuilt for its
      lengths (L4's angle depends on d3/d4); the complete map is then not used,
      as its families were derived for the bundled geometry.
    * Any other arm gets its :class:`~pnskit.singularity.singular_map.SingularMap`
      for its end frame, from the disk cache (``cache_dir``, default
      ``$PNSKIT_MAP_CACHE`` or ``~/.cache/pnskit/maps``) or computed by
      :func:`~pnskit.singularity.mapper.map_arm` on first use (seconds to a
      minute) and stored there. ``None`` if the arm cannot be mapped (with a
      :class:`~pnskit.errors.MapWarning` naming the mapper's error) or its map
      has no family (the caller then falls back to the manipulability gradient).
      The map is of the Jacobian the controller uses: only joints that do not move the end
      frame are locked (:func:`avoidance_locks`), not the ones the mapper locks by name.
    """
    if not set(_MAP_JOINTS) <= set(arm.joint_names):
        from ..singularity.mapper import map_for

        try:
            smap = map_for(arm, cache_dir=cache_dir, **avoidance_locks(arm))
        except (ValueError, TypeError, RuntimeError) as exc:  # reported, not silent: the fallback is weaker
            name = arm.source or arm.model.name
            warnings.warn(f"no singular map for the arm of {name!r} ({type(exc).__name__}: {exc}); its avoidance "
                          "layer falls back to the manipulability gradient", MapWarning, stacklevel=2)
            return None
        return smap if smap.families else None
    from ..singularity import PUBLISHED
    from ..singularity.published import arm_lengths, published_manifolds

    ref = PUBLISHED[0].joint_names
    if tuple(arm.joint_names) != tuple(ref):
        return published_manifolds(arm)
    try:
        from ..arm import load_arm

        same = all(
            abs(a - b) < 1e-9
            for a, b in zip(arm_lengths(arm).values(), arm_lengths(load_arm()).values(), strict=True)
        )
    except Exception:
        same = False
    return default_manifolds() if same else published_manifolds(arm)


def avoidance_locks(arm: Arm) -> dict[str, Any]:
    """The ``locked_joints`` keyword of the map used for ``arm``'s avoidance (``{}``: the mapper's own choice).

    The mapper locks the joints that do not move the end frame and, by name, end-effector joints
    (``grip``, ``finger``, ``jaw``: :func:`~pnskit.singularity.mapper.task_joints`). A controller moves
    every joint of the arm, so a joint locked by name that moves the frame makes the map describe
    another Jacobian: its families are singular for the arm without that joint, not for the arm the
    controller drives (example-robot-data's ``talos_left_arm.urdf``: σ_min/σ_max 0.023 on its
    "family", where the sphere stopped a conditioned joint path). Such an arm is mapped with only
    the joints that do not move the frame locked; any other keeps the default (and its cached map).
    """
    from ..singularity.mapper import task_joints

    auto, _ = task_joints(arm, arm.end_frame)
    still, _ = task_joints(arm, arm.end_frame, by_name=False)
    return {} if auto == still else {"locked_joints": still}


class AvoidanceTerms(NamedTuple):
    """What the layer adds to a :class:`~pnskit.pns.PNS`: ``PNS(arm, preferences=t.preferences,
    constraints=t.constraints)`` (or ``PNS(arm, avoid_singularities=True)``, which adds exactly these)."""

    #: Joint-velocity preferences summed into criterion (6)'s z_r: the repulsive force (eq. 10), or
    #: the manipulability gradient on an arm without a map.
    preferences: tuple
    #: Rows of eq. (7): the safety sphere (eq. 11) and the conditioning guard.
    constraints: tuple


def terms(arm: Arm, options: AvoidanceOptions | Mapping[str, Any] | None = None) -> AvoidanceTerms:
    """The preferences and constraints of singularity avoidance (paper, section 4, eqs. 9–11) for ``arm``.

    Args:
        arm: the arm.
        options: an :class:`~pnskit.avoidance.AvoidanceOptions` (or a dict of its fields; default: the defaults).

    Returns:
        :class:`AvoidanceTerms`: with a map (``options.manifolds``, else :func:`map_for_arm`) the
        repulsive force (modes ``"force"``/``"both"``) and the safety sphere (``"sphere"``/``"both"``);
        without one the manipulability gradient; and the conditioning guard unless ``ratio_min`` is None.
    """
    o = AvoidanceOptions.from_mapping(options)
    manifolds = map_for_arm(arm) if o.manifolds is None else o.manifolds
    guard: tuple = () if o.ratio_min is None else (
        ConditioningGuard(arm, frame=o.frame, ratio_min=o.ratio_min, braking=o.braking),)
    if manifolds is None:
        return AvoidanceTerms((ManipulabilityGradient(arm, sigma_safe=o.sigma_safe, gain=o.gain, frame=o.frame),),
                              guard)
    sd = SingularityDistance(manifolds, joint_names=arm.joint_names)
    prefs: tuple = ()
    cons: tuple = ()
    sphere = SafetySphere(
        sd, d_safe=o.d_safe, d_circ=o.d_circ, k_out=o.k_out, urgency_offset=o.urgency_offset,
        smooth_speed=o.smooth_speed, braking=o.braking,
        acceleration=None if o.braking is None else arm.acceleration_limit, speed_cap=o.speed_cap, floor=o.floor,
    )
    if o.mode in ("sphere", "both"):
        cons = (sphere,)
    if o.mode in ("force", "both"):
        # the sphere's radius (its speed cap's zone), so that force and sphere share one query per step
        prefs = (RepulsiveForce(sd, d_safe=o.d_safe, gain=o.gain,
                                query_radius=sphere.state_radius if o.mode == "both" else None),)
    return AvoidanceTerms(prefs, cons + guard)


def singularity_avoidance(arm: Arm, **options: Any) -> AvoidanceTerms:
    """:func:`terms` with the options as keywords (the fields of :class:`~pnskit.avoidance.AvoidanceOptions`:
    ``mode``, ``d_safe``, ``d_circ``, ``gain``, ``braking``, ``ratio_min``, …).

    Raises:
        InputError: a keyword that is not an option, or a value out of its range.
    """
    return terms(arm, AvoidanceOptions.from_mapping(options))


def solver_terms(arm: Arm, options: Any, paper: bool) -> AvoidanceTerms:
    """What ``PNS(arm, avoid_singularities=True, avoidance_options=options)`` adds (:func:`terms`); for
    :meth:`PNS.paper <pnskit.pns.PNS.paper>` (``paper``) the paper's own layer,
    :meth:`AvoidanceOptions.paper <pnskit.avoidance.AvoidanceOptions.paper>`. The package root installs
    this as the solver core's builder (``pnskit._extension``)."""
    return terms(arm, AvoidanceOptions.paper(options) if paper else AvoidanceOptions.from_mapping(options))
