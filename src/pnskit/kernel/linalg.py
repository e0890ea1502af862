"""Small dense SVD (Householder QR with column pivoting, then one-sided Jacobi): ``J = U diag(s) Vᵀ``; the
same SVD of a 6 × m Jacobian without allocation (:func:`~pnskit.kernel.linalg.svd6_into`, bit for bit
:func:`svd_into`); the Gram matrix J Jᵀ and a shifted Cholesky test on it (the sufficient σ-ratio tests of
the validity checks)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._common import EPS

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
    tol2 = (n * EPS) ** 2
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
    one-sided Jacobi on Rᵀ (``_svd_wide``). From compiled code call :func:`svd_into`.
    """
    n, m = J.shape
    U = np.empty((n, n))
    s = np.empty(min(n, m))
    V = np.empty((m, m))
    svd_into(J, True, U, s, V)
    return U, s, V


@njit(cache=True)
def singular_values_into(J, s):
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



# --------------------------------------------------------------------------- SVD of a 6 × m Jacobian, no allocation
#: The Jacobi test's tolerance² of :func:`_svd_wide` for 6 rows, (n ε)².
_TOL2_6 = (6 * EPS) ** 2


@njit(cache=True)
def _pivot6(X, j, piv):
    """:func:`_pivot` of 6 columns: the same operations in the same order."""
    m = X.shape[0]
    best = -1.0
    bj = j
    for c in range(j, 6):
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
def _reflect6(X, j, tau):
    """:func:`_reflect_column` of 6 columns: the same operations in the same order; returns β."""
    m = X.shape[0]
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
    for c in range(j + 1, 6):
        d = X[j, c]
        for r in range(j + 1, m):
            d += X[r, j] * X[r, c]
        d *= tau[j]
        X[j, c] -= d
        for r in range(j + 1, m):
            X[r, c] -= d * X[r, j]
    return beta


@njit(cache=True)
def _qr6(A, X, piv, tau, Y):
    """:func:`_qr_pivoted` of a 6-row A: the same operations in the same order, with 6 as a
    constant so that the loops unroll."""
    m = A.shape[1]
    for i in range(6):
        piv[i] = i
        for j in range(m):
            X[j, i] = A[i, j]
    for j in range(6):
        _pivot6(X, j, piv)
        Y[j, j] = _reflect6(X, j, tau)
    for j in range(6):
        for c in range(j + 1, 6):
            Y[c, j] = X[j, c]
        for c in range(j):
            Y[c, j] = 0.0


@njit(cache=True)
def _sweep6(Y, Vr, nrm):
    """:func:`_jacobi_sweep` of a 6 × 6 Y with vectors: the same operations in the same order."""
    tol2 = _TOL2_6
    for i in range(6):
        acc = 0.0
        for r in range(6):
            acc += Y[r, i] * Y[r, i]
        nrm[i] = acc
    rotated = False
    for i in range(5):
        for k in range(i + 1, 6):
            a = nrm[i]
            b = nrm[k]
            if a == 0.0 or b == 0.0:
                continue
            g = 0.0
            for r in range(6):
                g += Y[r, i] * Y[r, k]
            if g * g <= tol2 * a * b:
                continue
            rotated = True
            zeta = (b - a) / (2.0 * g)
            if abs(zeta) > 1e150:
                t = 0.5 / zeta
            else:
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
            c = 1.0 / math.sqrt(1.0 + t * t)
            sn = c * t
            for r in range(6):
                yi = Y[r, i]
                yk = Y[r, k]
                Y[r, i] = c * yi - sn * yk
                Y[r, k] = sn * yi + c * yk
            for r in range(6):
                yi = Vr[r, i]
                yk = Vr[r, k]
                Vr[r, i] = c * yi - sn * yk
                Vr[r, k] = sn * yi + c * yk
            nrm[i] = a - t * g
            nrm[k] = b + t * g
    return rotated


@njit(cache=True)
def _orth6(u, Q, ncols):
    """:func:`_orthogonalise` for 6-vectors: the same operations in the same order."""
    for _rep in range(2):
        for c in range(ncols):
            d = 0.0
            for r in range(6):
                d += Q[r, c] * u[r]
            for r in range(6):
                u[r] -= d * Q[r, c]
    un = 0.0
    for r in range(6):
        un += u[r] * u[r]
    return math.sqrt(un)


@njit(cache=True)
def svd6_workspace(m):
    """Scratch of :func:`svd6_into` for a 6 × m matrix (m ≥ 6): views of two buffers (two allocations)."""
    f = np.zeros(6 * m + 4 * 36 + 3 * 6)
    i = np.empty(12, np.int64)
    o = 6 * m
    return (f[:o].reshape((m, 6)), i[:6], f[o:o + 6], f[o + 6:o + 42].reshape((6, 6)),
            f[o + 42:o + 78].reshape((6, 6)), f[o + 78:o + 84], f[o + 84:o + 90], i[6:],
            f[o + 90:o + 126].reshape((6, 6)), f[o + 126:o + 132])


@njit(cache=True)
def _eye6(Vr):
    """Vr ← I (6 × 6)."""
    for r in range(6):
        for c in range(6):
            Vr[r, c] = 1.0 if r == c else 0.0


@njit(cache=True)
def _sorted6(Y, sv, order, s):
    """:func:`_sorted_norms` of 6 columns: the same operations in the same order."""
    for i in range(6):
        acc = 0.0
        for r in range(6):
            acc += Y[r, i] * Y[r, i]
        sv[i] = math.sqrt(acc)
        order[i] = i
    for i in range(6):
        bi = i
        for k in range(i + 1, 6):
            if sv[order[k]] > sv[order[bi]]:
                bi = k
        tmp = order[i]
        order[i] = order[bi]
        order[bi] = tmp
    for i in range(6):
        s[i] = sv[order[i]]


@njit(cache=True)
def _columns6(Y, sv, order, Ut, u):
    """:func:`_normalised_columns` of a 6 × 6 Y (scratch vector ``u``): the same operations in the same order."""
    for jj in range(6):
        col = order[jj]
        inv = 1.0 / sv[col] if sv[col] > 0.0 else 0.0
        for r in range(6):
            u[r] = Y[r, col] * inv
        un = _orth6(u, Ut, jj)
        if un < 0.5:
            best = -1.0
            be = 0
            for e in range(6):
                res = 1.0
                for c in range(jj):
                    res -= Ut[e, c] * Ut[e, c]
                if res > best:
                    best = res
                    be = e
            for r in range(6):
                u[r] = 0.0
            u[be] = 1.0
            un = _orth6(u, Ut, jj)
        for r in range(6):
            Ut[r, jj] = u[r] / un


@njit(cache=True)
def _right6(X, tau, Vr, order, first, V):
    """V's columns ``first``: of :func:`_svd_wide` (Q · diag(V_r, I), :func:`_apply_reflectors` on
    those columns alone, which it treats one by one): the same operations in the same order."""
    m = V.shape[0]
    for c in range(first, m):
        for r in range(m):
            V[r, c] = 0.0
        if c < 6:
            for r in range(6):
                V[r, c] = Vr[r, order[c]]
        else:
            V[c, c] = 1.0
    for j in range(5, -1, -1):
        tj = tau[j]
        if tj == 0.0:
            continue
        for c in range(first, m):
            d = V[j, c]
            for r in range(j + 1, m):
                d += X[r, j] * V[r, c]
            d *= tj
            V[j, c] -= d
            for r in range(j + 1, m):
                V[r, c] -= d * X[r, j]


@njit(cache=True)
def svd6_into(A, first, ws, U, s, V):
    """:func:`svd_into` (A, True, U, s, V) of a 6 × m matrix A (m ≥ 6), bit for bit (the same
    operations in the same order as :func:`_svd_wide`), but only V's columns ``first``: are
    written (the others are left as they were) and no array is allocated: the scratch is ``ws``
    (:func:`svd6_workspace`). Fixed row count so that the loops unroll: about 25 % faster."""
    X, piv, tau, Y, Vr, nrm, sv, order, Ut, u = ws
    _qr6(A, X, piv, tau, Y)
    _eye6(Vr)
    for _sweep in range(_MAX_SWEEPS):
        if not _sweep6(Y, Vr, nrm):
            break
    _sorted6(Y, sv, order, s)
    _columns6(Y, sv, order, Ut, u)
    for i in range(6):
        for c in range(6):
            U[piv[i], c] = Ut[i, c]
    _right6(X, tau, Vr, order, first, V)


# --------------------------------------------------------------------------- Gram matrix, shifted Cholesky
@njit(cache=True, inline="always")
def gram_into(J, G):
    """``G`` (n, n) = J Jᵀ (both triangles) for ``J`` (n, m); returns ‖J Jᵀ‖_F² (≥ λ_max(J Jᵀ)²)."""
    n = J.shape[0]
    m = J.shape[1]
    fro2 = 0.0
    for i in range(n):
        for j in range(i + 1):
            acc = 0.0
            for k in range(m):
                acc += J[i, k] * J[j, k]
            G[i, j] = acc
            G[j, i] = acc
            fro2 += acc * acc if i == j else 2.0 * acc * acc
    return fro2


@njit(cache=True, inline="always")
def cholesky_shifted_into(G, shift, L):
    """Whether G − shift · I (symmetric, its lower triangle read) is positive definite: its Cholesky
    factorisation succeeds, into ``L``'s lower triangle (``L`` may be ``G``: in place). False also for NaN."""
    n = G.shape[0]
    for j in range(n):
        d = G[j, j] - shift
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, n):
            acc = G[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / d
    return True


@njit(cache=True, inline="always")
def cholesky_solve_into(L, b, x):
    """x = (L Lᵀ)⁻¹ b for the lower-triangular factor ``L`` (n, n) of :func:`cholesky_shifted_into`
    (``x`` may be ``b``: in place): a forward and a back substitution."""
    n = L.shape[0]
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * x[k]
        x[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]
