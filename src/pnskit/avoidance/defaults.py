"""Default singularity avoidance for the PNS solver: ``PNS(arm, avoid_singularities=True)``.

:func:`singularity_avoidance` returns the motion preferences (summed into the
criterion's z_r, eq. 6) and the constraints (rows of eq. 7) that the solver
adds. The defaults come from the L2 scenario (:mod:`.scenarios`; Fig. 7):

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

import inspect
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..arm import Arm
from ..errors import InputError
from .distance import SingularityDistance, default_manifolds
from .force import RepulsiveForce
from .guard import DEFAULT_RATIO_MIN, ConditioningGuard
from .manipulability import ManipulabilityGradient
from .profiles import check_radii
from .sphere import SafetySphere

__all__ = ["singularity_avoidance", "avoidance_option_names", "check_avoidance_options",
           "DEFAULT_D_SAFE", "DEFAULT_D_CIRC", "DEFAULT_GAIN", "DEFAULT_BRAKING",
           "map_for_arm"]

DEFAULT_D_SAFE = 0.3
DEFAULT_D_CIRC = 0.1
DEFAULT_GAIN = 0.5
#: κ of the braking-aware sphere and of the conditioning guard's braking bound (every arm).
DEFAULT_BRAKING = 0.5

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
      minute) and stored there. ``None`` if the arm cannot be mapped or its map
      has no family (the caller then falls back to the manipulability gradient).
    """
    if not set(_MAP_JOINTS) <= set(arm.joint_names):
        from ..singularity.mapper import map_for

        try:
            smap = map_for(arm, cache_dir=cache_dir)
        except (ValueError, TypeError, RuntimeError):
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


def singularity_avoidance(
    arm: Arm,
    mode: str = "both",
    d_safe: float = DEFAULT_D_SAFE,
    d_circ: float = DEFAULT_D_CIRC,
    gain: float = DEFAULT_GAIN,
    manifolds: Sequence | None = None,
    k_out: float = 5.0,
    smooth_speed: float = 0.05,
    urgency_offset: float = -1.0,
    sigma_safe: float = 0.05,
    frame: str | None = None,
    ratio_min: float | None = DEFAULT_RATIO_MIN,
    braking: float | None = DEFAULT_BRAKING,
    speed_cap: bool = True,
    floor: float = 0.9,
) -> tuple[tuple, tuple]:
    """Preferences and constraints for singularity avoidance (paper, section 4, eqs. 9–11).

    Args:
        arm: the arm.
        mode: ``"force"`` (repulsive preference), ``"sphere"`` (radial
            safety-sphere rows, eq. 11) or ``"both"``.
        d_safe, d_circ: zone radius and circumvention distance [rad], 0 < d_circ < d_safe.
        gain: f(0) of the repulsion [rad/s].
        manifolds: the map (default :func:`map_for_arm`).
        k_out: outward rate inside d_circ [1/s] (:class:`SafetySphere`).
        smooth_speed: ε of the sphere's C¹ switch-off blend [rad/s] (0: literal row).
        urgency_offset: sphere-row urgency offset (−1: joint limits first).
        sigma_safe: activation threshold of the manipulability fallback (units of J).
        frame: task frame for the fallback and the guard (default ``arm.end_frame``).
        ratio_min: bound on σ_min/σ_max kept by the :class:`~.guard.ConditioningGuard`
            (on every arm, with or without a map); ``None`` leaves the guard out.
        braking: κ of the braking-aware sphere and guard (:class:`SafetySphere`, the share of the
            joint acceleration limits granted to the radial stop), ``None`` for the paper's row
            (eq. 11) and the guard's first-order barrier.
        speed_cap: with ``braking``, the sphere's speed cap (the invariant d ≥ floor·d_circ).
        floor: the fraction of d_circ the speed cap keeps.

    Returns:
        ``(preferences, constraints)``: tuples of callables ``pref(q) -> (nq,)``
        and of :class:`~pnskit.pns.constraint.Constraint` objects.
    """
    if mode not in ("force", "sphere", "both"):
        raise InputError(f"mode must be 'force', 'sphere' or 'both', got {mode!r}")
    check_radii(d_safe, d_circ)
    if not (np.isfinite(gain) and gain > 0):
        raise InputError(f"gain must be a positive finite speed [rad/s], got {gain!r}")
    if manifolds is None:
        manifolds = map_for_arm(arm)
    if braking is not None and (isinstance(braking, str) or not 0.0 < float(braking) <= 1.0):
        raise InputError(f"braking must be a fraction in (0, 1] or None, got {braking!r}")
    guard: tuple = () if ratio_min is None else (
        ConditioningGuard(arm, frame=frame, ratio_min=ratio_min, braking=braking),)
    if manifolds is None:
        return (ManipulabilityGradient(arm, sigma_safe=sigma_safe, gain=gain, frame=frame),), guard
    sd = SingularityDistance(manifolds, joint_names=arm.joint_names)
    prefs: tuple = ()
    cons: tuple = ()
    sphere = SafetySphere(
        sd, d_safe=d_safe, d_circ=d_circ, k_out=k_out, urgency_offset=urgency_offset, smooth_speed=smooth_speed,
        braking=braking, acceleration=None if braking is None else arm.acceleration_limit,
        speed_cap=speed_cap, floor=floor,
    )
    if mode in ("sphere", "both"):
        cons = (sphere,)
    if mode in ("force", "both"):
        # the sphere's radius (its speed cap's zone), so that force and sphere share one query per step
        prefs = (RepulsiveForce(sd, d_safe=d_safe, gain=gain,
                                query_radius=sphere.state_radius if mode == "both" else None),)
    return prefs, cons + guard


def avoidance_option_names() -> tuple[str, ...]:
    """The keyword arguments :func:`singularity_avoidance` takes besides ``arm``, in signature order:
    the valid keys of ``PNS(..., avoidance_options={...})``."""
    return tuple(name for name in inspect.signature(singularity_avoidance).parameters if name != "arm")


def check_avoidance_options(options: Mapping[str, Any] | None) -> dict[str, Any]:
    """``options`` as a dict of keyword arguments for :func:`singularity_avoidance`.

    Raises:
        InputError: ``options`` is not a mapping, or has a key that
            :func:`singularity_avoidance` does not take; the message names the
            unknown keys and lists the valid ones.
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise InputError(f"avoidance_options must be a dict of options, got {type(options).__name__}; "
                         f"valid keys: {', '.join(avoidance_option_names())}")
    params = inspect.signature(singularity_avoidance).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):  # a wrapper that takes any keyword
        return dict(options)
    valid = avoidance_option_names()
    unknown = [str(k) for k in options if k not in valid]
    if unknown:
        raise InputError(f"unknown avoidance option{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(repr(k) for k in unknown)}; valid keys: {', '.join(valid)}")
    return dict(options)
