"""The repulsive force of eq. (10) from one distance query, in compiled code."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def repulsion_into(d, off, d_safe, gain, on_map, out):
    """``v = −Σ f(d_i) d_S,i`` over the families ``d`` (k,) [rad] with offsets ``off`` (k, n) = q_sing − q,
    capped at ‖v‖ ≤ ``gain`` [rad/s], into ``out`` (n,).

    f(d) = gain (1 − d/d_safe)² for on_map < d < d_safe (eq. 10), so each family adds
    ``−gain (1 − d/d_safe)²/d · offset`` (d_S = offset/d). A family at d ≥ d_safe adds nothing; on it
    (d ≤ ``on_map``) d_S is undefined and it adds nothing either. Returns the number of families
    that contribute (0: ``out`` is zero)."""
    k, n = off.shape
    for j in range(n):
        out[j] = 0.0
    active = 0
    for i in range(k):
        dk = d[i]
        if dk >= d_safe or dk <= on_map or not dk == dk:
            continue
        active += 1
        x = 1.0 - dk / d_safe
        c = -gain * x * x / dk  # dk > on_map > 0: no division by zero
        for j in range(n):
            out[j] += c * off[i, j]
    if active == 0:
        return 0
    s = 0.0
    for j in range(n):
        s += out[j] * out[j]
    norm = math.sqrt(s)
    if norm > gain:  # norm > gain > 0: no division by zero
        f = gain / norm
        for j in range(n):
            out[j] *= f
    return active
