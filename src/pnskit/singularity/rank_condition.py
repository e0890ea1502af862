"""The smallest singular value of J and its derivative, analytically, for one configuration.

Used by the numerical membership test and the distance of a
:class:`~pnskit.singularity.singular_map.MapFamily` (the 1 kHz loop calls it),
so it avoids finite differences: the derivative of a column of the
LOCAL_WORLD_ALIGNED Jacobian J(q) at a point p (eq. 1, linear rows first) with
respect to joint k follows from J itself. With a_k the world axis of joint k,
J_i = [a_i × (p − o_i); a_i] for a revolute joint and [a_i; 0] for a prismatic
one, and with ∂p/∂q_k = J^lin_k:

* i > k (joint i distal to k): a revolute k rotates the distal chain, so
  ∂J_i/∂q_k = [a_k × J^lin_i; a_k × J^ang_i]; a prismatic k only translates
  it: ∂J_i/∂q_k = 0;
* i ≤ k: only p moves, so ∂J_i/∂q_k = [a_i × J^lin_k; 0] for a revolute i, 0 for a prismatic i.

For left / right vectors u = [u_l; u_a] ∈ ℝ⁶, w ∈ ℝⁿ the bilinear form
uᵀ(∂J/∂q_k)w is then

    a_k · Σ_{i>k} w_i (J^lin_i × u_l + J^ang_i × u_a)  +  J^lin_k · (u_l × Σ_{i≤k, rev} w_i a_i),

i.e. (K w)_k with one n × n kernel K_ki = [i > k] a_k·c_i + [i ≤ k, i revolute] J^lin_k·(u_l × a_i),
c_i = J^lin_i × u_l + J^ang_i × u_a (a few small matrix products, no loop). With J = U Σ Vᵀ and a simple σ_min > 0,
∂σ_min/∂q_k = u_minᵀ (∂J/∂q_k) v_min (u_min, v_min the singular vectors of σ_min).
The units follow J: σ in m/rad for a purely linear direction, the gradient in
(m/rad)/rad.
"""

from __future__ import annotations

import numpy as np

__all__ = ["bilinear_dJ", "sigma_min_and_gradient"]


def bilinear_dJ(J: np.ndarray, u: np.ndarray, W: np.ndarray, revolute: np.ndarray) -> np.ndarray:
    """``G[j, k] = uᵀ (∂J/∂q_k) W[:, j]`` for a 6 × n Jacobian ``J`` (see module docstring).

    Args:
        J: (6, n) LOCAL_WORLD_ALIGNED Jacobian at the frame point [linear rows in m/rad].
        u: (6,) left vector.
        W: (n, m) right vectors (or (n,) for one).
        revolute: (n,) bool, which joints are revolute.

    Returns:
        (m, n) array (or (n,) when ``W`` is 1-D).
    """
    one = W.ndim == 1
    W2 = W[:, None] if one else W  # (n, m)
    Jl, Ja = J[:3].T, J[3:].T  # (n, 3) rows: J^lin_i, J^ang_i
    Kl = _skew(u[:3])
    c = Jl @ Kl + Ja @ _skew(u[3:])  # c_i = J^lin_i × u_l + J^ang_i × u_a  (x × b = x @ [b]×)
    # A_k = Σ_{i>k} w_i a_k·c_i and B_k = Σ_{i≤k, rev i} w_i J^lin_k·(u_l × a_i), as one (n × n) kernel
    upper, lower = _masks(revolute)
    K = (Ja @ c.T) * upper + (Jl @ (Ja @ Kl.T).T) * lower
    G = (K @ W2).T
    return G[0] if one else G


_MASKS: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}


def _masks(revolute: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(strict upper i > k, lower i ≤ k with joint i revolute) masks over (k, i), cached per joint kinds."""
    key = np.asarray(revolute, bool).tobytes()
    if key not in _MASKS:
        n = len(revolute)
        upper = np.triu(np.ones((n, n)), 1)
        lower = np.tril(np.ones((n, n))) * np.asarray(revolute, float)[None, :]
        _MASKS[key] = (upper, lower)
    return _MASKS[key]


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]× with [v]× x = v × x."""
    return np.array(((0.0, -v[2], v[1]), (v[2], 0.0, -v[0]), (-v[1], v[0], 0.0)))


def sigma_min_and_gradient(
    J: np.ndarray, revolute: np.ndarray
) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """σ_min, σ_max, ∂σ_min/∂q (n,), and U, S, Vᵀ of the full SVD of ``J`` (6 × n, n ≥ 6)."""
    U, S, Vt = np.linalg.svd(J)
    k = min(J.shape) - 1
    g = bilinear_dJ(J, U[:, k], Vt[k], revolute)
    return float(S[k]), float(S[0]), g, U, S, Vt
