"""A balanced RRT-Connect on the compiled sphere checks (:mod:`.sphere_collision`), in one compiled loop.

RRT-Connect (Kuffner & LaValle 2000) grows a tree from the start states and one from the goal states:
a uniform sample of the joint box, the nearest node of one tree (Euclidean in q), a step of at most
``step_range`` toward the sample, checked by :func:`~.sphere_collision.motion_valid`; from the new node
the other tree is pulled toward it by such steps until it reaches it (a path) or a step fails.
One thing differs from OMPL's ``RRTConnect``, **balance**: the tree with fewer nodes grows (OMPL
alternates). Where an endpoint sits in a pocket
(an arm tucked against its own body, a gripper inside a shelf) nearly every step of its tree fails,
cheaply (the step's end is checked first), while every step of the other tree succeeds at full
price (each of its ⌈range/resolution⌉ states is checked). Alternating spends the time growing the
free tree (MBM Fetch bookshelf: 7,000 nodes against 800, 4 s); balanced, the stuck tree gets the
attempts. (Tried and dropped, both slower on MBM Fetch: retrying a failed step at half its length, and
a step length per node halved at each failure: the trees fill with short edges.)

Trees are ``nodes`` (2, N, n) with ``parents`` (2, N) (−1: a root) and ``sizes`` (2,); the first
``sizes[t]`` rows of tree t are in use. Samples come from numba's generator (:func:`seed`), so equal
seeds give equal trees.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .sphere_collision import motion_valid

__all__ = ["seed", "grow", "CONNECTED", "RUNNING", "FULL"]

#: :func:`grow`'s outcomes: the trees met; the iterations ran out; a tree has no room for a node.
CONNECTED, RUNNING, FULL = 1, 0, -1


@njit(cache=True)
def seed(value):
    """Seed numba's generator (the samples of :func:`grow`)."""
    np.random.seed(value)


@njit(cache=True)
def _nearest(nodes, size, x):
    """Index of the node of ``nodes[:size]`` nearest to ``x`` (squared Euclidean; early exit per node)."""
    best = 0
    bd = np.inf
    m = x.shape[0]
    for k in range(size):
        d = 0.0
        for i in range(m):
            e = nodes[k, i] - x[i]
            d += e * e
            if d >= bd:
                break
        if d < bd:
            bd = d
            best = k
    return best


@njit(cache=True)
def _toward(a, x, step_range, out):
    """``out`` = x if ‖x − a‖ ≤ step_range (returns True), else a + step_range (x − a)/‖x − a‖."""
    m = a.shape[0]
    d = 0.0
    for i in range(m):
        d += (x[i] - a[i]) ** 2
    d = math.sqrt(d)
    if d <= step_range:  # also d = 0: no division
        for i in range(m):
            out[i] = x[i]
        return True
    f = step_range / d
    for i in range(m):
        out[i] = a[i] + f * (x[i] - a[i])
    return False


@njit(cache=True)
def grow(nodes, parents, sizes, link, iterations, step_range, resolution, lower, upper, chain, jchain, spheres,
         obstacles, pairs, groups, clearance, floor):
    """``iterations`` rounds of the balanced RRT-Connect (module doc). Every node added is valid and joined to
    its parent by a valid straight motion (:func:`~.sphere_collision.motion_valid` at ``resolution``, every
    state at σ_min/σ_max ≥ ``floor``, pairs at ≥ ``clearance``: the step's end first, so the many failing
    steps of a stuck tree cost about one state each; :func:`~.sphere_collision.motion_valid_bounded`, which
    walks from the start, made the search on MBM Fetch's bookshelves 1.5–2 × slower). Returns
    :data:`CONNECTED` (``link[t]``: the node of tree t where they meet), :data:`RUNNING` or :data:`FULL`."""
    m = lower.shape[0]
    cap = nodes.shape[1]
    x = np.empty(m)
    y = np.empty(m)
    z = np.empty(m)
    for _ in range(iterations):
        t = 0 if sizes[0] <= sizes[1] else 1
        o = 1 - t
        if sizes[t] >= cap or sizes[o] >= cap:
            return FULL
        for i in range(m):
            x[i] = lower[i] + np.random.random() * (upper[i] - lower[i])
        k = _nearest(nodes[t], sizes[t], x)
        _toward(nodes[t, k], x, step_range, y)
        if not motion_valid(nodes[t, k], y, resolution, lower, upper, chain, jchain, spheres, obstacles,
                                    pairs, groups, clearance, floor, floor):
            continue
        n = sizes[t]
        nodes[t, n] = y
        parents[t, n] = k
        sizes[t] = n + 1
        j = _nearest(nodes[o], sizes[o], y)  # connect: pull the other tree to y
        while True:
            reached = _toward(nodes[o, j], y, step_range, z)
            if not motion_valid(nodes[o, j], z, resolution, lower, upper, chain, jchain, spheres, obstacles,
                                        pairs, groups, clearance, floor, floor):
                break
            if reached:
                link[t] = n
                link[o] = j
                return CONNECTED
            nn = sizes[o]
            if nn >= cap:
                return FULL
            nodes[o, nn] = z
            parents[o, nn] = j
            sizes[o] = nn + 1
            j = nn
    return RUNNING
