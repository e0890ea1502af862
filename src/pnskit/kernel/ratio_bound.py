"""The smallest σ_min/σ_max over many Jacobians with few SVDs: a sharp sufficient test of a floor.

For a wide J (k × m, k ≤ m) and G = J Jᵀ (k × k, symmetric positive semi-definite, eigenvalues
λ₁ ≥ … ≥ λ_k = σ_min² ≥ 0), every p ≥ 0 gives an upper bound on λ_max = σ_max²:

    U_p = (tr G^(2^p))^(1/2^p) = (Σᵢ λᵢ^(2^p))^(1/2^p),   λ_max ≤ U_p ≤ k^(1/2^p) λ_max

(U₀ = tr G, U₁ = ‖G‖_F: the test of :func:`~pnskit.kernel.sphere_collision._well_conditioned`). If the
Cholesky factorisation of G − b² U_p I succeeds, λ_min(G) > b² U_p ≥ b² λ_max, i.e. σ_min/σ_max > b.
:func:`ratio_at_least` uses p = :data:`SQUARINGS` + 1 (U to within 6^(1/16) = 1.12 × λ_max on a 6-row J:
σ_min/σ_max within 1.06 × b of the floor can be left undecided, where the Frobenius test leaves up to
1.57 ×), computed on H = G / tr G (entries in [−1, 1], tr H^(2^p) ≥ k^(1 − 2^p): no overflow nor
underflow) and raised by 1e-12 relative for its rounding.

:func:`min_ratio_kinematics` — the minimum over a planned trajectory's samples of σ_min/σ_max of the task
Jacobian (the SVD's value) with the task frame's Jacobian, position and rotation at every sample: on MBM
Panda trajectories the Frobenius test left 50–1,500 of 1,500–2,500 samples to the SVD (5.7 µs each), this
one about half as many.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .chain import fk_core, sincos_into
from .linalg import singular_values_into

__all__ = ["ratio_at_least", "min_ratio_kinematics", "SQUARINGS"]

#: Squarings of H = G / tr G before the trace: U = tr G · (tr H^(2^(SQUARINGS + 1)))^(1/2^(SQUARINGS + 1)).
SQUARINGS = 3


@njit(cache=True, inline="always")
def _square_into(A, B):
    """B = A A for a symmetric A (k × k)."""
    k = A.shape[0]
    for i in range(k):
        for j in range(i + 1):
            acc = 0.0
            for t in range(k):
                acc += A[i, t] * A[t, j]
            B[i, j] = acc
            B[j, i] = acc


@njit(cache=True, inline="always")
def _cholesky_shifted(G, shift, L):
    """Whether the Cholesky factorisation of G − shift·I (k × k) succeeds (into ``L``'s lower triangle)."""
    k = G.shape[0]
    for j in range(k):
        d = G[j, j] - shift
        for t in range(j):
            d -= L[j, t] * L[j, t]
        if not d > 0.0:  # also False for NaN
            return False
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, k):
            acc = G[i, j]
            for t in range(j):
                acc -= L[i, t] * L[j, t]
            L[i, j] = acc / d
    return True


@njit(cache=True)
def _ratio_at_least(J, floor, G, H, W):
    """True only if σ_min(J)/σ_max(J) > ``floor`` (module doc); False: undecided (also for m < k, a zero
    or non-finite J). The Frobenius bound U₁ first (one Cholesky: most rows of a trajectory pass it), the
    sharp one where it fails. ``G``, ``H``, ``W``: (k, k) scratch."""
    k = J.shape[0]
    m = J.shape[1]
    if m < k:
        return False
    tr = 0.0
    fro2 = 0.0
    for i in range(k):
        for j in range(i + 1):
            acc = 0.0
            for t in range(m):
                acc += J[i, t] * J[j, t]
            G[i, j] = acc
            G[j, i] = acc
            fro2 += acc * acc if i == j else 2.0 * acc * acc
        tr += G[i, i]
    if not (tr > 0.0 and tr < math.inf):  # a zero J or NaN / inf: the SVD decides
        return False
    if _cholesky_shifted(G, floor * floor * math.sqrt(fro2), W):
        return True
    for i in range(k):
        for j in range(k):
            H[i, j] = G[i, j] / tr
    for _ in range(SQUARINGS):
        _square_into(H, W)
        for i in range(k):
            for j in range(k):
                H[i, j] = W[i, j]
    s = 0.0  # tr H^(2^(SQUARINGS + 1)) = ‖H^(2^SQUARINGS)‖_F² (H symmetric)
    for i in range(k):
        for j in range(k):
            s += H[i, j] * H[i, j]
    upper = tr * s ** (1.0 / 2.0 ** (SQUARINGS + 1)) * (1.0 + 1e-12)  # ≥ λ_max (s ≥ k^(1 − 2^p) > 0)
    return _cholesky_shifted(G, floor * floor * upper, W)


@njit(cache=True)
def ratio_at_least(J, floor):
    """:func:`_ratio_at_least` callable from Python (tests, warmup): True only if σ_min/σ_max of ``J``
    (k × m, k ≤ m) exceeds ``floor``."""
    k = J.shape[0]
    return _ratio_at_least(J, floor, np.empty((k, k)), np.empty((k, k)), np.empty((k, k)))


@njit(cache=True)
def min_ratio_kinematics(Q, jchain, stride, J, P, R):
    """min over the rows of ``Q`` (N, m) of σ_min/σ_max of the Jacobian of ``jchain`` — the SVD at every
    ``stride``-th row gives a bound b, a row that passes :func:`_ratio_at_least` at b cannot be the minimum,
    the others get their SVD (and lower b): the minimum of every row's SVD ratio — and, from the same
    forward kinematics (one per row), the task frame's Jacobian ``J`` (N, 6, m), position ``P`` (N, 3) [m]
    and rotation ``R`` (N, 3, 3) at every row. (As :func:`~pnskit.kernel.sphere_collision.min_ratio_kinematics`,
    with the sharper test.)"""
    N = Q.shape[0]
    m = Q.shape[1]
    k = 6 if m >= 6 else m
    sv = np.empty(k)
    G = np.empty((6, 6))
    H = np.empty((6, 6))
    W = np.empty((6, 6))
    S = np.empty_like(Q)  # every row's sines and cosines at once (as jacobians_batch: the same values)
    Cq = np.empty_like(Q)
    sincos_into(Q.reshape(-1), S.reshape(-1), Cq.reshape(-1))
    best = np.inf
    last = k - 1
    step = max(stride, 1)
    for n in range(0, N, step):
        fk_core(Q[n], Cq[n], S[n], jchain, J[n], P[n], R[n])
        singular_values_into(J[n], sv)
        r = sv[last] / max(sv[0], 1e-300)
        if r < best:
            best = r
    decided = best > 0.0  # else 0 (nothing is lower) or NaN: the kinematics only
    for n in range(N):
        if n % step == 0:
            continue
        fk_core(Q[n], Cq[n], S[n], jchain, J[n], P[n], R[n])
        if not decided or _ratio_at_least(J[n], best, G, H, W):
            continue
        singular_values_into(J[n], sv)
        r = sv[last] / max(sv[0], 1e-300)
        if r < best:
            best = r
    return best
