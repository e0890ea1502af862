"""The conditioning ratio r = σ_min/σ_max of a chain's Jacobian and its gradient, in one pass."""

from __future__ import annotations

import numpy as np
from numba import njit

from .chain import fk_into
from .jacobian_derivative import bilinear_dj_into, revolute_mask
from .linalg import svd_into


@njit(cache=True)
def sigma_ratio_gradient_into(q, chain, grad):
    """r = σ_min(J)/σ_max(J) at ``q`` and ∇r into ``grad`` (n,) [1/rad]; returns r.

    With J = U Σ Vᵀ (:func:`.linalg.svd_into`), p = min(6, n) − 1 and simple σ_min, σ_max,
    ∂σ/∂q_k = uᵀ(∂J/∂q_k)v for each singular triple, so

        ∂r/∂q_k = (u_minᵀ ∂_kJ v_min · σ_max − σ_min · u_maxᵀ ∂_kJ v_max) / σ_max²

    (the conditioning guard's formula, :mod:`pnskit.avoidance.guard`), with uᵀ∂_kJ v from J
    alone (:func:`.jacobian_derivative.bilinear_dj_into`). Where σ_min is a multiple singular
    value the gradient uses the pair the SVD returns (as the guard documents). J = 0 gives
    r = 0 and ∇r = 0.
    """
    n = q.shape[0]
    J = np.empty((6, n))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    fk_into(q, chain, J, pos, rot)
    U = np.empty((6, 6))
    s = np.empty(min(6, n))
    V = np.empty((n, n))
    svd_into(J, True, U, s, V)
    p = min(6, n) - 1
    smax = s[0]
    if not smax > 0.0:
        grad[:] = 0.0
        return 0.0
    smin = s[p]
    rev = revolute_mask(chain, n)
    g_min = np.empty(n)
    g_max = np.empty(n)
    bilinear_dj_into(J, np.ascontiguousarray(U[:, p]), np.ascontiguousarray(V[:, p]), rev, g_min)
    bilinear_dj_into(J, np.ascontiguousarray(U[:, 0]), np.ascontiguousarray(V[:, 0]), rev, g_max)
    inv2 = 1.0 / (smax * smax)
    for k in range(n):
        grad[k] = (g_min[k] * smax - smin * g_max[k]) * inv2
    return smin / smax
