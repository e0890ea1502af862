"""The forward and backward passes of a path-speed estimate under acceleration bounds (explicit Euler in s)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def speed_passes_into(mvc, half, beta, ds, x):
    """x = ṡ² at the K grid points of a path (:func:`pnskit.plan.timing.estimate_duration`), in place:
    from rest, ``x[k+1] = min(mvc[k+1], max(0, x[k] + 2 Δs_k minᵢ(half[k, i] + beta[k, i] x[k])))``; then
    to rest, ``x[-1] = 0`` and ``x[k] = min(x[k], max(0, x[k+1] − 2 Δs_k maxᵢ(beta[k+1, i] x[k+1] −
    half[k+1, i])))`` — the same operations in the same order as the numpy expressions they replace.
    ``mvc`` (K,) the maximum velocity curve, ``half``, ``beta`` (K, n), ``ds`` (K − 1,), ``x`` (K,)."""
    K = x.shape[0]
    n = half.shape[1]
    x[0] = 0.0
    for k in range(K - 1):
        u = np.inf
        for i in range(n):
            w = half[k, i] + beta[k, i] * x[k]
            if w < u:
                u = w
        y = x[k] + 2.0 * ds[k] * u
        y = y if y > 0.0 else 0.0
        x[k + 1] = y if y < mvc[k + 1] else mvc[k + 1]
    x[K - 1] = 0.0
    for k in range(K - 2, -1, -1):
        u = -np.inf
        for i in range(n):
            w = beta[k + 1, i] * x[k + 1] - half[k + 1, i]
            if w > u:
                u = w
        y = x[k + 1] - 2.0 * ds[k] * u
        y = y if y > 0.0 else 0.0
        x[k] = y if y < x[k] else x[k]
