"""Exact linear programmes in very few variables, by vertex enumeration.

The envelope stage (:mod:`.priorities`) asks, every step in which the task must
give way, for the largest time-scale ``s`` such that some null-space
coordinates ``t`` keep ``q̇ = s q̇_p + N t`` inside a box: a linear programme in
``d = k + 1`` variables (3 for the RTR⁶ arm, 2 for a 7-DOF arm) with about
``2m + 2`` inequality rows. General LP codes spend milliseconds on setting up
such a problem, and a QP code's infeasibility detection can take thousands of
iterations; a bounded LP in d variables attains its optimum at a vertex, the
intersection of d constraint planes, so with ``C(n, d)`` ≈ 10³ candidate
vertices a batched solve finds it *exactly* in ~10² µs.

``maximize cᵀy  s.t.  G y ≤ h,  E y = f`` — equalities are eliminated first
(``y = y₀ + Z w`` with Z an orthonormal basis of ker E). The feasible set must
be bounded (the caller guarantees it: a finite box on q̇ and an injective map
y ↦ q̇); :func:`solve_small_lp` falls back to scipy's HiGHS when the problem
is larger than :data:`MAX_VERTICES` candidates.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np

__all__ = ["solve_small_lp", "MAX_VERTICES"]

#: Above this many candidate vertices the LP goes to HiGHS instead.
MAX_VERTICES = 20_000


@lru_cache(maxsize=64)
def _subsets(n: int, d: int) -> np.ndarray:
    return np.array(list(combinations(range(n), d)), dtype=np.intp).reshape(-1, d)


def _vertices(G: np.ndarray, h: np.ndarray) -> np.ndarray:
    """All points where d linearly independent rows of ``G y = h`` meet, (V, d)."""
    n, d = G.shape
    S = _subsets(n, d)
    Gs = G[S]  # (V, d, d)
    hs = h[S]  # (V, d)
    if d == 1:
        a = Gs[:, 0, 0]
        ok = np.abs(a) > 1e-12 * (1.0 + np.abs(G).max())
        return (hs[ok, 0] / a[ok])[:, None]
    if d == 2:
        a, b, c, e = Gs[:, 0, 0], Gs[:, 0, 1], Gs[:, 1, 0], Gs[:, 1, 1]
        det = a * e - b * c
        ok = np.abs(det) > 1e-12 * (np.abs(a * e) + np.abs(b * c) + 1e-300)
        det = det[ok]
        h0, h1 = hs[ok, 0], hs[ok, 1]
        return np.column_stack(((h0 * e[ok] - b[ok] * h1) / det, (a[ok] * h1 - c[ok] * h0) / det))
    if d == 3:
        r0, r1, r2 = Gs[:, 0], Gs[:, 1], Gs[:, 2]
        c12, c20, c01 = np.cross(r1, r2), np.cross(r2, r0), np.cross(r0, r1)
        det = np.einsum("ij,ij->i", r0, c12)
        scale = np.linalg.norm(r0, axis=1) * np.linalg.norm(r1, axis=1) * np.linalg.norm(r2, axis=1)
        ok = np.abs(det) > 1e-12 * (scale + 1e-300)
        num = hs[ok, 0:1] * c12[ok] + hs[ok, 1:2] * c20[ok] + hs[ok, 2:3] * c01[ok]
        return num / det[ok, None]
    det = np.linalg.det(Gs)
    scale = np.prod(np.linalg.norm(Gs, axis=2), axis=1)
    ok = np.abs(det) > 1e-12 * (scale + 1e-300)
    return np.linalg.solve(Gs[ok], hs[ok][..., None])[..., 0]


def solve_small_lp(
    c: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    E: np.ndarray | None = None,
    f: np.ndarray | None = None,
    tol: float = 1e-9,
) -> np.ndarray | None:
    """``argmax cᵀy`` over the bounded polytope ``G y ≤ h, E y = f``; ``None`` if empty.

    Ties (an optimal edge or face) return the optimal vertex closest to the
    centroid of the optimal vertices, so the answer does not jump between the
    ends of an optimal edge from one step to the next.

    Args:
        c: (d,) objective.
        G, h: (n, d), (n,) inequality rows (``h`` entries must be finite).
        E, f: (n_e, d), (n_e,) equality rows, or ``None``.
        tol: feasibility tolerance, relative to ``1 + |h|``.
    """
    d = c.shape[0]
    y0 = np.zeros(d)
    Z = np.eye(d)
    if E is not None and f is not None and len(f):
        U, sv, Vt = np.linalg.svd(E)
        rank = int(np.sum(sv > 1e-12 * max(sv[0], 1e-300)))
        y0 = Vt[:rank].T @ ((U[:, :rank].T @ f) / sv[:rank])
        if np.any(np.abs(E @ y0 - f) > tol * (1.0 + np.abs(f))):
            return None  # inconsistent equalities
        Z = Vt[rank:].T
    hr = h - G @ y0
    Gr = G @ Z
    dr = Z.shape[1]
    slack = tol * (1.0 + np.abs(h))
    if dr == 0:
        return y0 if np.all(hr >= -slack) else None
    n = Gr.shape[0]
    if n < dr:
        return None  # unbounded or not pinned down: not this solver's case
    if _count(n, dr) > MAX_VERTICES:
        return _highs(c, G, h, E, f)
    V = _vertices(Gr, hr)
    if not V.shape[0]:
        return None
    feasible = np.all(V @ Gr.T <= hr + slack, axis=1)
    V = V[feasible]
    if not V.shape[0]:
        return None
    cr = Z.T @ c
    val = V @ cr
    best = float(val.max())
    ties = V[val >= best - tol * (1.0 + abs(best))]
    w = ties[0] if len(ties) == 1 else ties[np.argmin(np.linalg.norm(ties - ties.mean(axis=0), axis=1))]
    return y0 + Z @ w


def _count(n: int, d: int) -> int:
    from math import comb

    return comb(n, d)


def _highs(c, G, h, E, f) -> np.ndarray | None:
    from scipy.optimize import linprog

    res = linprog(-c, A_ub=G, b_ub=h, A_eq=E, b_eq=f, bounds=[(None, None)] * c.shape[0], method="highs")
    return res.x if res.status == 0 else None
