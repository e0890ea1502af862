"""The forward and backward passes of a path-speed estimate under acceleration bounds (explicit Euler in s)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def speed_passes_into(mvc, half, beta, ds, x):
    """x = ṡ² at the K grid points of a path (:func:`pnskit.plan.timing.estimate_duration`), in place:
    from rest, ``x[k+1] = min(mvc[k+1], max(0, x[k] + 2 Δs_k minᵢ(half[k, i] + beta[k, i] x[k])))``; then
    to rest, ``x[-1] = 0`` and ``x[k] = min(x[k], max(0, x[k+1] − 2 Δs_k maxᵢ(beta[k+1, i] x[k+1] −
    half[k+1, i])))`` — the same operations in the same order as the numpy expressions they replace.
    ``mvc`` (K,) the maximum velocity curve, ``half``, ``beta`` (K, n), ``ds`` (K − 1,), ``x`` (K,)."""
    K = x.shape[0]
    n = half.shape[1]
    x[0] = 0.0
    for k in range(K - 1):
        u = np.inf
        for i in range(n):
            w = half[k, i] + beta[k, i] * x[k]
            if w < u:
                u = w
        y = x[k] + 2.0 * ds[k] * u
        y = y if y > 0.0 else 0.0
        x[k + 1] = y if y < mvc[k + 1] else mvc[k + 1]
    x[K - 1] = 0.0
    for k in range(K - 2, -1, -1):
        u = -np.inf
        for i in range(n):
            w = beta[k + 1, i] * x[k + 1] - half[k + 1, i]
            if w > u:
                u = w
        y = x[k + 1] - 2.0 * ds[k] * u
        y = y if y > 0.0 else 0.0
        x[k] = y if y < x[k] else x[k]


@njit(cache=True)
def velocity_curve_into(p, c, v, a, mvc, half, beta):
    """The maximum velocity curve of :func:`pnskit.plan.timing.estimate_duration` from q' = ``p`` and
    q'' = ``c`` (K, n) at its grid points and the limits ``v``, ``a`` (n,) — with |pᵢ| floored at 1e-12,
    βᵢ = −cᵢ/pᵢ, hᵢ = aᵢ/|pᵢ| (into ``beta``, ``half``), ``mvc[k]`` = min(minᵢ (vᵢ/|pᵢ|)², min over the
    pairs with βᵢ − βⱼ > 0 of (hᵢ + hⱼ)/(βᵢ − βⱼ)) — the same operations as the numpy expressions they
    replace (a minimum is exact in any order). Finite inputs (the caller checks); the floor keeps every
    division finite."""
    K = p.shape[0]
    n = p.shape[1]
    ap = np.empty(n)
    for k in range(K):
        best = np.inf
        for i in range(n):
            x = abs(p[k, i])
            x = x if x > 1e-12 else 1e-12
            ap[i] = x
            beta[k, i] = -c[k, i] / (-x if p[k, i] < 0 else x)
            half[k, i] = a[i] / x
            q = v[i] / x
            q = q * q
            if q < best:
                best = q
        for i in range(n):
            for j in range(n):
                den = beta[k, i] - beta[k, j]
                if den > 0:
                    w = (half[k, i] + half[k, j]) / den
                    if w < best:
                        best = w
        mvc[k] = best


#: toppra's numerical constants (``toppra.constants``): the forward step's shrink of x, its tolerance on
#: the start's controllability, and the retries of a forward step that rounding made infeasible.
_TINY = 1e-8
_SMALL = 1e-5
_MAX_TRIES = 10


@njit(cache=True, inline="always")
def _stage_rows(p, c, amax, deltas, K, i, alpha, beta, gamma):
    """The rows ``α u + β x ≤ γ`` of stage ``i`` (u = s̈, x = ṡ²): |q'ᵢ u + q''ᵢ x| ≤ a collocated at sᵢ,
    the same at sᵢ₊₁ with x → x + 2Δᵢ u (toppra's interpolation scheme), and x + 2Δᵢ u ∈ K[i + 1];
    returns the row count."""
    n = p.shape[1]
    d = deltas[i]
    r = 0
    for j in range(n):
        alpha[r] = p[i, j]
        beta[r] = c[i, j]
        gamma[r] = amax[j]
        alpha[r + 1] = -p[i, j]
        beta[r + 1] = -c[i, j]
        gamma[r + 1] = amax[j]
        a1 = p[i + 1, j] + 2.0 * d * c[i + 1, j]
        alpha[r + 2] = a1
        beta[r + 2] = c[i + 1, j]
        gamma[r + 2] = amax[j]
        alpha[r + 3] = -a1
        beta[r + 3] = -c[i + 1, j]
        gamma[r + 3] = amax[j]
        r += 4
    alpha[r] = 2.0 * d
    beta[r] = 1.0
    gamma[r] = K[i + 1, 1]
    alpha[r + 1] = -2.0 * d
    beta[r + 1] = -1.0
    gamma[r + 1] = -K[i + 1, 0]
    return r + 2


@njit(cache=True)
def _projection(alpha, beta, gamma, rows, lo, hi):
    """``(lo, hi, ok)``: the x-interval of {(u, x) : α u + β x ≤ γ for the ``rows`` rows} within
    [lo, hi], by Fourier–Motzkin: a row with α = 0 bounds x itself, and each pair of rows bounding u
    from both sides (α_p > 0 > α_q) gives (α_p β_q − α_q β_p) x ≤ α_p γ_q − α_q γ_p. ``ok`` False where
    it is empty (the divisions are by nonzero β, C only)."""
    for a in range(rows):
        if alpha[a] == 0.0:
            if beta[a] > 0.0:
                hi = min(hi, gamma[a] / beta[a])
            elif beta[a] < 0.0:
                lo = max(lo, gamma[a] / beta[a])
            elif gamma[a] < 0.0:
                return lo, hi, False
            continue
        if alpha[a] < 0.0:
            continue
        for b in range(rows):
            if not alpha[b] < 0.0:
                continue
            C = alpha[a] * beta[b] - alpha[b] * beta[a]
            R = alpha[a] * gamma[b] - alpha[b] * gamma[a]
            if C > 0.0:
                hi = min(hi, R / C)
            elif C < 0.0:
                lo = max(lo, R / C)
            elif R < 0.0:
                return lo, hi, False
    return lo, hi, lo <= hi  # also False for NaN


@njit(cache=True)
def _largest_step(alpha, beta, gamma, rows, x):
    """``(u, ok)``: the largest u with α u + β x ≤ γ for every row at this x; ``ok`` False where no u is
    feasible (rounding)."""
    u_hi = np.inf
    u_lo = -np.inf
    ok = True
    for a in range(rows):
        w = gamma[a] - beta[a] * x
        if alpha[a] > 0.0:
            u_hi = min(u_hi, w / alpha[a])
        elif alpha[a] < 0.0:
            u_lo = max(u_lo, w / alpha[a])
        elif w < 0.0:
            ok = False
    return u_hi, ok and u_lo <= u_hi


@njit(cache=True)
def reachability_into(p, c, amax, xmax, deltas, K, x):
    """TOPP-RA (Pham & Pham 2018) from rest to rest on a grid s₀ … s_N, as ``toppra.algorithm.TOPPRA``
    with its joint speed and acceleration constraints (the acceleration one in the interpolation scheme)
    computes it, in one compiled call. ``p``, ``c`` (N + 1, n): q'(sᵢ), q''(sᵢ); ``amax`` (n,) > 0;
    ``xmax`` (N + 1,) the speed bound on x = ṡ² (minⱼ (vⱼ/|q'ⱼ|)²; ``inf`` for none); ``deltas`` (N,) > 0.

    Backward: K[N] = [0, 0] and K[i] = {x ∈ [0, xmax_i] : ∃u, every row of stage i holds}
    (``_stage_rows``), the projection on x of a polygon in (u, x), exact (``_projection``).
    Forward: x₀ = 0, u = the largest s̈ the rows allow at xᵢ, xᵢ₊₁ = xᵢ + 2Δᵢ u shrunk by toppra's
    max(y − 10⁻⁸, 0.9999 y) and clipped into K[i + 1] (an infeasible step, rounding: xᵢ lowered by 0.1 %,
    at most 10 times, as toppra does). Fills ``K`` (N + 1, 2) and ``x`` (N + 1,); returns 0, or 1 (a
    stage's set is empty or excludes rest at s₀: not controllable), 2 (a forward step failed)."""
    N = deltas.shape[0]
    m = 4 * p.shape[1] + 2
    alpha = np.empty(m)
    beta = np.empty(m)
    gamma = np.empty(m)
    K[N, 0] = 0.0
    K[N, 1] = 0.0
    for i in range(N - 1, -1, -1):
        rows = _stage_rows(p, c, amax, deltas, K, i, alpha, beta, gamma)
        lo, hi, ok = _projection(alpha, beta, gamma, rows, 0.0, xmax[i])
        if not ok:
            return 1
        K[i, 0] = lo
        K[i, 1] = hi
    if K[0, 0] > _SMALL:
        return 1
    x[0] = 0.0
    i = 0
    tries = 0
    while i < N:
        rows = _stage_rows(p, c, amax, deltas, K, i, alpha, beta, gamma)
        u, ok = _largest_step(alpha, beta, gamma, rows, x[i])
        if not ok:  # rounding: toppra's remedy, a slightly lower x
            if tries >= _MAX_TRIES:
                return 2
            x[i] = max(x[i] - _TINY, 0.999 * x[i])
            tries += 1
            continue
        tries = 0
        y = x[i] + 2.0 * deltas[i] * u
        y = max(y - _TINY, 0.9999 * y)
        x[i + 1] = min(K[i + 1, 1], max(K[i + 1, 0], y))
        i += 1
    return 0
