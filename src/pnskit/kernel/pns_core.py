"""Detection and handling (paper eqs. 12–13) and the PNS core: q̇_p, N and the optimum of criterion (6)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .linalg import cholesky_solve_into, svd_into


@njit(cache=True)
def critical_sigma(s, epsilon, sigma_floor):
    """Eq. (12): ``σ_crit = max(ε σ_max, sigma_floor)`` for descending ``s`` (σ_max = s[0];
    ``sigma_floor`` for an empty ``s``). Units of σ."""
    sc = epsilon * s[0] if s.shape[0] > 0 else 0.0
    return sc if sc >= sigma_floor else sigma_floor


@njit(cache=True)
def _modify_into(s, sc, smod, mask):
    """Eq. (13) into ``smod``/``mask``: σ_a < 2σ_crit → σ_a²/(4σ_crit) + σ_crit (never below σ_a)."""
    two = 2.0 * sc
    q4 = 4.0 * sc
    for a in range(s.shape[0]):
        sa = s[a]
        if sa < two:  # then sc > 0 (σ ≥ 0), so q4 > 0
            mask[a] = True
            # ≥ σ_a exactly ((σ_a − 2σ_crit)²/(4σ_crit) ≥ 0), also where σ_a² underflows (σ_a ~ 1e-308)
            smod[a] = max(sa * sa / q4 + sc, sa)
        else:
            mask[a] = False
            smod[a] = sa


@njit(cache=True)
def modify_singular_values(s, sc):
    """Eq. (13) for singular values ``s`` (p,) and ``σ_crit = sc``: ``(smod (p,), mask (p,) bool)``.

    ``mask[a] = σ_a < 2σ_crit`` (the detection test of eq. 12); there
    ``σ_mod,a = σ_a²/(4σ_crit) + σ_crit`` (≥ σ_crit; value 2σ_crit and slope 1 at
    σ_a = 2σ_crit, so value and slope are continuous), elsewhere ``σ_mod,a = σ_a``.
    """
    p = s.shape[0]
    smod = np.empty(p)
    mask = np.empty(p, np.bool_)
    _modify_into(s, sc, smod, mask)
    return smod, mask


@njit(cache=True)
def _handle_into(s, epsilon, sigma_floor, smod, mask):
    """Eqs. (12)–(13) into ``smod``/``mask``; returns σ_crit."""
    sc = critical_sigma(s, epsilon, sigma_floor)
    _modify_into(s, sc, smod, mask)
    return sc


@njit(cache=True)
def handle_singular_values(s, epsilon, sigma_floor):
    """Detection (eq. 12) and handling (eq. 13) of descending singular values ``s`` (p,):
    ``(smod (p,), mask (p,) bool, sigma_crit)`` (:func:`critical_sigma`,
    :func:`modify_singular_values`)."""
    p = s.shape[0]
    smod = np.empty(p)
    mask = np.empty(p, np.bool_)
    sc = _handle_into(s, epsilon, sigma_floor, smod, mask)
    return smod, mask, sc


# ------------------------------------------------------------------- PNS core
@njit(cache=True)
def _cholesky_solve(H, rhs, x):
    """Solve ``H x = rhs`` for SPD ``H`` (k × k) by Cholesky into ``x``. H = NᵀB²N with B > 0
    and orthonormal N is SPD; a non-positive pivot (not possible on validated input) is
    replaced by 1e-300 rather than raising."""
    k = H.shape[0]
    L = np.zeros((k, k))
    for j in range(k):
        d = H[j, j]
        for c_ in range(j):
            d -= L[j, c_] * L[j, c_]
        if not d > 0.0:
            d = 1e-300
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, k):
            v = H[i, j]
            for c_ in range(j):
                v -= L[i, c_] * L[j, c_]
            L[i, j] = v / d
    cholesky_solve_into(L, rhs, x)


@njit(cache=True)
def _null_space_optimum(V, p, qp, zr, weights, unit, t, H, g):
    """Criterion (6) in null-space coordinates t (N = V[:, p:]): ``H``, ``g`` of
    ``½ tᵀHt + gᵀt`` and its minimiser ``t`` (formulas in :func:`pns_core`)."""
    k = V.shape[0] - p
    for i in range(k):
        t[i] = 0.0
        for j in range(k):
            H[i, j] = 0.0
    if unit:
        _unit_optimum(V, p, qp, zr, t, H, g)
    else:
        _weighted_optimum(V, p, qp, zr, weights, H, g)
        if k > 0:
            _cholesky_solve(H, -g, t)  # t* = −H⁻¹ g


@njit(cache=True)
def _unit_optimum(V, p, qp, zr, t, H, g):
    """B = I: H = I, and t* = Nᵀ z_r (g = −t*), or without z_r g = Nᵀ q̇_p (0 up to rounding), t* = 0."""
    m = V.shape[0]
    has_zr = zr.shape[0] > 0
    for i in range(m - p):
        H[i, i] = 1.0
        acc = 0.0
        if has_zr:
            for r in range(m):
                acc += V[r, p + i] * zr[r]
            t[i] = acc  # t* = Nᵀ z_r
            g[i] = -acc
        else:
            for r in range(m):
                acc += V[r, p + i] * qp[r]
            g[i] = acc  # Nᵀ q̇_p (0 up to rounding); t* = 0


@njit(cache=True)
def _weighted_optimum(V, p, qp, zr, weights, H, g):
    """B = diag(weights): g = NᵀB²q̇_p − NᵀB z_r and H = NᵀB²N (symmetric)."""
    m = V.shape[0]
    has_zr = zr.shape[0] > 0
    for i in range(m - p):
        acc = 0.0
        for r in range(m):
            w = weights[r]
            acc += V[r, p + i] * (w * w * qp[r] - (w * zr[r] if has_zr else 0.0))
        g[i] = acc  # NᵀB²q̇_p − NᵀB z_r
        for j in range(i, m - p):
            acc = 0.0
            for r in range(m):
                w = weights[r]
                acc += V[r, p + i] * w * w * V[r, p + j]
            H[i, j] = acc  # NᵀB²N
            H[j, i] = acc


@njit(cache=True)
def pns_into(J, xdot, epsilon, sigma_floor, zr, weights, unit, U, s, V, smod, mask, ux, qp, t, qu, H, g):
    """:func:`pns_core` into preallocated arrays (shapes as its returns; ``mask`` bool);
    returns σ_crit. Callable from compiled code."""
    n, m = J.shape
    p = min(n, m)
    k = m - p
    svd_into(J, True, U, s, V)
    sc = _handle_into(s, epsilon, sigma_floor, smod, mask)
    for a in range(p):
        acc = 0.0
        for r in range(n):
            acc += U[r, a] * xdot[r]
        ux[a] = acc
    for r in range(m):
        qp[r] = 0.0
    for a in range(p):
        # σ_mod ≥ σ_crit ≥ sigma_floor > 0 (eq. 13); only J = 0 with a zero floor gives σ_mod = 0, a
        # direction J does not have: no component, as in the pseudo-inverse
        f = ux[a] / smod[a] if smod[a] > 0.0 else 0.0
        for r in range(m):
            qp[r] += V[r, a] * f
    _null_space_optimum(V, p, qp, zr, weights, unit, t, H, g)
    for r in range(m):
        qu[r] = qp[r]
    for i in range(k):
        ti = t[i]
        for r in range(m):
            qu[r] += V[r, p + i] * ti
    return sc


def pns_core(J, xdot, epsilon, sigma_floor, zr, weights, unit):
    """One PNS step given the Jacobian (paper eqs. 5–6, 12–13; :mod:`pnskit.pns.solver`).

    Args:
        J: (n, m) task Jacobian (n = 6 task rows: [v (m/s); ω (rad/s)] per joint unit).
        xdot: (n,) commanded twist ẋ.
        epsilon: ε of eq. (12).
        sigma_floor: lower bound of σ_crit (:data:`SIGMA_FLOOR`).
        zr: (m,) motion preference z_r of criterion (6), or an empty array for none.
        weights: (m,) diagonal of B (> 0); read only when ``unit`` is False.
        unit: True when B = I.

    With ``J = U Σ Vᵀ`` (:func:`small_svd`), ``p = min(n, m)``, ``k = m − p``:

    * ``σ_crit = max(ε σ_max, sigma_floor)`` (eq. 12), ``σ_mod`` and ``mask`` by eq. (13);
    * ``ux = U[:, :p]ᵀ ẋ``; ``q̇_p = V_p Σ_mod⁻¹ ux`` (the handled particular solution);
    * ``N = V[:, p:]`` (orthonormal, ``J_mod N = 0``);
    * criterion (6), ``min ½‖B q̇ − z_r‖²`` over ``q̇ = q̇_p + N t``, written as
      ``min ½ tᵀHt + gᵀt``: for B = I, ``H = I`` and ``t* = Nᵀ z_r`` with ``g = −t*``
      (Nᵀq̇_p = 0 by orthogonality), or without z_r ``t* = 0`` and ``g = Nᵀq̇_p``;
      otherwise ``H = NᵀB²N``, ``g = NᵀB²q̇_p − NᵀB z_r`` and ``t* = −H⁻¹g``, i.e.
      ``(NᵀB²N) t* = NᵀB(z_r − B q̇_p)`` (Cholesky);
    * ``q̇_unc = q̇_p + N t*``.

    Returns:
        ``(U, s, V, smod, mask, sc, ux, qdot_p, t, qdot_unc, H, g)``: U (n, n), s (p,),
        V (m, m) (**not** transposed; N = V[:, p:]), smod (p,), mask (p,) bool, sc float,
        ux (p,), qdot_p (m,), t (k,), qdot_unc (m,), H (k, k), g (k,). Units: q̇ in rad/s
        (m/s for prismatic joints), σ in those of J.

    A Python function (it allocates the outputs and calls the compiled :func:`pns_into`);
    a hot loop should use :func:`chain_step_into` (one compiled call, one buffer) instead.
    """
    n, m = J.shape
    p = min(n, m)
    k = m - p
    U = np.empty((n, n))
    s = np.empty(p)
    V = np.empty((m, m))
    smod = np.empty(p)
    mask = np.empty(p, np.bool_)
    ux = np.empty(p)
    qp = np.empty(m)
    t = np.empty(k)
    qu = np.empty(m)
    H = np.empty((k, k))
    g = np.empty(k)
    sc = pns_into(J, xdot, epsilon, sigma_floor, zr, weights, unit, U, s, V, smod, mask, ux, qp, t, qu, H, g)
    return U, s, V, smod, mask, sc, ux, qp, t, qu, H, g


