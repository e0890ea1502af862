"""Scalar profiles of the distance layer: the repulsion f(d), the radial scaling s(d), the braking speed.

Both are functions of the distance d [rad] of eq. (9).

Repulsion (the virtual force of section 4, ``f_S := f(d) d_S``):

    f(d) = k (1 − d/d_safe)²   for 0 ≤ d < d_safe,   0 for d ≥ d_safe,

in rad/s (it is a joint-velocity preference). f(0) = k, and f and f' both
vanish at d_safe (f'(d) = −2k/d_safe · (1 − d/d_safe)), so the preference
switches on with continuous value *and* slope (C¹): no jump of q̇ nor of q̈
when the arm enters the zone. Bounded by k, unlike a 1/d barrier.

Radial scaling (condition 11, analogous to the joint-limit scaling of Fig. 12):
with x = (d − d_circ)/(d_safe − d_circ) clipped to [0, 1],

    s(d) = x (2 − x) = 1 − (1 − x)²,

so s = 1 with zero slope at d_safe (the row d_Sᵀq̇ = s·d_Sᵀq̇_unc equals the
unconstrained solution when it switches on, and ds/dt = 0 there: q̇ and q̈ stay
continuous) and s = 0 at d_circ with slope 2/(d_safe − d_circ). Near d_circ the
radial approach obeys ḋ ≈ −2x·v_unc, i.e. d − d_circ decays exponentially: the
arm comes to rest radially *before* d_circ and never reaches it in continuous
time (with explicit Euler, as long as 2·v_unc·dt < d_safe − d_circ). This is
the same quadratic as the joint-limit rows of :mod:`pnskit.pns.joint_limits`.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..kernel.sphere_rows import braking_speed as _braking_speed

__all__ = ["repulsion", "radial_scaling", "check_radii", "braking_speed"]


def check_radii(d_safe: float, d_circ: float | None = None) -> None:
    """Validate the radii: finite, 0 < d_circ < d_safe ≤ π (InputError otherwise)."""
    for name, v in (("d_safe", d_safe), ("d_circ", d_circ)):
        if v is None:
            continue
        if not isinstance(v, (int, float, np.floating)) or not math.isfinite(float(v)):
            raise InputError(f"{name} must be a finite number [rad], got {v!r}")
    if not 0.0 < float(d_safe) <= math.pi:
        raise InputError(f"d_safe must lie in (0, π] rad, got {d_safe!r}")
    if d_circ is not None and not 0.0 < float(d_circ) < float(d_safe):
        raise InputError(f"need 0 < d_circ < d_safe, got d_circ={d_circ!r}, d_safe={d_safe!r}")


def repulsion(d, d_safe: float, gain: float) -> np.ndarray:
    """f(d) = gain·(1 − d/d_safe)² inside the zone, 0 outside [rad/s] (C¹ at d_safe)."""
    x = np.clip(1.0 - np.asarray(d, dtype=float) / d_safe, 0.0, 1.0)
    return gain * x * x


def radial_scaling(d, d_safe: float, d_circ: float) -> np.ndarray:
    """s(d) = x(2 − x), x = (d − d_circ)/(d_safe − d_circ) ∈ [0, 1]: 1 at d_safe (zero slope), 0 at d_circ."""
    x = np.clip((np.asarray(d, dtype=float) - d_circ) / (d_safe - d_circ), 0.0, 1.0)
    return x * (2.0 - x)


def braking_speed(room: float, a: float, dt: float | None) -> float:
    """``v_brake(h; a) = a (√(dt² + 2h/a) − dt)`` [rad/s]: the speed from which decelerations ≤ a
    stop within ``room`` = h ≥ 0 [rad] with each command held for ``dt`` (``√(2ah)`` without dt).

    Evaluated as ``2h / (√(dt² + 2h/a) + dt)`` (no cancellation for small h), so that one step at
    that speed never uses up the room, ``v_brake(h)·dt < h``, in floating point too (the compiled
    :func:`pnskit.kernel.sphere_rows.braking_speed`, which the control step's rows use)."""
    return float(_braking_speed(float(room), float(a), -1.0 if dt is None else float(dt)))
