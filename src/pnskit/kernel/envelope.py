"""The envelope box of one step (speed, braking-distance position and acceleration bounds per joint)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Floor of the period [s] the box divides by (the smallest positive normal float).
_DT_FLOOR = float(np.finfo(float).tiny)
#: The largest finite bound of the box [rad/s, m/s]. A joint without a speed and an acceleration limit
#: is bounded by room/dt alone, beyond 10¹⁵⁰ for dt → 0 or a q far outside its range: the step QP
#: scales its weights by ‖box‖², which overflowed there (q̇ = NaN). No command needs more; ±inf stays.
BOX_CAP = 1e100


@njit(cache=True)
def envelope_box_into(q, qdot_prev, dt, velocity, acceleration, lower, upper, use_v, use_a, use_p, lo, hi):
    """The envelope box of one control step, ``lo ≤ q̇ ≤ hi`` [rad/s, m/s] (:mod:`pnskit.pns.envelope`).

    Per joint i, in this order:

    * speed: ``|q̇_i| ≤ v_i`` (``use_v``);
    * position (``use_p``), keeping the braking distance at the acceleration limit a_i:
      ``q̇ dt + q̇²/(2a) ≤ room`` ⇔ ``q̇ ≤ a(√(dt² + 2 room/a) − dt)`` toward each limit (room ≥ 0),
      ``room/dt`` beyond it or without an acceleration limit; a joint already outside its range
      admits only motion back inside (the box is then *repaired*);
    * acceleration (``use_a``): ``|q̇_i − q̇_prev,i| ≤ a_i dt``; where that interval misses the
      box, acceleration gives way (nearest admissible value; repaired).

    ``qdot_prev`` may be empty (at rest). Returns False when the box was repaired. A finite bound
    beyond :data:`BOX_CAP` is clamped to ±BOX_CAP (inside it: the box only shrinks, lo ≤ hi kept).
    """
    n = q.shape[0]
    consistent = True
    # dt > 0 is validated by every caller; the floor keeps the room/dt bounds ±inf or finite, never
    # 0/0 (a room of 0 over dt = 0: no motion, bound 0)
    dt = max(dt, _DT_FLOOR)
    for i in range(n):
        lo_i = -np.inf
        hi_i = np.inf
        if use_v:
            lo_i = -velocity[i]
            hi_i = velocity[i]
        a = acceleration[i] if use_a else np.inf
        if use_p:
            room_hi = upper[i] - q[i]
            room_lo = q[i] - lower[i]
            if use_a and math.isfinite(a) and a > 0.0:  # a ≤ 0 is no limit (the envelope stores those as inf)
                ph = a * (math.sqrt(dt * dt + 2.0 * room_hi / a) - dt) if room_hi >= 0.0 else room_hi / dt
                pl = -a * (math.sqrt(dt * dt + 2.0 * room_lo / a) - dt) if room_lo >= 0.0 else -room_lo / dt
            else:
                ph = room_hi / dt
                pl = -room_lo / dt
            if pl > 0.0 or ph < 0.0:
                consistent = False  # outside the range: only motion back inside is admitted
                pl = min(pl, 0.0)
                ph = max(ph, 0.0)
            lo_i = max(lo_i, pl)
            hi_i = min(hi_i, ph)
        if use_a:
            p = qdot_prev[i] if qdot_prev.shape[0] else 0.0
            a_lo = p - a * dt
            a_hi = p + a * dt
            if a_hi < lo_i or a_lo > hi_i:
                consistent = False  # acceleration gives way to speed and position
                near = lo_i if a_hi < lo_i else hi_i
                lo_i = near
                hi_i = near
            else:
                lo_i = max(lo_i, a_lo)
                hi_i = min(hi_i, a_hi)
        if math.isfinite(lo_i):
            lo_i = min(max(lo_i, -BOX_CAP), BOX_CAP)
        if math.isfinite(hi_i):
            hi_i = max(min(hi_i, BOX_CAP), -BOX_CAP)
        lo[i] = lo_i
        hi[i] = hi_i
    return consistent


