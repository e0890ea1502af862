"""The logarithm of a rotation, log: SO(3) → so(3), compiled (the orientation error of a reference).

A reference's orientation feedback is ``K log(R_d Rᵀ)`` (:class:`pnskit.control.reference.JointPath`): the
axis–angle vector ω = θ a of the rotation E = R_d Rᵀ, θ ∈ [0, π]. With c = (tr E − 1)/2 = cos θ and
w = ½ (E₃₂ − E₂₃, E₁₃ − E₃₁, E₂₁ − E₁₂) = sin θ · a, θ = atan2(‖w‖, c) and

* ω = (θ / sin θ) w for θ ∈ [10⁻⁵, θ_π], sin θ = ‖w‖ > 0 there;
* ω = (1 + θ²/6) w below 10⁻⁵ rad (θ/sin θ to its second-order term: the next one, 7θ⁴/360, is below 10⁻²⁰);
* beyond θ_π (c < −0.9, θ > 2.69 rad), where w's direction is ill-conditioned, the axis from the symmetric part
  ½ (E + Eᵀ) − c I = (1 − c) a aᵀ: its largest diagonal entry (≥ (1 − c)/3 > 0) gives a's largest entry, its
  row the others, and the sign is w's (a · w = sin θ ≥ 0).

Every division meets a denominator bounded away from zero in its branch; a matrix that is not a rotation
(sin θ = 0 at θ ≥ 10⁻⁵, or no positive diagonal of the symmetric part near π) gives 0 instead of a division
by zero. Agrees with Pinocchio's
``log3`` to rounding (``tests/test_rotation_log.py``: random rotations, θ near 0 and near π).
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["log3_row_major"]

#: Below this angle [rad] θ / sin θ is its series 1 + θ²/6.
SMALL_ANGLE = 1e-5
#: Below this cos θ (θ > 2.69 rad) the axis comes from the symmetric part.
NEAR_PI_COS = -0.9


@njit(cache=True)
def log3_row_major(E):
    """ω = log(E) (module doc) of the rotation matrix ``E`` given row-major as 9 entries (the slice a
    :mod:`.joint_path` sample writes); returns ``(ω₁, ω₂, ω₃)`` [rad]."""
    w0 = 0.5 * (E[7] - E[5])
    w1 = 0.5 * (E[2] - E[6])
    w2 = 0.5 * (E[3] - E[1])
    c = 0.5 * (E[0] + E[4] + E[8] - 1.0)
    if c > 1.0:
        c = 1.0
    elif c < -1.0:
        c = -1.0
    s = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    theta = math.atan2(s, c)
    if theta < SMALL_ANGLE:
        f = 1.0 + theta * theta / 6.0
        return f * w0, f * w1, f * w2
    if c >= NEAR_PI_COS:
        if not s > 0.0:  # θ ≥ 10⁻⁵ with sin θ = 0: not a rotation (a rotation's s = sin θ > 0 here)
            return 0.0, 0.0, 0.0
        f = theta / s
        return f * w0, f * w1, f * w2
    one_c = 1.0 - c  # ≥ 1.9
    d0, d1, d2 = E[0] - c, E[4] - c, E[8] - c
    if not max(d0, d1, d2) > 0.0:  # a rotation's largest is ≥ (1 − c)/3 > 0
        return 0.0, 0.0, 0.0
    if d0 >= d1 and d0 >= d2:
        a0 = math.sqrt(d0 / one_c)  # d0 ≥ (1 − c)/3 up to rounding
        a1 = 0.5 * (E[1] + E[3]) / (one_c * a0)
        a2 = 0.5 * (E[2] + E[6]) / (one_c * a0)
    elif d1 >= d2:
        a1 = math.sqrt(d1 / one_c)
        a0 = 0.5 * (E[1] + E[3]) / (one_c * a1)
        a2 = 0.5 * (E[5] + E[7]) / (one_c * a1)
    else:
        a2 = math.sqrt(d2 / one_c)
        a0 = 0.5 * (E[2] + E[6]) / (one_c * a2)
        a1 = 0.5 * (E[5] + E[7]) / (one_c * a2)
    n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)  # ≥ the largest entry ≥ 1/√3 up to rounding
    if a0 * w0 + a1 * w1 + a2 * w2 < 0.0:
        n = -n
    f = theta / n
    return f * a0, f * a1, f * a2
