"""A piecewise cubic, its first and its second derivative at many points, in one compiled pass.

The layout is scipy's ``PPoly`` (``c`` (4, K − 1, n): on [xᵢ, xᵢ₊₁] the polynomial
``Σₖ c[k, i, :] (x − xᵢ)^(3 − k)``; ``x`` (K,) strictly increasing breakpoints), which is what
``CubicSpline`` builds. :func:`cubic_values_into` follows
scipy's own evaluation step for step — the interval of scipy's ``find_interval`` (the last one closed
on the right, the end intervals extended beyond the breakpoints), then per column
``res ← res + c[3 − k] · z · f`` over the powers z = h^(k − ν) with the derivative's factor f (unrolled) — so its
values equal ``PPoly.__call__(x, ν)`` for ν = 0, 1, 2 bit for bit (tests), at one pass instead of three
calls (the timing's samples: ~0.3 ms of the three at a few thousand points).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["cubic_values_into"]


@njit(cache=True, inline="always")
def _interval(x, xv):
    """scipy's ``find_interval_ascending`` with extrapolation (the argument finite)."""
    nx = x.shape[0]
    if xv >= x[nx - 1]:
        return nx - 2
    if xv < x[0]:
        return 0
    low = 0
    high = nx - 2
    while low < high:  # the largest i ≤ nx − 2 with x[i] ≤ xv
        mid = (low + high + 1) // 2
        if x[mid] <= xv:
            low = mid
        else:
            high = mid - 1
    return low


@njit(cache=True)
def cubic_values_into(c, x, s, q, d1, d2):
    """``q``, ``d1``, ``d2`` (N, n) = the piecewise polynomial ``(c, x)`` (module doc) and its first two
    derivatives at the N points ``s``; a NaN point gives NaN rows (as scipy)."""
    n = c.shape[2]
    for p in range(s.shape[0]):
        xv = s[p]
        if not (xv == xv):
            for j in range(n):
                q[p, j] = np.nan
                d1[p, j] = np.nan
                d2[p, j] = np.nan
            continue
        i = _interval(x, xv)
        h = xv - x[i]
        h2 = h * h
        h3 = h2 * h
        for j in range(n):
            c0 = c[0, i, j]
            c1 = c[1, i, j]
            c2 = c[2, i, j]
            c3 = c[3, i, j]
            # scipy's evaluate_poly1 unrolled for a cubic: res = 0, then res + c[3 − k] z f for the powers
            # z (1, h, h², h³) and the factors f (ν = 1: 1, 2, 3; ν = 2: 2, 6); × 1.0 left out (exact)
            q[p, j] = ((0.0 + c3 + c2 * h) + c1 * h2) + c0 * h3
            d1[p, j] = (0.0 + c2 + c1 * h * 2.0) + c0 * h2 * 3.0
            d2[p, j] = 0.0 + c1 * 2.0 + c0 * h * 6.0
