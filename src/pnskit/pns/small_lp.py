"""Exact linear programmes in very few variables, by vertex enumeration.

The envelope stage (:mod:`.priorities`) asks, every step in which the task must
give way, for the largest time-scale ``s`` such that some null-space
coordinates ``t`` keep ``q̇ = s q̇_p + N t`` inside a box: a linear programme in
``d = k + 1`` variables (3 for the RTR⁶ arm, 2 for a 7-DOF arm) with about
``2m + 2`` inequality rows. General LP codes spend milliseconds on setting up
such a problem, and a QP code's infeasibility detection can take thousands of
iterations; a bounded LP in d variables attains its optimum at a vertex, the
intersection of d constraint planes, so with ``C(n, d)`` ≈ 10³ candidate
vertices a compiled enumeration (:func:`pnskit.kernel.lp_best_vertex`) finds it *exactly*
in ~10 µs.

``maximize cᵀy  s.t.  G y ≤ h,  E y = f`` — equalities are eliminated first
(``y = y₀ + Z w`` with Z an orthonormal basis of ker E). The feasible set must
be bounded (the caller guarantees it: a finite box on q̇ and an injective map
y ↦ q̇); :func:`solve_small_lp` falls back to scipy's HiGHS when the problem
is larger than :data:`MAX_VERTICES` candidates.
"""

from __future__ import annotations

import numpy as np

from ..kernel import lp_best_vertex

__all__ = ["solve_small_lp", "MAX_VERTICES"]

#: Above this many candidate vertices the LP goes to HiGHS instead.
MAX_VERTICES = 20_000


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
    cr = Z.T @ c
    w = np.empty(dr)
    if not lp_best_vertex(np.ascontiguousarray(Gr), np.ascontiguousarray(hr), np.ascontiguousarray(cr),
                          np.ascontiguousarray(slack), float(tol), w):
        return None
    return y0 + Z @ w


def _count(n: int, d: int) -> int:
    from math import comb

    return comb(n, d)


def _highs(c, G, h, E, f) -> np.ndarray | None:
    from scipy.optimize import linprog

    res = linprog(-c, A_ub=G, b_ub=h, A_eq=E, b_eq=f, bounds=[(None, None)] * c.shape[0], method="highs")
    return res.x if res.status == 0 else None
