"""Compiled per-step numerics of PNS and the batched σ_min of the mapper (numba).

The lowest layer of pnskit: it imports numpy, numba and :mod:`pnskit.errors`
only (Pinocchio is touched solely by :meth:`ChainKernel.from_model`, which reads
a model once). Every kernel is ``@njit(cache=True)``: compiled on its first
call (or by :func:`warmup`) and cached on disk next to this file, so a fresh
process loads the machine code instead of compiling it.

**Inputs are assumed validated** (finite, float64, C-contiguous, the shapes
stated). The kernels do not check for NaN/inf: a non-finite input gives
non-finite or meaningless output, never an exception — validate first
(:mod:`pnskit.validation`), as every public entry point of pnskit does.

Contents
--------
* :func:`small_svd` — full SVD of a small dense matrix (rows and columns ≤ ~12),
  ``J = U diag(s) Vᵀ``, by Householder QR with column pivoting of Jᵀ followed by
  one-sided (Hestenes) Jacobi on Rᵀ (the preconditioned Jacobi SVD of
  Drmač–Veselić). Full, orthonormal ``U`` and ``V`` also for rank-deficient J.
* :func:`pns_core` — one PNS step given J: detection and handling (eqs. 12–13),
  the particular solution, the null-space basis and the unconstrained optimum of
  criterion (6) (eq. 5 with handled σ).
* :class:`ChainKernel` — forward kinematics and the Jacobian of eq. (1) of a serial
  chain of 1-DOF joints; :func:`chain_step_into` (``ChainKernel.step_into`` /
  ``ChainKernel.step`` with a :class:`StepBuffer`) = Jacobian + frame placement +
  :func:`pns_core` in one compiled call, into one buffer — the fast path of a step (from
  Python, returning arrays costs ~0.3–0.5 µs each; ``step_core`` does it for convenience).
* :func:`min_singular_values_batch` — σ_min(J(q)) for many configurations (numba threads).

Threads: the batch kernels run on numba's threads when called from the main thread
(``numba.set_num_threads``); the threading layer is set to ``"forksafe"`` unless
``NUMBA_THREADING_LAYER`` is set, because GNU OpenMP aborts a process that forks after
using it (the mapper's process pools fork).
"""

from __future__ import annotations

import math
import os
import threading
import time

import numba
import numpy as np
from numba import njit, prange

from .errors import ModelError

__all__ = [
    "SIGMA_FLOOR",
    "ACCURATE_BELOW",
    "small_svd",
    "svd_into",
    "singular_values",
    "critical_sigma",
    "modify_singular_values",
    "handle_singular_values",
    "pns_core",
    "pns_into",
    "pns_buffer_into",
    "lp_best_vertex",
    "envelope_box_into",
    "stacked_distances",
    "ChainKernel",
    "chain_jacobian",
    "chain_kinematics",
    "chain_step_core",
    "chain_step_into",
    "step_layout",
    "StepBuffer",
    "jacobians_batch",
    "min_singular_values_batch",
    "gram_lambda_min_batch",
    "singular_values_batch",
    "warmup",
]

#: Floor of σ_crit so that a zero Jacobian (σ_max = 0) does not divide by zero.
SIGMA_FLOOR = float(np.finfo(float).tiny)

#: Batched σ_min: rows with λ_min(J Jᵀ) < ACCURATE_BELOW · tr(J Jᵀ) are recomputed by the SVD of
#: J itself (the Gram matrix's rounding ε‖J‖² would give σ errors up to ~ε σ_max²/(2σ)).
ACCURATE_BELOW = 1e-4

_EPS = float(np.finfo(float).eps)

# Threads of the batch kernels. GNU OpenMP, numba's usual layer on Linux without TBB, kills a
# process that forks after using it (the mapper's process pools do); "forksafe" picks TBB or
# numba's own workqueue instead. A user's NUMBA_THREADING_LAYER wins.
if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER = "forksafe"  # type: ignore[attr-defined]


def _threads_ok(parallel: bool) -> bool:
    """Parallel kernels only from the main thread: the workqueue layer must not be entered
    by two threads at once (other threads run the serial kernels)."""
    return parallel and threading.current_thread() is threading.main_thread()
_MAX_SWEEPS = 40


# --------------------------------------------------------------------------- SVD
@njit(cache=True)
def _pivot(X, j, piv):
    """Swap the trailing column (from row j on) of largest norm into column j; record it in piv."""
    m, n = X.shape
    best = -1.0
    bj = j
    for c in range(j, n):
        acc = 0.0
        for r in range(j, m):
            acc += X[r, c] * X[r, c]
        if acc > best:
            best = acc
            bj = c
    if bj != j:
        for r in range(m):
            tmp = X[r, j]
            X[r, j] = X[r, bj]
            X[r, bj] = tmp
        ti = piv[j]
        piv[j] = piv[bj]
        piv[bj] = ti


@njit(cache=True)
def _reflect_column(X, j, tau):
    """Householder reflector ``H = I − τ v vᵀ`` (v[j] = 1, v[j+1:] stored in X[j+1:, j]) with
    ``H X[j:, j] = β e_j``, applied to the trailing columns; returns β (R's diagonal entry)."""
    m, n = X.shape
    xnorm = 0.0
    for r in range(j + 1, m):
        xnorm += X[r, j] * X[r, j]
    alpha = X[j, j]
    if xnorm == 0.0:
        tau[j] = 0.0
        return alpha
    beta = -math.copysign(math.sqrt(alpha * alpha + xnorm), alpha)
    tau[j] = (beta - alpha) / beta
    scale = 1.0 / (alpha - beta)
    for r in range(j + 1, m):
        X[r, j] *= scale
    for c in range(j + 1, n):
        d = X[j, c]
        for r in range(j + 1, m):
            d += X[r, j] * X[r, c]
        d *= tau[j]
        X[j, c] -= d
        for r in range(j + 1, m):
            X[r, c] -= d * X[r, j]
    return beta


@njit(cache=True)
def _qr_pivoted(A, X, piv, tau, Y):
    """Householder QR with column pivoting of ``Aᵀ`` (A: n × m, n ≤ m): ``Aᵀ P = Q [R; 0]``.
    ``X`` (m, n) receives the reflectors, ``piv`` the permutation (column j of Aᵀ P is column
    ``piv[j]`` of Aᵀ), ``tau`` their factors and ``Y`` (n, n) = Rᵀ (lower triangular)."""
    n, m = A.shape
    for i in range(n):
        piv[i] = i
        for j in range(m):
            X[j, i] = A[i, j]
    for j in range(n):
        _pivot(X, j, piv)
        Y[j, j] = _reflect_column(X, j, tau)
    for j in range(n):
        for c in range(j + 1, n):
            Y[c, j] = X[j, c]  # R's strict upper triangle (final, after all column swaps)
        for c in range(j):
            Y[c, j] = 0.0


@njit(cache=True)
def _rotate(Y, i, k, c, sn):
    """Columns i, k of Y ← (c y_i − s y_k, s y_i + c y_k)."""
    for r in range(Y.shape[0]):
        yi = Y[r, i]
        yk = Y[r, k]
        Y[r, i] = c * yi - sn * yk
        Y[r, k] = sn * yi + c * yk


@njit(cache=True)
def _jacobi_sweep(Y, Vr, want_vectors, nrm, tol2):
    """One cyclic sweep of one-sided Jacobi on the columns of Y (rotations accumulated in Vr):
    pair (i, k) is rotated unless |y_iᵀy_k| ≤ tol √(‖y_i‖²‖y_k‖²). Returns whether any was."""
    nr, n = Y.shape
    for i in range(n):
        acc = 0.0
        for r in range(nr):
            acc += Y[r, i] * Y[r, i]
        nrm[i] = acc
    rotated = False
    for i in range(n - 1):
        for k in range(i + 1, n):
            a = nrm[i]
            b = nrm[k]
            if a == 0.0 or b == 0.0:
                continue
            g = 0.0
            for r in range(nr):
                g += Y[r, i] * Y[r, k]
            if g * g <= tol2 * a * b:  # |g| ≤ tol √(ab), without the square roots
                continue
            rotated = True
            zeta = (b - a) / (2.0 * g)
            if abs(zeta) > 1e150:
                t = 0.5 / zeta
            else:
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
            c = 1.0 / math.sqrt(1.0 + t * t)
            sn = c * t
            for r in range(nr):
                yi = Y[r, i]
                yk = Y[r, k]
                Y[r, i] = c * yi - sn * yk
                Y[r, k] = sn * yi + c * yk
            if want_vectors:
                _rotate(Vr, i, k, c, sn)
            nrm[i] = a - t * g
            nrm[k] = b + t * g
    return rotated


@njit(cache=True)
def _sorted_norms(Y, sv, order, s):
    """Column norms of Y into sv, their descending order into order, the sorted values into s."""
    n = Y.shape[1]
    for i in range(n):
        acc = 0.0
        for r in range(Y.shape[0]):
            acc += Y[r, i] * Y[r, i]
        sv[i] = math.sqrt(acc)
        order[i] = i
    for i in range(n):  # selection sort, n ≤ ~12
        bi = i
        for k in range(i + 1, n):
            if sv[order[k]] > sv[order[bi]]:
                bi = k
        tmp = order[i]
        order[i] = order[bi]
        order[bi] = tmp
    for i in range(n):
        s[i] = sv[order[i]]


@njit(cache=True)
def _orthogonalise(u, Q, ncols):
    """u ← u minus its projection on the first ``ncols`` columns of Q (twice); returns ‖u‖."""
    n = u.shape[0]
    for _rep in range(2):
        for c in range(ncols):
            d = 0.0
            for r in range(n):
                d += Q[r, c] * u[r]
            for r in range(n):
                u[r] -= d * Q[r, c]
    un = 0.0
    for r in range(n):
        un += u[r] * u[r]
    return math.sqrt(un)


@njit(cache=True)
def _normalised_columns(Y, sv, order, Ut):
    """Ut[:, j] = y_{order[j]} / s, Gram–Schmidt against the previous columns, completed by the
    standard basis vector of largest residual where the column carries no direction (s = 0)."""
    n = Y.shape[0]
    u = np.empty(n)
    for jj in range(n):
        col = order[jj]
        inv = 1.0 / sv[col] if sv[col] > 0.0 else 0.0
        for r in range(n):
            u[r] = Y[r, col] * inv
        un = _orthogonalise(u, Ut, jj)
        if un < 0.5:
            best = -1.0
            be = 0
            for e in range(n):
                res = 1.0
                for c in range(jj):
                    res -= Ut[e, c] * Ut[e, c]
                if res > best:
                    best = res
                    be = e
            u[:] = 0.0
            u[be] = 1.0
            un = _orthogonalise(u, Ut, jj)
        for r in range(n):
            Ut[r, jj] = u[r] / un


@njit(cache=True)
def _apply_reflectors(X, tau, V):
    """V ← H_0 … H_{n−1} V for the reflectors stored in X (v[j] = 1, v[j+1:] = X[j+1:, j])."""
    m, n = X.shape
    for j in range(n - 1, -1, -1):
        tj = tau[j]
        if tj == 0.0:
            continue
        for c in range(V.shape[1]):
            d = V[j, c]
            for r in range(j + 1, m):
                d += X[r, j] * V[r, c]
            d *= tj
            V[j, c] -= d
            for r in range(j + 1, m):
                V[r, c] -= d * X[r, j]


@njit(cache=True)
def _svd_wide(A, want_vectors, U, s, V):
    """SVD of ``A`` (n × m, n ≤ m): writes ``U`` (n, n), ``s`` (n,) descending, ``V`` (m, m).

    1. Householder QR with column pivoting of Aᵀ: ``Aᵀ P = Q [R; 0]`` (:func:`_qr_pivoted`).
    2. One-sided Jacobi on the columns of ``Y = Rᵀ`` (n × n): ``Y V_r = W`` with
       mutually orthogonal columns ``w_j`` (relative test |w_iᵀw_k| ≤ n ε ‖w_i‖‖w_k‖);
       ``s_j = ‖w_j‖``.
    3. ``A = P Rᵀ Q₁ᵀ = (P W Σ⁻¹) Σ (Q₁ V_r)ᵀ``: ``U = P · (w_j / s_j)``, re-orthogonalised
       and completed to an orthonormal basis where ``s_j = 0``; ``V = Q · diag(V_r, I)``
       (exactly orthonormal: a product of reflectors and rotations; its last m − n columns
       span the null space of A).
    With ``want_vectors`` False only ``s`` is written.
    """
    n, m = A.shape
    X = np.empty((m, n))
    piv = np.empty(n, np.int64)
    tau = np.zeros(n)
    Y = np.empty((n, n))
    _qr_pivoted(A, X, piv, tau, Y)
    Vr = np.zeros((n, n))
    if want_vectors:
        for i in range(n):
            Vr[i, i] = 1.0
    nrm = np.empty(n)
    tol2 = (n * _EPS) ** 2
    for _sweep in range(_MAX_SWEEPS):
        if not _jacobi_sweep(Y, Vr, want_vectors, nrm, tol2):
            break
    sv = np.empty(n)
    order = np.empty(n, np.int64)
    _sorted_norms(Y, sv, order, s)
    if not want_vectors:
        return
    Ut = np.empty((n, n))
    _normalised_columns(Y, sv, order, Ut)
    for i in range(n):
        for c in range(n):
            U[piv[i], c] = Ut[i, c]
    V[:, :] = 0.0
    for r in range(n):
        for c in range(n):
            V[r, c] = Vr[r, order[c]]
    for r in range(n, m):
        V[r, r] = 1.0
    _apply_reflectors(X, tau, V)


@njit(cache=True)
def svd_into(J, want_vectors, U, s, V):
    """Compiled entry of :func:`small_svd` / :func:`singular_values`: writes ``s`` (and, with
    ``want_vectors``, ``U`` (n, n) and ``V`` (m, m)) for J (n × m, any orientation)."""
    n, m = J.shape
    if n <= m:
        _svd_wide(J, want_vectors, U, s, V)
    else:
        # Jᵀ = U' Σ V'ᵀ (m ≤ n)  ⇒  J = V' Σ U'ᵀ
        _svd_wide(np.ascontiguousarray(J.T), want_vectors, V, s, U)


_NO_VECTORS = np.empty((0, 0))


def small_svd(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full SVD ``J = U diag(s) Vᵀ`` of a small matrix (both dimensions ≤ ~12).

    Args:
        J: (n, m) float64, C-contiguous, finite (not checked).

    Returns:
        ``(U, s, V)``: ``U`` (n, n) orthonormal; ``s`` (min(n, m),) descending, ≥ 0;
        ``V`` (m, m) orthonormal — note **V, not Vᵀ**. For n ≤ m the first n columns of V
        are the right singular vectors and the last m − n an orthonormal basis of the null
        space of J; for n > m the last n − m columns of U span the left null space. Exactly
        rank-deficient J (zero columns, repeated or zero σ, J = 0) still gives orthonormal
        U and V (completed).

    Accuracy: backward stable, σ to O(ε σ_max) absolute; singular subspaces to
    O(ε σ_max / gap). Method: Householder QR with column pivoting of Jᵀ (or J), then
    one-sided Jacobi on Rᵀ (:func:`_svd_wide`). From compiled code call :func:`svd_into`.
    """
    n, m = J.shape
    U = np.empty((n, n))
    s = np.empty(min(n, m))
    V = np.empty((m, m))
    svd_into(J, True, U, s, V)
    return U, s, V


@njit(cache=True)
def _singular_values_into(J, s):
    n, m = J.shape
    none = np.empty((0, 0))
    if n <= m:
        _svd_wide(J, False, none, s, none)
    else:
        _svd_wide(np.ascontiguousarray(J.T), False, none, s, none)


def singular_values(J: np.ndarray) -> np.ndarray:
    """Singular values of a small matrix, descending, (min(n, m),) (no vectors; same method
    and accuracy as :func:`small_svd`)."""
    n, m = J.shape
    s = np.empty(min(n, m))
    svd_into(J, False, _NO_VECTORS, s, _NO_VECTORS)
    return s


# ----------------------------------------------------------------- eqs. 12–13
@njit(cache=True)
def critical_sigma(s, epsilon, sigma_floor):
    """Eq. (12): ``σ_crit = max(ε σ_max, sigma_floor)`` for descending ``s`` (σ_max = s[0];
    ``sigma_floor`` for an empty ``s``). Units of σ."""
    sc = epsilon * s[0] if s.shape[0] > 0 else 0.0
    return sc if sc >= sigma_floor else sigma_floor


@njit(cache=True)
def _modify_into(s, sc, smod, mask):
    """Eq. (13) into ``smod``/``mask``: σ_a < 2σ_crit → σ_a²/(4σ_crit) + σ_crit."""
    two = 2.0 * sc
    q4 = 4.0 * sc
    for a in range(s.shape[0]):
        sa = s[a]
        if sa < two:
            mask[a] = True
            smod[a] = sa * sa / q4 + sc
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
    for i in range(k):
        v = rhs[i]
        for c_ in range(i):
            v -= L[i, c_] * x[c_]
        x[i] = v / L[i, i]
    for i in range(k - 1, -1, -1):
        v = x[i]
        for c_ in range(i + 1, k):
            v -= L[c_, i] * x[c_]
        x[i] = v / L[i, i]


@njit(cache=True)
def _null_space_optimum(V, p, qp, zr, weights, unit, t, H, g):
    """Criterion (6) in null-space coordinates t (N = V[:, p:]): ``H``, ``g`` of
    ``½ tᵀHt + gᵀt`` and its minimiser ``t`` (formulas in :func:`pns_core`)."""
    m = V.shape[0]
    k = m - p
    has_zr = zr.shape[0] > 0
    for i in range(k):
        t[i] = 0.0
        for j in range(k):
            H[i, j] = 0.0
    if unit:
        for i in range(k):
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
    else:
        for i in range(k):
            acc = 0.0
            for r in range(m):
                w = weights[r]
                acc += V[r, p + i] * (w * w * qp[r] - (w * zr[r] if has_zr else 0.0))
            g[i] = acc  # NᵀB²q̇_p − NᵀB z_r
            for j in range(i, k):
                acc = 0.0
                for r in range(m):
                    w = weights[r]
                    acc += V[r, p + i] * w * w * V[r, p + j]
                H[i, j] = acc  # NᵀB²N
                H[j, i] = acc
        if k > 0:
            _cholesky_solve(H, -g, t)  # t* = −H⁻¹ g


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
        f = ux[a] / smod[a]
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


# ------------------------------------------------------------------ kinematics
# Chain layout, one float64 array (nj + 1, 35) (nj: joints up to the frame's parent joint):
#   row k < nj: [0:3] t, the joint placement's translation in the parent joint frame;
#               [3:6] a_p = R_place a, the joint axis in the parent joint frame;
#               [6:15] P0, [15:24] P1, [24:33] P2 (row-major 3×3) with
#               R_place Rot(a, q) = P0 + cos q · P1 + sin q · P2 (revolute, Rodrigues),
#               P0 = R_place (prismatic); [33] kind (0 revolute, 1 prismatic); [34] index in q.
#   row nj:     [0:3] frame translation, [3:12] frame rotation (row-major) in its joint, [12] m.
_ROW = 35


# sin and cos of joint angles: Cody–Waite reduction by π/2 in three parts (fdlibm's
# constants: k·PIO2_1 and k·PIO2_2 are exact for |k| < 2²⁰) and fdlibm's minimax polynomials
# on [−π/4, π/4] (≤ 1 ulp against libm); branch-free so LLVM vectorises the loop. |x| ≥ 1e5
# falls back to libm.
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit(cache=True)
def _sincos_into(x, s, c):
    """``s = sin x``, ``c = cos x`` elementwise for a 1-D ``x`` (≤ 1 ulp from libm)."""
    big = False
    for i in range(x.shape[0]):
        xi = x[i]
        big |= abs(xi) >= 1e5
        kf = math.floor(xi * 0.63661977236758134308 + 0.5)  # round(x · 2/π)
        r = ((xi - kf * _PIO2_1) - kf * _PIO2_2) - kf * _PIO2_3
        z = r * r
        sr = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
        hz = 0.5 * z
        w = 1.0 - hz
        cr = w + (((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6))))))
        k = int(kf)
        odd = (k & 1) == 1
        s[i] = (1.0 - float(k & 2)) * (cr if odd else sr)
        c[i] = (1.0 - float((k + 1) & 2)) * (sr if odd else cr)
    if big:
        for i in range(x.shape[0]):
            if abs(x[i]) >= 1e5:
                s[i] = math.sin(x[i])
                c[i] = math.cos(x[i])


@njit(cache=True)
def _fk_core(q, cq, sq, chain, J, pos, rot):
    """Forward kinematics and the Jacobian of eq. (1) of a serial chain (``cq``, ``sq``:
    cos and sin of q, used for revolute joints).

    ``o_k = p_{k−1} + R_{k−1} t_k``, ``â_k = R_{k−1} a_p,k``; revolute:
    ``R_k = R_{k−1} R_place Rot(a, q_k)``, ``p_k = o_k``; prismatic: ``R_k = R_{k−1} R_place``,
    ``p_k = o_k + â_k q_k``. Frame: ``p_E = p_j + R_j t_E``, ``R_E = R_j R_f``. Columns in
    world-aligned axes at p_E (Pinocchio's LOCAL_WORLD_ALIGNED), linear rows first:
    revolute ``[â × (p_E − o); â]``, prismatic ``[â; 0]``; columns of joints beyond the
    frame's parent joint are zero. Writes ``J`` (6, m) [m/rad or m/m; rad/rad],
    ``pos`` (3,) [m] and ``rot`` (3, 3).
    """
    nj = chain.shape[0] - 1
    R00 = 1.0
    R01 = 0.0
    R02 = 0.0
    R10 = 0.0
    R11 = 1.0
    R12 = 0.0
    R20 = 0.0
    R21 = 0.0
    R22 = 1.0
    px = 0.0
    py = 0.0
    pz = 0.0
    for r in range(J.shape[0]):
        for c in range(J.shape[1]):
            J[r, c] = 0.0
    for k in range(nj):
        c_ = chain[k]
        tx = c_[0]
        ty = c_[1]
        tz = c_[2]
        ox = px + R00 * tx + R01 * ty + R02 * tz
        oy = py + R10 * tx + R11 * ty + R12 * tz
        oz = pz + R20 * tx + R21 * ty + R22 * tz
        ax_ = c_[3]
        ay_ = c_[4]
        az_ = c_[5]
        ax = R00 * ax_ + R01 * ay_ + R02 * az_
        ay = R10 * ax_ + R11 * ay_ + R12 * az_
        az = R20 * ax_ + R21 * ay_ + R22 * az_
        col = int(c_[34])
        # provisional Jacobian column: the origin o is stored in the linear rows and replaced by
        # â × (p_E − o) once p_E is known
        J[3, col] = ax
        J[4, col] = ay
        J[5, col] = az
        if c_[33] == 0.0:
            J[0, col] = ox
            J[1, col] = oy
            J[2, col] = oz
            cc = cq[col]
            ss = sq[col]
            M00 = c_[6] + cc * c_[15] + ss * c_[24]
            M01 = c_[7] + cc * c_[16] + ss * c_[25]
            M02 = c_[8] + cc * c_[17] + ss * c_[26]
            M10 = c_[9] + cc * c_[18] + ss * c_[27]
            M11 = c_[10] + cc * c_[19] + ss * c_[28]
            M12 = c_[11] + cc * c_[20] + ss * c_[29]
            M20 = c_[12] + cc * c_[21] + ss * c_[30]
            M21 = c_[13] + cc * c_[22] + ss * c_[31]
            M22 = c_[14] + cc * c_[23] + ss * c_[32]
            px = ox
            py = oy
            pz = oz
        else:
            qk = q[col]
            M00 = c_[6]
            M01 = c_[7]
            M02 = c_[8]
            M10 = c_[9]
            M11 = c_[10]
            M12 = c_[11]
            M20 = c_[12]
            M21 = c_[13]
            M22 = c_[14]
            px = ox + ax * qk
            py = oy + ay * qk
            pz = oz + az * qk
        N00 = R00 * M00 + R01 * M10 + R02 * M20
        N01 = R00 * M01 + R01 * M11 + R02 * M21
        N02 = R00 * M02 + R01 * M12 + R02 * M22
        N10 = R10 * M00 + R11 * M10 + R12 * M20
        N11 = R10 * M01 + R11 * M11 + R12 * M21
        N12 = R10 * M02 + R11 * M12 + R12 * M22
        N20 = R20 * M00 + R21 * M10 + R22 * M20
        N21 = R20 * M01 + R21 * M11 + R22 * M21
        N22 = R20 * M02 + R21 * M12 + R22 * M22
        R00 = N00
        R01 = N01
        R02 = N02
        R10 = N10
        R11 = N11
        R12 = N12
        R20 = N20
        R21 = N21
        R22 = N22
    f = chain[nj]
    fx = f[0]
    fy = f[1]
    fz = f[2]
    ex = px + R00 * fx + R01 * fy + R02 * fz
    ey = py + R10 * fx + R11 * fy + R12 * fz
    ez = pz + R20 * fx + R21 * fy + R22 * fz
    pos[0] = ex
    pos[1] = ey
    pos[2] = ez
    rot[0, 0] = R00 * f[3] + R01 * f[6] + R02 * f[9]
    rot[0, 1] = R00 * f[4] + R01 * f[7] + R02 * f[10]
    rot[0, 2] = R00 * f[5] + R01 * f[8] + R02 * f[11]
    rot[1, 0] = R10 * f[3] + R11 * f[6] + R12 * f[9]
    rot[1, 1] = R10 * f[4] + R11 * f[7] + R12 * f[10]
    rot[1, 2] = R10 * f[5] + R11 * f[8] + R12 * f[11]
    rot[2, 0] = R20 * f[3] + R21 * f[6] + R22 * f[9]
    rot[2, 1] = R20 * f[4] + R21 * f[7] + R22 * f[10]
    rot[2, 2] = R20 * f[5] + R21 * f[8] + R22 * f[11]
    for k in range(nj):
        c_ = chain[k]
        col = int(c_[34])
        ax = J[3, col]
        ay = J[4, col]
        az = J[5, col]
        if c_[33] == 0.0:
            rx = ex - J[0, col]
            ry = ey - J[1, col]
            rz = ez - J[2, col]
            J[0, col] = ay * rz - az * ry
            J[1, col] = az * rx - ax * rz
            J[2, col] = ax * ry - ay * rx
        else:
            J[0, col] = ax
            J[1, col] = ay
            J[2, col] = az
            J[3, col] = 0.0
            J[4, col] = 0.0
            J[5, col] = 0.0


@njit(cache=True)
def _fk_into(q, chain, J, pos, rot):
    m = q.shape[0]
    cq = np.empty(m)
    sq = np.empty(m)
    _sincos_into(q, sq, cq)
    _fk_core(q, cq, sq, chain, J, pos, rot)


@njit(cache=True)
def chain_jacobian(q, chain):
    """Jacobian (6, m) of eq. (1) at the chain's frame (LOCAL_WORLD_ALIGNED, linear rows first)."""
    m = q.shape[0]
    J = np.empty((6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    _fk_into(q, chain, J, pos, rot)
    return J


@njit(cache=True)
def chain_kinematics(q, chain):
    """``(J (6, m), position (3,) [m], rotation (3, 3))`` of the chain's frame, one pass."""
    m = q.shape[0]
    J = np.empty((6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    _fk_into(q, chain, J, pos, rot)
    return J, pos, rot


def step_layout(m: int, n: int = 6) -> dict[str, tuple[int, tuple[int, ...]]]:
    """Layout of the flat buffer of :func:`chain_step_into`: name → (offset, shape).

    Entries (in order): ``J`` (n, m), ``pos`` (3,), ``rot`` (3, 3), ``U`` (n, n), ``s`` (p,),
    ``V`` (m, m), ``smod`` (p,), ``mask`` (p,) as 0.0/1.0, ``sc`` (1,), ``ux`` (p,),
    ``qdot_p`` (m,), ``t`` (k,), ``qdot_unc`` (m,), ``H`` (k, k), ``g`` (k,); ``size`` gives
    the total length (``(size, ())``).
    """
    p = min(n, m)
    k = m - p
    shapes = [("J", (n, m)), ("pos", (3,)), ("rot", (3, 3)), ("U", (n, n)), ("s", (p,)), ("V", (m, m)),
              ("smod", (p,)), ("mask", (p,)), ("sc", (1,)), ("ux", (p,)), ("qdot_p", (m,)), ("t", (k,)),
              ("qdot_unc", (m,)), ("H", (k, k)), ("g", (k,))]
    out: dict[str, tuple[int, tuple[int, ...]]] = {}
    off = 0
    for name, shape in shapes:
        out[name] = (off, shape)
        off += int(np.prod(shape))
    out["size"] = (off, ())
    return out


class StepBuffer:
    """A reusable :func:`chain_step_into` buffer with named views, made once per solver.

    Attributes (views into ``buf``, overwritten by every step — copy what must outlive it):
    ``J`` (n, m), ``pos`` (3,), ``rot`` (3, 3), ``U`` (n, n), ``s`` (p,), ``V`` (m, m),
    ``N`` (m, k) = ``V[:, p:]``, ``smod`` (p,), ``mask`` (p,) 0.0/1.0, ``sc`` (1,), ``ux`` (p,),
    ``qdot_p`` (m,), ``t`` (k,), ``qdot_unc`` (m,), ``H`` (k, k), ``g`` (k,).
    """

    __slots__ = ("H", "J", "N", "U", "V", "buf", "g", "m", "mask", "n", "pos", "qdot_p", "qdot_unc", "rot", "s",
                 "sc", "smod", "t", "ux")

    def __init__(self, m: int, n: int = 6) -> None:
        layout = step_layout(m, n)
        self.m, self.n = int(m), int(n)
        self.buf = np.zeros(layout["size"][0])
        for name, (off, shape) in layout.items():
            if name != "size":
                setattr(self, name, self.buf[off:off + int(np.prod(shape))].reshape(shape))
        self.N = self.buf[layout["V"][0]:][: m * m].reshape(m, m)[:, min(n, m):]


@njit(cache=True)
def _pns_buffer(m, xdot, epsilon, sigma_floor, zr, weights, unit, out, chain, use_chain, q):
    """The body of :func:`chain_step_into` and :func:`pns_buffer_into`: views of ``out``
    (layout :func:`step_layout`, n = 6), the chain's kinematics into them if ``use_chain``
    (else J is already in ``out``), then :func:`pns_into`. Returns σ_crit."""
    n = 6
    p = min(n, m)
    k = m - p
    o = 0
    J = out[o:o + n * m].reshape((n, m))
    o += n * m
    pos = out[o:o + 3]
    o += 3
    rot = out[o:o + 9].reshape((3, 3))
    o += 9
    U = out[o:o + n * n].reshape((n, n))
    o += n * n
    s = out[o:o + p]
    o += p
    V = out[o:o + m * m].reshape((m, m))
    o += m * m
    smod = out[o:o + p]
    o += p
    maskf = out[o:o + p]
    o += p
    sco = o
    o += 1
    ux = out[o:o + p]
    o += p
    qp = out[o:o + m]
    o += m
    t = out[o:o + k]
    o += k
    qu = out[o:o + m]
    o += m
    H = out[o:o + k * k].reshape((k, k))
    o += k * k
    g = out[o:o + k]
    o += k
    if use_chain:
        _fk_into(q, chain, J, pos, rot)
    mask = np.empty(p, np.bool_)
    sc = pns_into(J, xdot, epsilon, sigma_floor, zr, weights, unit, U, s, V, smod, mask, ux, qp, t, qu, H, g)
    for a in range(p):
        maskf[a] = 1.0 if mask[a] else 0.0
    out[sco] = sc
    return sc


@njit(cache=True)
def chain_step_into(q, chain, xdot, epsilon, sigma_floor, zr, weights, unit, out):
    """Jacobian, frame placement and :func:`pns_core` in one compiled call, into ``out``.

    ``out``: float64 (size,) laid out as :func:`step_layout` (n = 6). Returns σ_crit.
    Nothing is allocated on the Python side but ``out`` (reuse it, or allocate one per step
    if the views must outlive the step).
    """
    return _pns_buffer(q.shape[0], xdot, epsilon, sigma_floor, zr, weights, unit, out, chain, True, q)


@njit(cache=True)
def pns_buffer_into(J, xdot, epsilon, sigma_floor, zr, weights, unit, out):
    """:func:`pns_core` for a given Jacobian J (6 × m) into ``out`` (layout :func:`step_layout`;
    J is copied into its slot, ``pos``/``rot`` are left as they are). Returns σ_crit."""
    n, m = J.shape
    for i in range(n):
        for j in range(m):
            out[i * m + j] = J[i, j]
    empty_chain = np.zeros((1, 1))
    return _pns_buffer(m, xdot, epsilon, sigma_floor, zr, weights, unit, out, empty_chain, False, xdot[:0])


def chain_step_core(q, chain, xdot, epsilon, sigma_floor, zr, weights, unit):
    """Jacobian + :func:`pns_core`: ``(J, U, s, V, smod, mask, sc, ux, qdot_p, t, qdot_unc, H, g)``
    (conventions of :func:`pns_core`). Two compiled calls and 13 boxed arrays: convenient; the
    fast path is :func:`chain_step_into` (one compiled call, one buffer)."""
    J = chain_jacobian(q, chain)
    return (J,) + pns_core(J, xdot, epsilon, sigma_floor, zr, weights, unit)


@njit(cache=True, parallel=True)
def _jacobians_parallel(Q, chain, Js, P):
    N = Q.shape[0]
    C = np.empty_like(Q)
    S = np.empty_like(Q)
    _sincos_into(Q.reshape(-1), S.reshape(-1), C.reshape(-1))
    for i in prange(N):
        rot = np.empty((3, 3))
        _fk_core(Q[i], C[i], S[i], chain, Js[i], P[i], rot)


@njit(cache=True)
def _jacobians_serial(Q, chain, Js, P):
    N = Q.shape[0]
    C = np.empty_like(Q)
    S = np.empty_like(Q)
    _sincos_into(Q.reshape(-1), S.reshape(-1), C.reshape(-1))
    rot = np.empty((3, 3))
    for i in range(N):
        _fk_core(Q[i], C[i], S[i], chain, Js[i], P[i], rot)


# ------------------------------------------------------------------ batched σ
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
    off-diagonal A[i + 1, i]) by Laguerre's method from x = 0 (see :func:`_gram_lambda_min`):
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
    k = G.shape[0]
    tr = 0.0
    for i in range(k):
        tr += G[i, i]
    if not tr > 0.0:
        return 0.0, True
    inv_tr = 1.0 / tr
    for i in range(k):
        for j in range(i + 1):
            A[i, j] = G[i, j] * inv_tr
            A[j, i] = A[i, j]
    _tridiagonalise(A, v)
    x, ok = _laguerre_tridiagonal(A, max_steps, rtol)
    return x * tr, ok


@njit(cache=True)
def _sigma_min_row(q, cq, sq, chain, J, G, L, M, pos, rot, sv):
    """σ_min of J(q): Gram + Laguerre where accurate, else the SVD of J (see
    :func:`min_singular_values_batch`)."""
    _fk_core(q, cq, sq, chain, J, pos, rot)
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
    _singular_values_into(J, sv)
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
    _sincos_into(Q[lo:hi].reshape(-1), S.reshape(-1), C.reshape(-1))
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
        _fk_into(Q[i], chain, J, pos, rot)
        _singular_values_into(J, out[i])


def min_singular_values_batch(Q: np.ndarray, chain: np.ndarray, parallel: bool = True) -> np.ndarray:
    """σ_min(J(q)) (the 6 × m Jacobian of eq. (1)) for each row of ``Q`` (N, m), float64 C-order.

    Per configuration: compiled Jacobian; Gram matrix G = J Jᵀ (Jᵀ J when m < 6); λ_min(G)
    by Laguerre's method (:func:`_gram_lambda_min`); σ_min = √λ_min. Rows where that cannot be accurate — λ_min <
    :data:`ACCURATE_BELOW` · tr G (σ_min/σ_max ≲ 1e-2, where G's rounding ε‖J‖² would give
    σ errors up to ~ε σ_max²/(2σ)) or no convergence — are recomputed by
    :func:`singular_values` of J itself, so σ_min has absolute error O(ε σ_max) everywhere.
    ``parallel``: numba threads (``numba.set_num_threads``) when called from the main
    thread; else (or from another thread) the calling thread only.
    """
    out = np.empty(Q.shape[0])
    if _threads_ok(parallel):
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
    (_jacobians_parallel if _threads_ok(parallel) else _jacobians_serial)(Q, chain, Js, P)
    return Js, P


# ------------------------------------------------------------------ the chain
class ChainKernel:
    """A serial chain of 1-DOF joints read from a Pinocchio model, as one flat array.

    Build with :meth:`from_model`. ``chain`` (nj + 1, 35) holds the layout documented
    above :func:`_fk_core`; ``m`` is the number of joints (``model.nv``). Methods take
    validated float64 C-contiguous arrays (not checked).
    """

    __slots__ = ("chain", "m", "frame_id", "name")

    def __init__(self, chain: np.ndarray, frame_id: int = -1, name: str = "") -> None:
        self.chain = np.ascontiguousarray(chain, dtype=np.float64)
        self.m = int(self.chain[-1, 12])
        self.frame_id = int(frame_id)
        self.name = name

    @classmethod
    def from_model(cls, model, frame_id: int, check: bool = True) -> ChainKernel:
        """Read joint placements, axes and kinds and the frame placement from a ``pinocchio.Model``.

        Every joint must be a 1-DOF revolute or prismatic joint (any axis: RX/RY/RZ,
        RevoluteUnaligned, PX/PY/PZ, PrismaticUnaligned; ``nq = nv = 1``) and joint k's
        parent must be joint k − 1. With ``check`` the result is compared with Pinocchio's
        ``computeFrameJacobian`` (LOCAL_WORLD_ALIGNED) and frame placement on random
        configurations.

        Raises:
            ModelError: the model is not such a chain, or the check disagrees (> 1e-9).
        """
        import pinocchio as pin  # noqa: PLC0415 (needed only to read a model)

        if not (0 <= frame_id < len(model.frames)):
            raise ModelError(f"frame index {frame_id} out of range (model has {len(model.frames)} frames)")
        if model.nq != model.nv:
            raise ModelError(f"model has nq={model.nq} ≠ nv={model.nv}; the kernel handles 1-DOF joints only")
        for k in range(1, model.njoints):
            jm = model.joints[k]
            if jm.nq != 1 or jm.nv != 1:
                raise ModelError(f"joint {model.names[k]!r} ({jm.shortname()}) is not a 1-DOF joint "
                                 f"(nq={jm.nq}, nv={jm.nv}); the kernel handles revolute/prismatic joints only")
            if model.parents[k] != k - 1:
                raise ModelError(f"model is not a serial chain (joint {model.names[k]!r} hangs off "
                                 f"{model.names[model.parents[k]]!r})")
        data = model.createData()
        pin.computeJointJacobians(model, data, pin.neutral(model))
        f = model.frames[frame_id]
        parent = int(f.parentJoint)
        chain = np.zeros((parent + 1, _ROW))
        for k in range(1, parent + 1):
            jm = model.joints[k]
            S = np.array(pin.getJointJacobian(model, data, k, pin.LOCAL)[:, jm.idx_v])
            lin, ang = S[:3], S[3:]
            if np.linalg.norm(lin) < 1e-12 and abs(np.linalg.norm(ang) - 1.0) < 1e-9:
                kind, a = 0, ang / np.linalg.norm(ang)
            elif np.linalg.norm(ang) < 1e-12 and abs(np.linalg.norm(lin) - 1.0) < 1e-9:
                kind, a = 1, lin / np.linalg.norm(lin)
            else:
                raise ModelError(f"joint {model.names[k]!r} ({jm.shortname()}) is neither revolute nor "
                                 "prismatic (its motion subspace mixes translation and rotation)")
            M = model.jointPlacements[k]
            Rp = np.array(M.rotation)
            row = chain[k - 1]
            row[0:3] = M.translation
            row[3:6] = Rp @ a
            if kind == 0:
                aa = np.outer(a, a)
                sk = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
                row[6:15] = (Rp @ aa).ravel()
                row[15:24] = (Rp - Rp @ aa).ravel()
                row[24:33] = (Rp @ sk).ravel()
            else:
                row[6:15] = Rp.ravel()
            row[33] = kind
            row[34] = jm.idx_q
        chain[parent, 0:3] = f.placement.translation
        chain[parent, 3:12] = np.array(f.placement.rotation).ravel()
        chain[parent, 12] = model.nv
        ck = cls(chain, frame_id, f.name)
        if check:
            ck._check(model, data)
        return ck

    def _check(self, model, data) -> None:
        import pinocchio as pin  # noqa: PLC0415

        rng = np.random.default_rng(12345)
        for _ in range(3):
            q = rng.uniform(-np.pi, np.pi, self.m)
            Jp = pin.computeFrameJacobian(model, data, q, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
            pin.updateFramePlacements(model, data)
            J, pos, rot = self.kinematics(q)
            oMf = data.oMf[self.frame_id]
            err = max(np.abs(J - Jp).max(), np.abs(pos - oMf.translation).max(), np.abs(rot - oMf.rotation).max())
            if not err <= 1e-9:
                raise ModelError(f"compiled kinematics disagree with Pinocchio by {err:.2e} on frame "
                                 f"{self.name!r}: the model has a joint kind the kernel does not handle")

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """J(q), (6, m), LOCAL_WORLD_ALIGNED at the frame origin, linear rows first."""
        return chain_jacobian(q, self.chain)

    def kinematics(self, q: np.ndarray):
        """``(J (6, m), position (3,) [m], rotation (3, 3))`` of the frame."""
        return chain_kinematics(q, self.chain)

    def step_core(self, q, xdot, epsilon, zr, weights, unit, sigma_floor=SIGMA_FLOOR):
        """:func:`chain_step_core`: ``(J, U, s, V, smod, mask, sc, ux, qdot_p, t, qdot_unc, H, g)``."""
        return chain_step_core(q, self.chain, xdot, epsilon, sigma_floor, zr, weights, unit)

    def step_into(self, q, xdot, epsilon, zr, weights, unit, out, sigma_floor=SIGMA_FLOOR) -> float:
        """:func:`chain_step_into` (buffer layout :func:`step_layout`); returns σ_crit."""
        return chain_step_into(q, self.chain, xdot, epsilon, sigma_floor, zr, weights, unit, out)

    def step(self, q, xdot, epsilon, zr, weights, unit, sb: StepBuffer, sigma_floor=SIGMA_FLOOR) -> float:
        """:func:`chain_step_into` into a :class:`StepBuffer` (read the results from its views);
        returns σ_crit."""
        return chain_step_into(q, self.chain, xdot, epsilon, sigma_floor, zr, weights, unit, sb.buf)

    def jacobians(self, Q: np.ndarray):
        """``(J (N, 6, m), positions (N, 3))`` for the rows of ``Q`` (N, m)."""
        return jacobians_batch(Q, self.chain)

    def min_singular_values(self, Q: np.ndarray, parallel: bool = True) -> np.ndarray:
        """σ_min per row of ``Q`` (:func:`min_singular_values_batch`)."""
        return min_singular_values_batch(Q, self.chain, parallel)

    def singular_values(self, Q: np.ndarray) -> np.ndarray:
        """All singular values per row of ``Q`` (:func:`singular_values_batch`)."""
        return singular_values_batch(Q, self.chain)


# ------------------------------------------------------------------- warm-up
def _demo_chain() -> ChainKernel:
    """A 3-joint chain (revolute z, prismatic z, revolute z) of an 8-column Jacobian, for :func:`warmup`."""
    chain = np.zeros((4, _ROW))
    aa = np.diag([0.0, 0.0, 1.0])
    sk = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    for k in range(3):
        chain[k, 2] = 0.1
        chain[k, 5] = 1.0
        chain[k, 33] = 1.0 if k == 1 else 0.0
        chain[k, 34] = k
        if k == 1:
            chain[k, 6:15] = np.eye(3).ravel()
        else:
            chain[k, 6:15] = aa.ravel()
            chain[k, 15:24] = (np.eye(3) - aa).ravel()
            chain[k, 24:33] = sk.ravel()
    chain[3, 2] = 0.1
    chain[3, 3:12] = np.eye(3).ravel()
    chain[3, 12] = 8
    return ChainKernel(chain)


def warmup() -> float:
    """Compile (or load from the on-disk cache) every kernel; returns the seconds it took."""
    t0 = time.perf_counter()
    J = np.arange(48, dtype=float).reshape(6, 8) / 48.0 + np.eye(6, 8)
    small_svd(J)
    small_svd(np.ascontiguousarray(J[:, :5]))
    singular_values(J)
    handle_singular_values(np.array([2.0, 1.0, 0.0]), 1e-3, SIGMA_FLOOR)
    modify_singular_values(np.array([2.0, 1.0, 0.0]), 0.1)
    x = np.ones(6)
    w = np.ones(8)
    none = np.empty(0)
    pns_core(J, x, 1e-3, SIGMA_FLOOR, none, w, True)
    pns_core(J, x, 1e-3, SIGMA_FLOOR, w, w, False)
    ck = _demo_chain()
    q = np.zeros(8)
    ck.jacobian(q)
    ck.kinematics(q)
    ck.step_core(q, x, 1e-3, none, w, True)
    ck.step_into(q, x, 1e-3, none, w, True, np.empty(step_layout(8)["size"][0]))
    pns_buffer_into(ck.jacobian(q), x, 1e-3, SIGMA_FLOOR, none, w, True, np.empty(step_layout(8)["size"][0]))
    lp_best_vertex(np.vstack([np.eye(3), -np.eye(3)]), np.ones(6), np.ones(3), np.zeros(6), 1e-9, np.empty(3))
    e8 = np.ones(8)
    stacked_distances(np.zeros(8), np.ones((2, 8)), np.zeros(2), np.ones((1, 2)), np.zeros((1, 1), np.int64),
                      np.empty(2), np.empty(1), np.empty(1, np.int64))
    envelope_box_into(np.zeros(8), np.empty(0), 1e-3, e8, e8, -e8, e8, True, True, True, np.empty(8), np.empty(8))
    Q = np.zeros((4, 8))
    for par in (True, False):
        jacobians_batch(Q, ck.chain, par)
        min_singular_values_batch(Q, ck.chain, par)
        singular_values_batch(Q, ck.chain, par)
    gram_lambda_min_batch(np.eye(6)[None])
    return time.perf_counter() - t0


@njit(cache=True)
def _gram_lambda_min_all(G, x, ok, max_steps, rtol):
    N, k, _ = G.shape
    L = np.empty((k, k))
    M = np.zeros(k)
    for i in range(N):
        x[i], ok[i] = _gram_lambda_min(G[i], L, M, max_steps, rtol)


def gram_lambda_min_batch(G: np.ndarray, max_steps: int = 12, rtol: float = 1e-14) -> tuple[np.ndarray, np.ndarray]:
    """λ_min of each symmetric positive semi-definite ``G[i]`` (N, k, k) by Laguerre's method on
    the characteristic polynomial of its tridiagonal form (:func:`_gram_lambda_min`; only the
    lower triangle is read): ``(x (N,), converged (N,))``."""
    N = G.shape[0]
    x = np.empty(N)
    ok = np.empty(N, np.bool_)
    _gram_lambda_min_all(np.ascontiguousarray(G, dtype=np.float64), x, ok, max_steps, rtol)
    return x, ok


# ------------------------------------------------------------------ small LPs
@njit(cache=True)
def _solve_square(A, b, x, scale_tol):
    """Gaussian elimination with partial pivoting, in place (A and b are overwritten):
    x = A⁻¹ b for d × d A. Returns False when |det A| ≤ scale_tol · (Π‖rows‖ + 1e-300)
    (nearly dependent rows)."""
    d = A.shape[0]
    M = A
    r = b
    prod = 1.0
    for i in range(d):
        acc = 0.0
        for j in range(d):
            acc += M[i, j] * M[i, j]
        prod *= math.sqrt(acc)
    det = 1.0
    for col in range(d):
        piv = col
        best = abs(M[col, col])
        for i in range(col + 1, d):
            if abs(M[i, col]) > best:
                best = abs(M[i, col])
                piv = i
        if best == 0.0:
            return False
        if piv != col:
            for j in range(d):
                tmp = M[col, j]
                M[col, j] = M[piv, j]
                M[piv, j] = tmp
            tmp = r[col]
            r[col] = r[piv]
            r[piv] = tmp
            det = -det
        det *= M[col, col]
        for i in range(col + 1, d):
            f = M[i, col] / M[col, col]
            if f != 0.0:
                for j in range(col, d):
                    M[i, j] -= f * M[col, j]
                r[i] -= f * r[col]
    if not abs(det) > scale_tol * (prod + 1e-300):
        return False
    for i in range(d - 1, -1, -1):
        acc = r[i]
        for j in range(i + 1, d):
            acc -= M[i, j] * x[j]
        x[i] = acc / M[i, i]
    return True


@njit(cache=True)
def _next_combination(idx, n):
    """Advance ``idx`` (d increasing indices < n) to the next combination; False after the last."""
    d = idx.shape[0]
    i = d - 1
    while i >= 0 and idx[i] == n - d + i:
        i -= 1
    if i < 0:
        return False
    idx[i] += 1
    for j in range(i + 1, d):
        idx[j] = idx[j - 1] + 1
    return True


@njit(cache=True)
def _intersect(G, h, idx, A, b, y):
    """y where the rows ``idx`` of ``G y = h`` meet (False when they are nearly dependent)."""
    d = idx.shape[0]
    for i in range(d):
        for j in range(d):
            A[i, j] = G[idx[i], j]
        b[i] = h[idx[i]]
    return _solve_square(A, b, y, 1e-12)


@njit(cache=True)
def _inside(G, h, slack, y):
    """``G y ≤ h + slack`` row by row (early exit)."""
    n, d = G.shape
    for r in range(n):
        acc = 0.0
        for j in range(d):
            acc += G[r, j] * y[j]
        if acc > h[r] + slack[r]:
            return False
    return True


@njit(cache=True)
def _closest_to_centroid(store, vals, count, lim, out):
    """Of the candidates with value ≥ lim, the one closest to their centroid, into ``out``."""
    d = store.shape[1]
    cen = np.zeros(d)
    nt = 0
    for k in range(count):
        if vals[k] >= lim:
            cen += store[k]
            nt += 1
    cen /= nt
    bestd = np.inf
    for k in range(count):
        if vals[k] >= lim:
            dist = np.sum((store[k] - cen) ** 2)
            if dist < bestd:
                bestd = dist
                out[:] = store[k]


@njit(cache=True)
def lp_best_vertex(G, h, c, slack, tol, out):
    """``argmax cᵀy`` over the vertices of the bounded polytope ``G y ≤ h + slack`` (n × d).

    Every set of d rows is intersected (Gaussian elimination; nearly dependent sets, |det| ≤
    1e-12 · Π‖rows‖, are skipped); the feasible intersections are the vertices and the best is
    written to ``out`` (d,). Ties within ``tol · (1 + |best|)`` give the tied vertex closest to
    their centroid (so the answer does not jump between the ends of an optimal edge).
    Returns 0 when no vertex is feasible (the polytope is empty), else a positive count.
    """
    n, d = G.shape
    idx = np.arange(d)
    A = np.empty((d, d))
    b = np.empty(d)
    y = np.empty(d)
    store = np.empty((max(1, _n_choose(n, d)), d))  # candidates that may tie for the optimum
    vals = np.empty(store.shape[0])
    count = 0
    best = -np.inf
    more = n >= d
    while more:
        if _intersect(G, h, idx, A, b, y) and _inside(G, h, slack, y):
            v = np.dot(c, y)
            best = max(best, v)
            if v >= best - tol * (1.0 + abs(best)):
                store[count] = y
                vals[count] = v
                count += 1
        more = _next_combination(idx, n)
    if count == 0:
        return 0
    _closest_to_centroid(store, vals, count, best - tol * (1.0 + abs(best)), out)
    return count


@njit(cache=True)
def _n_choose(n, d):
    """C(n, d) (the number of candidate vertices)."""
    if d > n:
        return 0
    r = 1
    for i in range(d):
        r = r * (n - i) // (i + 1)
    return r


# ------------------------------------------------------------------ the envelope box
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

    ``qdot_prev`` may be empty (at rest). Returns False when the box was repaired.
    """
    n = q.shape[0]
    consistent = True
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
            if use_a and math.isfinite(a):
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
        lo[i] = lo_i
        hi[i] = hi_i
    return consistent


# ------------------------------------------------------------------ distance to a stacked map
@njit(cache=True)
def stacked_distances(q, C, v, S2, pad, r, dm, b):
    """Distances of eq. (9) from ``q`` to every member of a stacked map, in one pass.

    The map's branches are conjunctions of linear conditions ``c_kᵀq ≡ v_k`` (mod 2π) on the
    joint angles (:mod:`pnskit.avoidance.distance`). With the wrapped residuals
    ``r_k = ((c_kᵀq − v_k + π) mod 2π) − π`` (into ``r``), the squared distance to branch β is
    ``Σ_k S2[β, k] r_k²`` (S2 holds 1/‖c_k‖² on the branch's conditions), and a member's
    distance is the smallest over its branches, whose indices are the row of ``pad`` (padded
    with an index past the last branch, which counts as +∞). Writes d [rad] to ``dm`` and
    the nearest branch to ``b``.
    """
    nr = C.shape[0]
    nq = q.shape[0]
    two_pi = 2.0 * math.pi
    for k in range(nr):
        acc = -v[k]
        for j in range(nq):
            acc += C[k, j] * q[j]
        x = acc + math.pi
        x = x - two_pi * math.floor(x / two_pi)
        r[k] = x - math.pi
    nbr = S2.shape[0]
    d2 = np.empty(nbr + 1)
    for beta in range(nbr):
        acc = 0.0
        for k in range(nr):
            w = S2[beta, k]
            if w != 0.0:
                acc += w * r[k] * r[k]
        d2[beta] = acc
    d2[nbr] = np.inf
    for f in range(pad.shape[0]):
        best = np.inf
        arg = pad[f, 0]
        for w in range(pad.shape[1]):
            idx = pad[f, w]
            if d2[idx] < best:
                best = d2[idx]
                arg = idx
        dm[f] = math.sqrt(best)
        b[f] = arg
