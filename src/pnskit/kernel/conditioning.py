"""The conditioning ratio r = σ_min/σ_max of a chain's Jacobian, its gradient, and the guard's row.

:func:`sigma_ratio_gradient_into` computes J, its SVD, r and ∇r from q;
:func:`sigma_ratio_gradient_svd_into` the same from an SVD the step already has (no kinematics,
no SVD: two O(n) bilinear passes); :func:`guard_row_into` the conditioning guard's row of one
step (:mod:`pnskit.avoidance.guard` states the rows and why they hold the floor).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .chain import fk_into
from .jacobian_derivative import bilinear_dj_into, revolute_mask
from .linalg import svd_into
from .sphere_rows import braking_speed

#: ``kind`` returned by :func:`guard_row_into`.
GUARD_NONE = 0
GUARD_SAFETY = 1
GUARD_RATCHET_ESCAPE = 2
GUARD_ESCAPE = 3


@njit(cache=True)
def sigma_ratio_gradient_svd_into(J, U, s, V, revolute, grad):
    """r = σ_min/σ_max and ∇r into ``grad`` (n,) [1/rad] from the SVD ``J = U diag(s) Vᵀ`` of a
    chain's Jacobian J (6, n) (``U`` (6, 6), ``s`` (p,) descending, ``V`` (n, n), ``revolute`` (n,)
    bool); returns r.

    With p the index of σ_min and simple σ_min, σ_max, ∂σ/∂q_k = uᵀ(∂J/∂q_k)v for each singular
    triple, so

        ∂r/∂q_k = (u_minᵀ ∂_kJ v_min · σ_max − σ_min · u_maxᵀ ∂_kJ v_max) / σ_max²

    (the conditioning guard's formula, :mod:`pnskit.avoidance.guard`), with uᵀ∂_kJ v from J
    alone (:func:`.jacobian_derivative.bilinear_dj_into`). Where σ_min is a multiple singular
    value the gradient uses the pair the SVD returns (as the guard documents). σ_max = 0 (J = 0)
    gives r = 0 and ∇r = 0.
    """
    n = J.shape[1]
    p = s.shape[0] - 1
    smax = s[0]
    if not smax > 0.0:
        grad[:] = 0.0
        return 0.0
    smin = s[p]
    g_min = np.empty(n)
    g_max = np.empty(n)
    bilinear_dj_into(J, np.ascontiguousarray(U[:, p]), np.ascontiguousarray(V[:, p]), revolute, g_min)
    bilinear_dj_into(J, np.ascontiguousarray(U[:, 0]), np.ascontiguousarray(V[:, 0]), revolute, g_max)
    inv = 1.0 / smax  # smax > 0 here; smax * smax could underflow to 0 (smax < 1e-162)
    inv2 = inv * inv
    for k in range(n):
        grad[k] = (g_min[k] * smax - smin * g_max[k]) * inv2
    return smin / smax


@njit(cache=True)
def sigma_ratio_gradient_into(q, chain, grad):
    """r = σ_min(J)/σ_max(J) at ``q`` and ∇r into ``grad`` (n,) [1/rad]; returns r.

    J(q) of the chain and its SVD (:func:`.linalg.svd_into`), then
    :func:`sigma_ratio_gradient_svd_into`. J = 0 gives r = 0 and ∇r = 0.
    """
    n = q.shape[0]
    J = np.empty((6, n))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    fk_into(q, chain, J, pos, rot)
    U = np.empty((6, 6))
    s = np.empty(min(6, n))
    V = np.empty((n, n))
    svd_into(J, True, U, s, V)
    return sigma_ratio_gradient_svd_into(J, U, s, V, revolute_mask(chain, n), grad)


@njit(cache=True)
def guard_bound(r, norm, ghat, r_min, rate, dt, max_escape, kappa, inv_acc):
    """The guard's bound on ĝ·q̇ [rad/s] at ratio r with ‖∇r‖ = ``norm`` > 0 and ĝ = ∇r/‖∇r‖
    (:meth:`pnskit.avoidance.guard.ConditioningGuard.bound`): with h = (r − r_min)/‖∇r‖ [rad],
    ``−min(γh, v_brake(h; κ/max_i(|ĝ_i|/a_i)))`` for h > 0 (``kappa`` ≤ 0: no braking term),
    ``min(−γh, max_escape)`` for h ≤ 0; γ = min(rate, 1/(2dt)) (dt ≤ 0: no control period)."""
    room = (r - r_min) / norm
    g = min(rate, 0.5 / dt) if dt > 0.0 else rate  # dt ≤ 0: no control period (no 1/(2dt) cap, no 0 division)
    if room <= 0.0:
        return min(-g * room, max_escape)
    allowed = g * room
    if kappa > 0.0:
        m = 0.0
        for k in range(ghat.shape[0]):
            m = max(m, abs(ghat[k]) * inv_acc[k])
        if m > 0.0:
            allowed = min(allowed, braking_speed(room, kappa / m, dt))
    return -allowed


@njit(cache=True)
def box_reach(ghat, lo, hi):
    """``max −ĝ·q̇`` over the box ``lo ≤ q̇ ≤ hi`` [rad/s] (the fastest descent of r a command of
    the box can take; +inf if an unbounded joint moves along ĝ)."""
    v = 0.0
    for k in range(ghat.shape[0]):
        gk = ghat[k]
        if gk > 0.0:
            v -= gk * lo[k]
        elif gk < 0.0:
            v -= gk * hi[k]
    return v


@njit(cache=True)
def guard_row_into(J, U, s, V, revolute, lo, hi, has_box, in_zone, r_min, floor, rate, dt, max_escape, kappa, inv_acc,
                   row, bound):
    """The conditioning guard's row of one step from the step's SVD of J (:func:`sigma_ratio_gradient_svd_into`):
    ĝ into ``row`` (n,), its bound into ``bound[0]``, ``bound[1]`` = r; returns the kind.

    * r ≥ r_min: :data:`GUARD_SAFETY` (ĝ·q̇ ≥ :func:`guard_bound`) when q is in the zone
      (``in_zone``) or, with the step's envelope box (``has_box``), when some command of the box
      could violate it (:func:`box_reach`); else :data:`GUARD_NONE`: no command of this step can;
    * floor·r_min ≤ r < r_min: :data:`GUARD_RATCHET_ESCAPE` (the soft escape bound; no deeper
      as a safety row beside it);
    * below: :data:`GUARD_ESCAPE` (the soft escape alone);
    * ‖∇r‖ zero or not finite (a stationary point of r): :data:`GUARD_NONE`.
    """
    r = sigma_ratio_gradient_svd_into(J, U, s, V, revolute, row)
    bound[1] = r
    nrm = 0.0
    for k in range(row.shape[0]):
        nrm += row[k] * row[k]
    nrm = math.sqrt(nrm)
    if not (math.isfinite(nrm) and nrm >= 1e-12):
        return GUARD_NONE
    for k in range(row.shape[0]):
        row[k] /= nrm
    b = guard_bound(r, nrm, row, r_min, rate, dt, max_escape, kappa, inv_acc)
    bound[0] = b
    return guard_kind(r, b, row, lo, hi, has_box, in_zone, r_min, floor)


@njit(cache=True)
def guard_kind(r, b, ghat, lo, hi, has_box, in_zone, r_min, floor):
    """Which rows the guard emits at ratio r with bound b on ĝ·q̇ (:func:`guard_row_into`)."""
    if r >= r_min:
        if in_zone or (has_box and box_reach(ghat, lo, hi) > -b):
            return GUARD_SAFETY
        return GUARD_NONE
    return GUARD_RATCHET_ESCAPE if r >= floor * r_min else GUARD_ESCAPE
