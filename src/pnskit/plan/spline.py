"""The not-a-knot cubic spline through joint samples, built without scipy's per-call input checks.

:func:`not_a_knot` returns the piecewise cubic ``q(s)`` through ``(sᵢ, Qᵢ)`` whose third derivative
is continuous at s₁ and s_{K−2} (the not-a-knot ends) — the spline scipy's ``CubicSpline(s, Q,
bc_type="not-a-knot")`` builds, from the same equations: the slopes mᵢ = q'(sᵢ) solve

    Δᵢ mᵢ₋₁ + 2 (Δᵢ₋₁ + Δᵢ) mᵢ + Δᵢ₋₁ mᵢ₊₁ = 3 (Δᵢ σᵢ₋₁ + Δᵢ₋₁ σᵢ),   i = 1 … K − 2,

(Δᵢ = sᵢ₊₁ − sᵢ, σᵢ = (Qᵢ₊₁ − Qᵢ)/Δᵢ) with scipy's two not-a-knot rows (K = 3: the parabola through
the three samples; K = 2: the straight segment), and each interval is the cubic Hermite piece of its
ends' values and slopes. The same values as scipy's to rounding (tests); on the planners' paths
(3–20 knots, 7 joints) ~20 × cheaper to build (scipy's checks of its input cost ~1 ms a call, three
to five calls a plan).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PPoly

__all__ = ["not_a_knot"]


def not_a_knot(s: np.ndarray, Q: np.ndarray) -> PPoly:
    """The not-a-knot cubic spline through ``(s, Q)`` (module doc), a ``scipy.interpolate.PPoly``
    (``spline(x, nu)``: the ``nu``-th derivative at ``x``). ``s`` (K,) strictly increasing, ``Q`` (K, n)
    finite, K ≥ 2: the caller's checks (the planners' chord parameters are)."""
    x = np.asarray(s, dtype=float)
    y = np.asarray(Q, dtype=float)
    K = len(x)
    dx = np.diff(x)
    slope = np.diff(y, axis=0) / dx[:, None]
    if K == 2:
        m = np.vstack([slope[0], slope[0]])
    elif K == 3:
        A = np.array([[1.0, 1.0, 0.0], [dx[1], 2.0 * (dx[0] + dx[1]), dx[0]], [0.0, 1.0, 1.0]])
        b = np.vstack([2.0 * slope[0], 3.0 * (dx[0] * slope[1] + dx[1] * slope[0]), 2.0 * slope[1]])
        m = np.linalg.solve(A, b)
    else:
        A = np.zeros((K, K))
        i = np.arange(1, K - 1)
        A[i, i] = 2.0 * (dx[:-1] + dx[1:])
        A[i, i + 1] = dx[:-1]
        A[i, i - 1] = dx[1:]
        b = np.empty_like(y)
        b[1:-1] = 3.0 * (dx[1:, None] * slope[:-1] + dx[:-1, None] * slope[1:])
        d0, d1 = x[2] - x[0], x[-1] - x[-3]
        A[0, 0], A[0, 1] = dx[1], d0
        b[0] = ((dx[0] + 2.0 * d0) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d0
        A[-1, -1], A[-1, -2] = dx[-2], d1
        b[-1] = (dx[-1] ** 2 * slope[-2] + (2.0 * d1 + dx[-1]) * dx[-2] * slope[-1]) / d1
        m = np.linalg.solve(A, b)
    t = (m[:-1] + m[1:] - 2.0 * slope) / dx[:, None]
    c = np.empty((4, K - 1, y.shape[1]))
    c[0] = t / dx[:, None]
    c[1] = (slope - m[:-1]) / dx[:, None] - t
    c[2] = m[:-1]
    c[3] = y[:-1]
    return PPoly.construct_fast(c, x)
