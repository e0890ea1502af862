"""One tick of a straight joint-path reference (:class:`pnskit.control.reference.JointPath`) in one call.

The reference ``q(τ) = q_a + u(τ) Δ`` with the quintic ``u(τ) = 10x³ − 15x⁴ + 6x⁵``, ``x = τ/T``
clamped to [0, 1], gives at its time τ, for the measured configuration q and E's placement
``(p, R)``:

* the feed-forward twist of E, ``ẋ_ff = J(q(τ)) u̇(τ) Δ``, plus the position part of the feedback
  ``K (p_d − p)`` (``p_d`` E's position at q(τ)); the orientation part ``K log(R_d Rᵀ)`` is left to
  the caller (Pinocchio's ``log3`` of the ``R_d Rᵀ`` written here), so that the twist is the one
  :meth:`~pnskit.control.reference.JointPath.command_at` computes, bit for bit;
* the joint path to track: ``u̇(τ) Δ`` and the feedback ``K (q(τ) − q)``.

The arithmetic is that of the Python reference, operation by operation (``@`` for its products:
the same BLAS calls as numpy's; the quintic stays in Python), so the values are identical.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .chain import fk_into

__all__ = ["joint_path_sample_into", "joint_path_state_sample_into", "sample_layout"]


def sample_layout(m: int) -> dict[str, slice]:
    """The slices of :func:`joint_path_sample_into`'s output buffer for an arm of ``m`` joints
    (``size``: its length)."""
    names = (("xdot", 6), ("p_d", 3), ("rotation_error", 9), ("qdot_ref", m), ("correction", m))
    out, o = {}, 0
    for name, n in names:
        out[name] = slice(o, o + n)
        o += n
    out["size"] = slice(o, o)
    return out


@njit(cache=True)
def joint_path_sample_into(s, ds, q_start, delta, gain, chain, q, position, rotation, out):
    """The tick of the module doc at the path parameter ``s = u(τ)`` and its rate ``ds = u̇(τ)``
    [1/s] (the caller's quintic: Python's ``**`` is C's ``pow``, which LLVM would fold into
    products that round differently), written into ``out`` (:func:`sample_layout`):
    ``ẋ_ff + K[(p_d − p); 0]`` (6), ``p_d`` (3), ``R_d Rᵀ`` row-major (9), ``u̇ Δ`` (m) and
    ``K (q(τ) − q)`` (m). ``chain``: the compiled chain of E (:class:`~.chain_kernel.ChainKernel`).
    No division or root of its own."""
    _sample(s, ds, q_start, delta, gain, chain, q, position, rotation, out)


@njit(cache=True)
def joint_path_state_sample_into(s, ds, q_start, delta, gain, chain, q, J, position, rotation, out):
    """:func:`joint_path_sample_into` with E's kinematics at ``q`` computed first, in the same call:
    ``J`` (6, m), ``position`` (3,) and ``rotation`` (3, 3) are written (as
    :func:`~.chain.chain_kinematics` computes them) and the tick is taken at that placement."""
    fk_into(q, chain, J, position, rotation)
    _sample(s, ds, q_start, delta, gain, chain, q, position, rotation, out)


@njit(cache=True, inline="always")
def _sample(s, ds, q_start, delta, gain, chain, q, position, rotation, out):
    m = q_start.shape[0]
    q_t = np.empty(m)
    v = np.empty(m)
    for i in range(m):
        q_t[i] = q_start[i] + s * delta[i]
        v[i] = ds * delta[i]
    J = np.empty((6, m))
    p_d = np.empty(3)
    R_d = np.empty((3, 3))
    fk_into(q_t, chain, J, p_d, R_d)
    xdot = J @ v
    E = R_d @ rotation.T
    for i in range(3):
        out[i] = xdot[i] + gain * (p_d[i] - position[i]) if gain != 0.0 else xdot[i]
        out[3 + i] = xdot[3 + i]
        out[6 + i] = p_d[i]
        for j in range(3):
            out[9 + 3 * i + j] = E[i, j]
    o = 18
    for i in range(m):
        out[o + i] = v[i]
        out[o + m + i] = gain * (q_t[i] - q[i])
