"""Distances of eq. (9) from one configuration to every member of a stacked singular map, in one pass."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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
