"""The control loop's distance query over a whole map in one compiled pass (eqs. 9–10)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .distance import stacked_distances
from .relations import relation_row

#: Columns of a relation family's row in ``rel_int`` (then its pinned joints) ...
RI_MEMBER, RI_LB_ROW, RI_CODE, RI_ANG, RI_FREE, RI_NB, RI_NPIN, RI_PINS = 0, 1, 2, 3, 7, 11, 12, 13
#: ... and in ``rel_float``: (d3, d4, d5) [m], then the pinned values [rad], branch-major.
RF_LENGTHS, RF_PINS = 0, 3


@njit(cache=True)
def map_query_into(q, radius, nearest_only, C, v, S2, pad, row_member, n_fast, rel_int, rel_float, revolute, iters,
                   max_step, refine, dm, out_idx, out_d, out_off, out_b):
    """The members of a map within ``radius`` [rad] of ``q`` (nq,): stacked members and wrist relations.

    1. The stacked part (:func:`.distance.stacked_distances`): wrapped residuals r_k of every
       linear condition c_kᵀq ≡ v_k, the distance of every stacked member (rows of ``pad``: the
       first ``n_fast`` are members whose branches are conjunctions of such conditions, eq. 9
       exactly; the others the pinned-joint lower bounds of the families below) into ``dm``.
       A stacked member's offset is q_sing − q = −Σ_k S2[β, k] r_k c_k (S2 holds 1/‖c_k‖² on its
       nearest branch β's conditions).
    2. Each wrist relation family (a row of ``rel_int`` / ``rel_float``, layout ``RI_*`` /
       ``RF_*``) whose pinned lower bound is below the limit — ``radius``, or with
       ``nearest_only`` the nearest distance found so far if smaller — is projected
       (:func:`.relations.relation_row`: pins snapped, Gauss–Newton, tangent corrections;
       ``iters``, ``max_step``, ``refine`` as there).

    Writes the members with d < radius to ``out_idx`` (member index ``row_member`` / RI_MEMBER),
    ``out_d`` [rad], ``out_off`` (·, nq) = q_sing − q and ``out_b`` (the stacked branch index
    for stacked members, the family's own branch for relation families). Returns (count,
    nearest distance seen). ``revolute`` (nq,) bool: which offsets are wrapped.
    """
    nq = q.shape[0]
    r = np.empty(C.shape[0])
    bm = np.empty(pad.shape[0], np.int64)
    stacked_distances(q, C, v, S2, pad, r, dm, bm)
    k = 0
    best = np.inf
    for f in range(n_fast):
        if dm[f] < best:
            best = dm[f]
        if not dm[f] < radius:
            continue
        beta = bm[f]
        for j in range(nq):
            out_off[k, j] = 0.0
        for c in range(C.shape[0]):
            w = S2[beta, c]
            if w != 0.0:
                a = w * r[c]
                for j in range(nq):
                    out_off[k, j] -= a * C[c, j]
        out_idx[k] = row_member[f]
        out_d[k] = dm[f]
        out_b[k] = beta
        k += 1
    count = np.zeros(1, np.int64)
    for f in range(rel_int.shape[0]):
        ri = rel_int[f]
        limit = min(radius, best) if nearest_only else radius
        if not dm[ri[RI_LB_ROW]] < limit:
            continue
        nb = ri[RI_NB]
        npin = ri[RI_NPIN]
        pins = ri[RI_PINS : RI_PINS + npin]
        vals = rel_float[f, RF_PINS : RF_PINS + nb * npin].reshape((nb, npin))
        rf = rel_float[f]
        d, b = relation_row(q, ri[RI_CODE], rf[0], rf[1], rf[2], ri[RI_ANG : RI_ANG + 4],
                            ri[RI_FREE : RI_FREE + 4] != 0, pins, vals, nb, revolute, iters, max_step, refine,
                            out_off[k], count)
        if nearest_only and d < best:
            best = d
        if d < radius:
            out_idx[k] = ri[RI_MEMBER]
            out_d[k] = d
            out_b[k] = b
            k += 1
    return k, best
