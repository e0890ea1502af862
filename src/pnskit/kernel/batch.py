"""Batched Jacobians and singular values over many configurations (the mapper's σ_min), on numba threads."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._common import ACCURATE_BELOW, threads_ok
from .chain import fk_core, fk_into, jacobians_parallel, jacobians_serial, sincos_into
from .linalg import singular_values_into


@njit(cache=True)
def _tridiagonalise(A, v):
    """Symmetric A (k × k) → tridiagonal by Householder similarity transforms, in place:
    diagonal ``A[i, i]``, off-diagonal ``A[i + 1, i]`` (the rest is workspace). ``v`` (k,)."""
    k = A.shape[0]
    for j in range(k - 2):
        xn2 = 0.0
        for r in range(j + 2, k):
            xn2 += A[r, j] * A[r, j]
        if xn2 == 0.0:
            continue
        x0 = A[j + 1, j]
        alpha = -math.copysign(math.sqrt(x0 * x0 + xn2), x0)
        v[j + 1] = x0 - alpha
        for r in range(j + 2, k):
            v[r] = A[r, j]
        vv = v[j + 1] * v[j + 1] + xn2
        tau = 2.0 / vv
        # w = τ A v − (τ/2)(vᵀ τ A v) v on the trailing block; A ← A − v wᵀ − w vᵀ
        # (the new off-diagonal entry is alpha; w is kept in row j of A, no longer needed)
        pv = 0.0
        for r in range(j + 1, k):
            acc = 0.0
            for c in range(j + 1, k):
                acc += A[r, c] * v[c]
            A[j, r] = tau * acc
            pv += v[r] * A[j, r]
        kk = 0.5 * tau * pv
        for r in range(j + 1, k):
            A[j, r] -= kk * v[r]
        for r in range(j + 1, k):
            for c in range(j + 1, r + 1):
                A[r, c] -= v[r] * A[j, c] + A[j, r] * v[c]
                A[c, r] = A[r, c]
        A[j + 1, j] = alpha


@njit(cache=True)
def _laguerre_tridiagonal(A, max_steps, rtol):
    """Smallest root of p(x) = det(T − xI) for the tridiagonal T in A (diagonal A[i, i],
    off-diagonal A[i + 1, i]) by Laguerre's method from x = 0 (see ``_gram_lambda_min``):
    ``(x, converged)``."""
    k = A.shape[0]
    x = 0.0
    for _ in range(max_steps):
        p0 = 1.0
        d0 = 0.0
        s0 = 0.0
        p1 = A[0, 0] - x
        d1 = -1.0
        s1 = 0.0
        for i in range(1, k):
            e2 = A[i, i - 1] * A[i, i - 1]
            dx = A[i, i] - x
            p2 = dx * p1 - e2 * p0
            d2 = dx * d1 - p1 - e2 * d0
            s2 = dx * s1 - 2.0 * d1 - e2 * s0
            p0 = p1
            d0 = d1
            s0 = s1
            p1 = p2
            d1 = d2
            s1 = s2
        if not p1 > 0.0:
            return x, True
        g1 = -d1 / p1
        h = g1 * g1 - s1 / p1
        disc = (k - 1) * (k * h - g1 * g1)
        if disc < 0.0:
            disc = 0.0
        den = g1 + math.sqrt(disc)
        if not den > 0.0:
            return x, True
        step = k / den
        x0_ = x
        x += step
        if step <= rtol * x0_ or step <= 1e-300:
            return x, True
    return x, False


@njit(cache=True)
def _gram_lambda_min(G, A, v, max_steps, rtol):
    """λ_min of a symmetric positive semi-definite k×k matrix G (lower triangle read) by
    Laguerre's method on its characteristic polynomial, from x = 0.

    G/tr G is reduced to a tridiagonal T (diagonal d, off-diagonal e) by Householder
    similarity transforms (backward stable: T's eigenvalues are G's to O(ε‖G‖)). Then
    ``p(x) = det(T − xI) = ∏(λ_i − x)`` and its derivatives follow the three-term recurrence
    ``p_i = (d_i − x) p_{i−1} − e_{i−1}² p_{i−2}``; with ``g₁ = −p′/p = Σ 1/(λ_i − x)`` and
    ``h = g₁² − p″/p = Σ 1/(λ_i − x)²``, Laguerre's step ``x ← x + k/(g₁ + √((k−1)(k h − g₁²)))``
    increases x monotonically to λ_min without passing it (all roots real), cubically for a
    simple λ_min and exactly in one step for a k-fold one. Returns ``(λ_min, converged)``;
    p(x) ≤ 0 (x reached λ_min to rounding) counts as converged. ``A`` (k, k), ``v`` (k,):
    workspaces.
    """
    tr = _trace_tridiagonal(G, A, v)
    if not tr > 0.0:
        return 0.0, True
    x, ok = _laguerre_tridiagonal(A, max_steps, rtol)
    return x * tr, ok


@njit(cache=True)
def _trace_tridiagonal(G, A, v):
    """tr G, and where it is positive G/tr G reduced to its tridiagonal form in ``A``
    (:func:`_tridiagonalise`; G's lower triangle read, ``v`` (k,) scratch)."""
    k = G.shape[0]
    tr = 0.0
    for i in range(k):
        tr += G[i, i]
    if not tr > 0.0:
        return tr
    inv_tr = 1.0 / tr
    for i in range(k):
        for j in range(i + 1):
            A[i, j] = G[i, j] * inv_tr
            A[j, i] = A[i, j]
    _tridiagonalise(A, v)
    return tr


@njit(cache=True)
def gram_extremes(G, A, v, max_steps, rtol):
    """``(λ_min, λ_max, tr G, converged)`` of a symmetric positive semi-definite k×k G (lower triangle
    read): :func:`_gram_lambda_min`'s λ_min, and λ_max = tr G · (1 − λ_min(I − T)) by the same Laguerre
    iteration on the reflected tridiagonal I − T (positive semi-definite: T = G/tr G has trace 1), so
    both are found from one reduction (:func:`_trace_tridiagonal`). ``A`` (k, k), ``v`` (k,): workspaces."""
    k = G.shape[0]
    tr = _trace_tridiagonal(G, A, v)
    if not tr > 0.0:
        return 0.0, 0.0, tr, True
    lo, ok_lo = _laguerre_tridiagonal(A, max_steps, rtol)
    for i in range(k):
        A[i, i] = 1.0 - A[i, i]  # I − T: the off-diagonal enters squared
    hi, ok_hi = _laguerre_tridiagonal(A, max_steps, rtol)
    return lo * tr, (1.0 - hi) * tr, tr, ok_lo and ok_hi


@njit(cache=True)
def _sigma_min_row(q, cq, sq, chain, J, G, L, M, pos, rot, sv):
    """σ_min of J(q): Gram + Laguerre where accurate, else the SVD of J (see
    :func:`min_singular_values_batch`)."""
    fk_core(q, cq, sq, chain, J, pos, rot)
    n, m = J.shape
    p = min(n, m)
    tr = 0.0
    if n <= m:
        for i in range(n):
            for j in range(i, n):
                acc = 0.0
                for c_ in range(m):
                    acc += J[i, c_] * J[j, c_]
                G[i, j] = acc
                G[j, i] = acc
            tr += G[i, i]
    else:
        for i in range(m):
            for j in range(i, m):
                acc = 0.0
                for c_ in range(n):
                    acc += J[c_, i] * J[c_, j]
                G[i, j] = acc
                G[j, i] = acc
            tr += G[i, i]
    lam, ok = _gram_lambda_min(G, L, M, 12, 1e-14)
    if ok and lam >= ACCURATE_BELOW * tr:
        return math.sqrt(lam)
    singular_values_into(J, sv)
    return sv[p - 1]


@njit(cache=True)
def _min_sv_range(Q, C, S, chain, out, lo, hi):
    m = Q.shape[1]
    p = min(6, m)
    J = np.empty((6, m))
    G = np.empty((p, p))
    L = np.empty((p, p))
    M = np.zeros(p)
    pos = np.empty(3)
    rot = np.empty((3, 3))
    sv = np.empty(p)
    for i in range(lo, hi):
        out[i] = _sigma_min_row(Q[i], C[i], S[i], chain, J, G, L, M, pos, rot, sv)


_BLOCK = 1024


@njit(cache=True)
def _min_sv_block(Q, chain, out, lo, hi):
    """σ_min of rows lo…hi of Q: the block's sines and cosines at once, then row by row."""
    C = np.empty((hi - lo, Q.shape[1]))
    S = np.empty((hi - lo, Q.shape[1]))
    sincos_into(Q[lo:hi].reshape(-1), S.reshape(-1), C.reshape(-1))
    _min_sv_range(Q[lo:hi], C, S, chain, out[lo:hi], 0, hi - lo)


@njit(cache=True, parallel=True)
def _min_sv_parallel(Q, chain, out):
    N = Q.shape[0]
    nb = (N + _BLOCK - 1) // _BLOCK
    for b in prange(nb):
        lo = b * _BLOCK
        _min_sv_block(Q, chain, out, lo, min(N, lo + _BLOCK))


@njit(cache=True)
def _min_sv_serial(Q, chain, out):
    N = Q.shape[0]
    for lo in range(0, N, _BLOCK):
        _min_sv_block(Q, chain, out, lo, min(N, lo + _BLOCK))


@njit(cache=True)
def _all_sv_serial(Q, chain, out):
    N, m = Q.shape
    J = np.empty((6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    for i in range(N):
        fk_into(Q[i], chain, J, pos, rot)
        singular_values_into(J, out[i])


def min_singular_values_batch(Q: np.ndarray, chain: np.ndarray, parallel: bool = True) -> np.ndarray:
    """σ_min(J(q)) (the 6 × m Jacobian of eq. (1)) for each row of ``Q`` (N, m), float64 C-order.

    Per configuration: compiled Jacobian; Gram matrix G = J Jᵀ (Jᵀ J when m < 6); λ_min(G)
    by Laguerre's method (``_gram_lambda_min``); σ_min = √λ_min. Rows where that cannot be accurate — λ_min <
    :data:`ACCURATE_BELOW` · tr G (σ_min/σ_max ≲ 1e-2, where G's rounding ε‖J‖² would give
    σ errors up to ~ε σ_max²/(2σ)) or no convergence — are recomputed by
    :func:`singular_values` of J itself, so σ_min has absolute error O(ε σ_max) everywhere.
    ``parallel``: numba threads (``numba.set_num_threads``) when called from the main
    thread; else (or from another thread) the calling thread only.
    """
    out = np.empty(Q.shape[0])
    if threads_ok(parallel):
        _min_sv_parallel(Q, chain, out)
    else:
        _min_sv_serial(Q, chain, out)
    return out


def singular_values_batch(Q: np.ndarray, chain: np.ndarray, parallel: bool = True) -> np.ndarray:
    """All min(6, m) singular values, descending, (N, min(6, m)), by :func:`singular_values`
    of each compiled Jacobian. One thread (``parallel`` is accepted and ignored: a threaded
    twin would double this kernel's compile time for a path the mapper calls rarely)."""
    m = Q.shape[1]
    out = np.empty((Q.shape[0], min(6, m)))
    _all_sv_serial(Q, chain, out)
    return out


def jacobians_batch(Q: np.ndarray, chain: np.ndarray, parallel: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """``(J (N, 6, m), positions (N, 3))`` for the rows of ``Q`` (N, m) (threads as for
    :func:`min_singular_values_batch`)."""
    N, m = Q.shape
    Js = np.empty((N, 6, m))
    P = np.empty((N, 3))
    (jacobians_parallel if threads_ok(parallel) else jacobians_serial)(Q, chain, Js, P)
    return Js, P


@njit(cache=True)
def _gram_lambda_min_all(G, x, ok, max_steps, rtol):
    N, k, _ = G.shape
    L = np.empty((k, k))
    M = np.zeros(k)
    for i in range(N):
        x[i], ok[i] = _gram_lambda_min(G[i], L, M, max_steps, rtol)


def gram_lambda_min_batch(G: np.ndarray, max_steps: int = 12, rtol: float = 1e-14) -> tuple[np.ndarray, np.ndarray]:
    """λ_min of each symmetric positive semi-definite ``G[i]`` (N, k, k) by Laguerre's method on
    the characteristic polynomial of its tridiagonal form (``_gram_lambda_min``; only the
    lower triangle is read): ``(x (N,), converged (N,))``."""
    N = G.shape[0]
    x = np.empty(N)
    ok = np.empty(N, np.bool_)
    _gram_lambda_min_all(np.ascontiguousarray(G, dtype=np.float64), x, ok, max_steps, rtol)
    return x, ok


