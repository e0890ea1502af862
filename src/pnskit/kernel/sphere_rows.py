"""The braking-aware safety sphere's radial rows for one step (:mod:`pnskit.avoidance.sphere`).

One compiled pass over the families a distance query returned: per family within d_safe, the
bound on its radial speed d_Sᵀq̇ [rad/s] — outside d_circ the braking bound (a safety row) and, where
it is stricter, the paper's profile (eq. 11; a soft row, below the task); inside it the soft outward
push, and no deeper (a safety row) from f·d_circ on. The sphere's module doc states the rows and the
invariance argument.
"""

from __future__ import annotations

import math

from numba import njit

#: ``kind`` of a row of :func:`sphere_rows_into`: the braking bound and the ratchet (safety rows), the outward
#: push inside d_circ (soft), the paper's profile where it is stricter than the braking bound (soft).
ROW_SAFETY = 0
ROW_SOFT = 1
ROW_PROFILE = 2


@njit(cache=True)
def braking_speed(room, a, dt):
    """``v_brake(h; a) = a (√(dt² + 2h/a) − dt)`` [rad/s] for room h ≥ 0 [rad] and deceleration a
    [rad/s²], the command held for dt [s] (dt < 0: the continuous ``√(2ah)``); evaluated as
    ``2h / (√(dt² + 2h/a) + dt)``, so that ``v_brake(h)·dt < h`` in floating point too."""
    if room <= 0.0 or not a > 0.0:  # no room, or no deceleration (a = 0, e.g. an underflowed κd/reach): stop
        return 0.0
    if not math.isfinite(a):
        return math.inf
    den = math.sqrt(dt * dt + 2.0 * room / a) + dt
    if dt < 0.0 or not den > 0.0:  # continuous, or dt = 0 with 2h/a underflowed to 0
        return math.sqrt(2.0 * a * room)
    return 2.0 * room / den


@njit(cache=True)
def _paper_bound(d, v, d_safe, d_circ, smooth):
    """b(d, v) of eq. (11) for d ≥ d_circ and an approach v > 0 (the sphere's ``target``)."""
    x = (d - d_circ) / (d_safe - d_circ)  # d_safe > d_circ (the sphere checks it; the caller has d_circ ≤ d < d_safe)
    x = 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)
    s = x * (2.0 - x)
    if smooth == 0.0 or v >= smooth:
        h = v
    else:
        y = v / smooth
        h = v * y * (2.0 - y)
    return v - (1.0 - s) * h


@njit(cache=True)
def sphere_rows_into(d, off, qdot, inv_acc, on_map, d_safe, d_circ, floor, k_out, kappa, smooth, dt, A_out, b_out,
                     kind_out, family_out):
    """The radial rows for the families ``d`` (k,) [rad] with offsets ``off`` (k, n) = q_sing − q,
    at the unconstrained command ``qdot`` (n,); ``inv_acc`` (n,) = 1/a (0 for unbounded joints);
    families with d ≤ ``on_map`` (q on them: d_S undefined) have no row.

    Writes rows ``d_Sᵀq̇ ≤ b`` (A_out[r] = d_S, b_out[r] = b, kind_out[r] = :data:`ROW_SAFETY`,
    :data:`ROW_SOFT` or :data:`ROW_PROFILE`, family_out[r] the family's index into ``d``); returns the number
    of rows (at most two a family: the braking row and the profile's, or the push and the ratchet).
    The outputs need room for 2k rows."""
    k, n = off.shape
    r = 0
    for i in range(k):
        di = d[i]
        # on the map (no direction: d_S = off/d needs d > 0, also for on_map < 0) or outside the zone
        if not (di > on_map and di > 0.0 and di < d_safe):
            continue
        if di < d_circ:
            r = _row(off, i, di, -k_out * (d_circ - di), ROW_SOFT, r, A_out, b_out, kind_out, family_out)
            if di >= floor * d_circ:  # the ratchet: no deeper
                r = _row(off, i, di, 0.0, ROW_SAFETY, r, A_out, b_out, kind_out, family_out)
            continue
        reach = 0.0
        radial = 0.0
        for j in range(n):
            x = abs(off[i, j]) * inv_acc[j]
            if x > reach:
                reach = x
            radial += off[i, j] * qdot[j]
        a_r = math.inf if reach == 0.0 else kappa * di / reach  # κ / max_j |d_S,j|/a_j (a_r = 0: braking_speed 0)
        b = braking_speed(di - d_circ, a_r, dt)
        if math.isfinite(b):  # the invariant: a safety row
            r = _row(off, i, di, b, ROW_SAFETY, r, A_out, b_out, kind_out, family_out)
        v = radial / di
        if v > 0.0:
            p = _paper_bound(di, v, d_safe, d_circ, smooth)
            if p < b:  # the paper's slow-down, where stricter: a soft row, below the task (eq. 7's budget)
                r = _row(off, i, di, p, ROW_PROFILE, r, A_out, b_out, kind_out, family_out)
    return r


@njit(cache=True, inline="always")
def _row(off, i, di, b, kind, r, A_out, b_out, kind_out, family_out):
    """Row ``r``: ``d_Sᵀq̇ ≤ b`` with d_S = off[i]/d_i (d_i > 0), of ``kind`` for family i; returns r + 1."""
    for j in range(off.shape[1]):
        A_out[r, j] = off[i, j] / di
    b_out[r] = b
    kind_out[r] = kind
    family_out[r] = i
    return r + 1


@njit(cache=True)
def sphere_step_into(d, off, qdot, inv_acc, on_map, d_safe, d_circ, floor, k_out, kappa, smooth, dt, cap_target,
                     cap_a, escape, n_map, A_out, b_out, kind_out, family_out, cap_out):
    """:func:`sphere_rows_into` and the speed cap of the same step in one call: ``cap_out[0]`` =
    ``c(d_min) = max(v_esc, v_brake(d_min − d_f; a_c)) / √n`` [rad/s] on each of the map's ``n_map``
    joints (the sphere's ``joint_cap`` at the nearest family's d; NaN with ``n_map = 0``: no cap).
    ``cap_target`` d_f [rad], ``cap_a`` a_c [rad/s²], ``escape`` v_esc [rad/s]. d_min is numpy's
    minimum of ``d`` (NaN if one is NaN); k ≥ 1. Returns the number of radial rows."""
    r = sphere_rows_into(d, off, qdot, inv_acc, on_map, d_safe, d_circ, floor, k_out, kappa, smooth, dt, A_out,
                         b_out, kind_out, family_out)
    if n_map <= 0:
        cap_out[0] = math.nan
        return r
    d_min = d[0]
    for i in range(1, d.shape[0]):
        if math.isnan(d_min):
            break
        if math.isnan(d[i]) or d[i] < d_min:
            d_min = d[i]
    brake = braking_speed(d_min - cap_target, cap_a, dt)
    cap_out[0] = (brake if brake > escape else escape) / math.sqrt(n_map)  # n_map ≥ 1: no division by zero
    return r
