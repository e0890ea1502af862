"""∂J/∂q_k of a serial chain from J itself (geometric Jacobian derivative), and its bilinear form.

J is the LOCAL_WORLD_ALIGNED Jacobian of eq. (1) at the frame point p (linear rows first,
:func:`.chain.fk_core`). With â_i the world axis and o_i the origin of joint i, a revolute
column is J_i = [â_i × (p − o_i); â_i], a prismatic one J_i = [â_i; 0], and ∂p/∂q_k = J^lin_k.
Differentiating (joints numbered along the chain, which is the order of q):

* i > k (joint i distal to k): a revolute k rotates the distal chain about â_k, so
  ∂J_i/∂q_k = [â_k × J^lin_i; â_k × J^ang_i]; a prismatic k only translates it: 0;
* i ≤ k: only p moves, so ∂J_i/∂q_k = [â_i × J^lin_k; 0] for a revolute i, 0 for a prismatic i.

For left / right vectors u = [u_l; u_a] ∈ ℝ⁶ and w ∈ ℝⁿ this gives

    uᵀ(∂J/∂q_k)w = [k rev] â_k · Σ_{i>k} w_i c_i + J^lin_k · (u_l × Σ_{i≤k, i rev} w_i â_i),
    c_i = J^lin_i × u_l + J^ang_i × u_a,

one suffix and one prefix sum: O(n) per vector w (:func:`bilinear_dj_into`). Units follow J
(∂J^lin/∂q in m/rad², ∂J^ang/∂q in 1/rad). Checked against Pinocchio's kinematic Hessian and
central differences in the tests.

Public entry: :func:`jacobian_derivative_into` (J and the tensor ∂J/∂q_k). The bilinear form is
shared with :mod:`.rank_projection` and :mod:`.conditioning`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .chain import fk_into


@njit(cache=True)
def bilinear_dj_into(J, u, w, revolute, out):
    """``out[k] = uᵀ (∂J/∂q_k) w`` for k < n (module docstring): J (6, n), u (6,), w (n,),
    ``revolute`` (n,) bool; O(n)."""
    n = J.shape[1]
    # suffix sum S = Σ_{i>k} w_i c_i, built from the distal end
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for k in range(n - 1, -1, -1):
        if revolute[k]:
            out[k] = J[3, k] * sx + J[4, k] * sy + J[5, k] * sz
        else:
            out[k] = 0.0
        wk = w[k]
        # c_k = J^lin_k × u_l + J^ang_k × u_a
        cx = J[1, k] * u[2] - J[2, k] * u[1] + J[4, k] * u[5] - J[5, k] * u[4]
        cy = J[2, k] * u[0] - J[0, k] * u[2] + J[5, k] * u[3] - J[3, k] * u[5]
        cz = J[0, k] * u[1] - J[1, k] * u[0] + J[3, k] * u[4] - J[4, k] * u[3]
        sx += wk * cx
        sy += wk * cy
        sz += wk * cz
    # prefix sum A = Σ_{i≤k, rev} w_i â_i; term J^lin_k · (u_l × A)
    ax = 0.0
    ay = 0.0
    az = 0.0
    for k in range(n):
        if revolute[k]:
            ax += w[k] * J[3, k]
            ay += w[k] * J[4, k]
            az += w[k] * J[5, k]
        bx = u[1] * az - u[2] * ay
        by = u[2] * ax - u[0] * az
        bz = u[0] * ay - u[1] * ax
        out[k] += J[0, k] * bx + J[1, k] * by + J[2, k] * bz


@njit(cache=True)
def jacobian_derivative_from_j(J, revolute, dJ):
    """``dJ[k] = ∂J/∂q_k`` (n, 6, n) from J (6, n) (module docstring)."""
    n = J.shape[1]
    for k in range(n):
        for r in range(6):
            for i in range(n):
                dJ[k, r, i] = 0.0
        lx = J[0, k]
        ly = J[1, k]
        lz = J[2, k]
        for i in range(n):
            if i > k:
                if not revolute[k]:
                    continue
                ax = J[3, k]
                ay = J[4, k]
                az = J[5, k]
                # â_k × J^lin_i and â_k × J^ang_i
                dJ[k, 0, i] = ay * J[2, i] - az * J[1, i]
                dJ[k, 1, i] = az * J[0, i] - ax * J[2, i]
                dJ[k, 2, i] = ax * J[1, i] - ay * J[0, i]
                dJ[k, 3, i] = ay * J[5, i] - az * J[4, i]
                dJ[k, 4, i] = az * J[3, i] - ax * J[5, i]
                dJ[k, 5, i] = ax * J[4, i] - ay * J[3, i]
            elif revolute[i]:
                # â_i × J^lin_k
                dJ[k, 0, i] = J[4, i] * lz - J[5, i] * ly
                dJ[k, 1, i] = J[5, i] * lx - J[3, i] * lz
                dJ[k, 2, i] = J[3, i] * ly - J[4, i] * lx


@njit(cache=True)
def revolute_mask(chain, n):
    """(n,) bool: which columns of the chain's Jacobian belong to revolute joints (joints beyond
    the frame's parent count as revolute: their columns are zero, so are their derivatives)."""
    rev = np.ones(n, dtype=np.bool_)
    for k in range(chain.shape[0] - 1):
        rev[int(chain[k, 34])] = chain[k, 33] == 0.0
    return rev


@njit(cache=True)
def jacobian_derivative_into(q, chain, J, dJ):
    """J(q) (6, n) of eq. (1) and ``dJ[k] = ∂J/∂q_k`` (n, 6, n) of a serial chain (flat layout of
    :mod:`.chain`), LOCAL_WORLD_ALIGNED at the frame point, linear rows first [m/rad², 1/rad]."""
    pos = np.empty(3)
    rot = np.empty((3, 3))
    fk_into(q, chain, J, pos, rot)
    jacobian_derivative_from_j(J, revolute_mask(chain, q.shape[0]), dJ)
