"""One PNS step's numerics in one compiled call: chain Jacobian + frame placement + PNS core into one buffer.

(σ_mod > 0 before q̇_p divides by it: :func:`.pns_core.pns_into`.)
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .buffers import matrix_at, vector_at
from .chain import chain_jacobian, fk_into
from .pns_core import pns_core, pns_into


def step_layout(m: int, n: int = 6) -> dict[str, tuple[int, tuple[int, ...]]]:
    """Layout of the flat buffer of :func:`chain_step_into`: name → (offset, shape).

    Entries (in order): ``J`` (n, m), ``pos`` (3,), ``rot`` (3, 3), ``U`` (n, n), ``s`` (p,),
    ``V`` (m, m), ``smod`` (p,), ``mask`` (p,) as 0.0/1.0, ``sc`` (1,), ``ux`` (p,),
    ``qdot_p`` (m,), ``t`` (k,), ``qdot_unc`` (m,), ``H`` (k, k), ``g`` (k,); ``size`` gives
    the total length (``(size, ())``).
    """
    p = min(n, m)
    k = m - p
    shapes = [("J", (n, m)), ("pos", (3,)), ("rot", (3, 3)), ("U", (n, n)), ("s", (p,)), ("V", (m, m)),
              ("smod", (p,)), ("mask", (p,)), ("sc", (1,)), ("ux", (p,)), ("qdot_p", (m,)), ("t", (k,)),
              ("qdot_unc", (m,)), ("H", (k, k)), ("g", (k,))]
    out: dict[str, tuple[int, tuple[int, ...]]] = {}
    off = 0
    for name, shape in shapes:
        out[name] = (off, shape)
        off += int(np.prod(shape))
    out["size"] = (off, ())
    return out


class StepBuffer:
    """A reusable :func:`chain_step_into` buffer with named views, made once per solver.

    Attributes (views into ``buf``, overwritten by every step — copy what must outlive it):
    ``J`` (n, m), ``pos`` (3,), ``rot`` (3, 3), ``U`` (n, n), ``s`` (p,), ``V`` (m, m),
    ``N`` (m, k) = ``V[:, p:]``, ``smod`` (p,), ``mask`` (p,) 0.0/1.0, ``sc`` (1,), ``ux`` (p,),
    ``qdot_p`` (m,), ``t`` (k,), ``qdot_unc`` (m,), ``H`` (k, k), ``g`` (k,).
    """

    __slots__ = ("H", "J", "N", "U", "V", "buf", "g", "m", "mask", "n", "pos", "qdot_p", "qdot_unc", "rot", "s",
                 "sc", "smod", "t", "ux")

    def __init__(self, m: int, n: int = 6) -> None:
        layout = step_layout(m, n)
        self.m, self.n = int(m), int(n)
        self.buf = np.zeros(layout["size"][0])
        for name, (off, shape) in layout.items():
            if name != "size":
                setattr(self, name, self.buf[off:off + int(np.prod(shape))].reshape(shape))
        self.N = self.buf[layout["V"][0]:][: m * m].reshape(m, m)[:, min(n, m):]


@njit(cache=True)
def buffer_views(out, m):
    """The named views of a buffer laid out as :func:`step_layout` (n = 6) for m joints:
    ``(J, pos, rot, U, s, V, smod, mask, σ_crit's index, ux, qdot_p, t, qdot_unc, H, g)`` (the mask as 0/1 floats)."""
    n = 6
    p = min(n, m)
    k = m - p
    J, o = matrix_at(out, 0, n, m)
    pos, o = vector_at(out, o, 3)
    rot, o = matrix_at(out, o, 3, 3)
    U, o = matrix_at(out, o, n, n)
    s, o = vector_at(out, o, p)
    V, o = matrix_at(out, o, m, m)
    smod, o = vector_at(out, o, p)
    maskf, o = vector_at(out, o, p)
    sco = o
    ux, o = vector_at(out, o + 1, p)
    qp, o = vector_at(out, o, m)
    t, o = vector_at(out, o, k)
    qu, o = vector_at(out, o, m)
    H, o = matrix_at(out, o, k, k)
    g, o = vector_at(out, o, k)
    return J, pos, rot, U, s, V, smod, maskf, sco, ux, qp, t, qu, H, g


@njit(cache=True)
def buffer_size(m):
    """The length of a :func:`step_layout` buffer (n = 6) for m joints."""
    p = min(6, m)
    k = m - p
    return 6 * m + 12 + 36 + 4 * p + m * m + 1 + 2 * m + 2 * k + k * k


@njit(cache=True)
def _pns_buffer(m, xdot, epsilon, sigma_floor, zr, weights, unit, out, chain, use_chain, q):
    """The body of :func:`chain_step_into` and :func:`pns_buffer_into`: views of ``out``
    (layout :func:`step_layout`, n = 6), the chain's kinematics into them if ``use_chain``
    (else J is already in ``out``), then :func:`pns_into`. Returns σ_crit."""
    p = min(6, m)
    J, pos, rot, U, s, V, smod, maskf, sco, ux, qp, t, qu, H, g = buffer_views(out, m)
    if use_chain:
        fk_into(q, chain, J, pos, rot)
    mask = np.empty(p, np.bool_)
    sc = pns_into(J, xdot, epsilon, sigma_floor, zr, weights, unit, U, s, V, smod, mask, ux, qp, t, qu, H, g)
    for a in range(p):
        maskf[a] = 1.0 if mask[a] else 0.0
    out[sco] = sc
    return sc


@njit(cache=True)
def chain_step_into(q, chain, xdot, epsilon, sigma_floor, zr, weights, unit, out):
    """Jacobian, frame placement and :func:`pns_core` in one compiled call, into ``out``.

    ``out``: float64 (size,) laid out as :func:`step_layout` (n = 6). Returns σ_crit.
    Nothing is allocated on the Python side but ``out`` (reuse it, or allocate one per step
    if the views must outlive the step).
    """
    return _pns_buffer(q.shape[0], xdot, epsilon, sigma_floor, zr, weights, unit, out, chain, True, q)


@njit(cache=True)
def pns_buffer_into(J, xdot, epsilon, sigma_floor, zr, weights, unit, out):
    """:func:`pns_core` for a given Jacobian J (6 × m) into ``out`` (layout :func:`step_layout`;
    J is copied into its slot, ``pos``/``rot`` are left as they are). Returns σ_crit."""
    n, m = J.shape
    for i in range(n):
        for j in range(m):
            out[i * m + j] = J[i, j]
    empty_chain = np.zeros((1, 1))
    return _pns_buffer(m, xdot, epsilon, sigma_floor, zr, weights, unit, out, empty_chain, False, xdot[:0])


def chain_step_core(q, chain, xdot, epsilon, sigma_floor, zr, weights, unit):
    """Jacobian + :func:`pns_core`: ``(J, U, s, V, smod, mask, sc, ux, qdot_p, t, qdot_unc, H, g)``
    (conventions of :func:`pns_core`). Two compiled calls and 13 boxed arrays: convenient; the
    fast path is :func:`chain_step_into` (one compiled call, one buffer)."""
    J = chain_jacobian(q, chain)
    return (J,) + pns_core(J, xdot, epsilon, sigma_floor, zr, weights, unit)


