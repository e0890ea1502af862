"""Small LPs by vertex enumeration (:func:`lp_best_vertex`): Gaussian elimination per row set."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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


