"""A dense strictly convex QP by the dual active-set method of Goldfarb and Idnani (compiled).

    min ½ xᵀ H x + gᵀ x    s.t.   C_i x = b_i  (i < meq),    C_i x ≥ b_i  (i ≥ meq),

with H symmetric positive definite (n × n, n ≲ 20) and C (q × n, q ≲ 80). This is the QP of
one control step (:mod:`pnskit.pns.step_qp`), solved here rather than by a library because

* it runs inside the 1 kHz loop: one compiled call of a few µs, no Python objects, no
  allocation beyond a few small arrays — a library call through Python costs 10–50 µs of
  overhead alone (measured in ``benchmarks/bench_step_qp.py`` against ProxQP and DAQP);
* the dual method starts at the *unconstrained* optimum ``x₀ = −H⁻¹g`` — for the step QP that
  is the paper's closed-form PNS solution — and adds only the constraints it violates, so a
  step where nothing binds costs one Cholesky factorisation and zero iterations;
* it terminates finitely (each iteration adds or drops one constraint and the dual objective
  increases strictly, Goldfarb & Idnani 1983, Thm. 2), needs no tolerance-driven stopping
  rule, no warm start and keeps no state between calls: identical inputs give bit-identical
  outputs. The iteration cap (``max_iter``) is a guard against rounding-induced cycling;
  reaching it is reported (status 2) and counted by the tests, never silent.

The implementation follows the numerically stable form of the method (Goldfarb & Idnani,
Math. Programming 27, 1983; as in Berwin Turlach's quadprog and Di Gaspero's eiquadprog):
``J = L⁻ᵀ Q`` and the upper-triangular ``R`` of the active constraint normals are updated by
Givens rotations when a constraint is added or dropped.

Infeasibility (status 1) is detected when a violated constraint can be neither reached in the
primal (its normal lies in the span of the active ones) nor made active by a dual step. The
caller relaxes its lower-priority rows with slack variables and solves again.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .linalg import cholesky_shifted_into

__all__ = ["QP_OPTIMAL", "QP_INFEASIBLE", "QP_ITERATION_CAP", "QP_NOT_CONVEX", "active_set_qp"]

QP_OPTIMAL = 0
QP_INFEASIBLE = 1
QP_ITERATION_CAP = 2
QP_NOT_CONVEX = 3

_EPS = float(np.finfo(float).eps)
_INF = math.inf


@njit(cache=True)
def _init_unconstrained(L, g, J, x):
    """``J = L⁻ᵀ`` (upper triangular) and the unconstrained optimum ``x = −H⁻¹ g``."""
    n = L.shape[0]
    # J = (Lᵀ)⁻¹: solve Lᵀ J = I column by column (J upper triangular)
    for c in range(n):
        for i in range(n - 1, -1, -1):
            acc = 1.0 if i == c else 0.0
            for k in range(i + 1, n):
                acc -= L[k, i] * J[k, c]
            J[i, c] = acc / L[i, i]
    # x = −J Jᵀ g
    y = np.empty(n)
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += J[k, i] * g[k]
        y[i] = acc
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += J[i, k] * y[k]
        x[i] = -acc


@njit(cache=True)
def _step_directions(J, R, normal, iq, d, z, r):
    """``d = Jᵀ n``; primal direction ``z = J₂ d₂`` (columns ≥ iq); dual ``r = R⁻¹ d₁`` (first iq).

    Returns False (r not written in full) when a diagonal entry of R is zero: by construction
    unreachable (a column joins R only with |R_ii| > ε‖R‖, :func:`_add_constraint`, and the
    rotations of :func:`_delete_constraint` keep the triangle non-singular), so this is a guard
    against rounding, never a division by zero; the callers report the solve infeasible."""
    n = J.shape[0]
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += J[k, i] * normal[k]
        d[i] = acc
    for i in range(n):
        acc = 0.0
        for k in range(iq, n):
            acc += J[i, k] * d[k]
        z[i] = acc
    for i in range(iq - 1, -1, -1):
        acc = d[i]
        for k in range(i + 1, iq):
            acc -= R[i, k] * r[k]
        if R[i, i] == 0.0:
            return False
        r[i] = acc / R[i, i]
    return True


@njit(cache=True)
def _add_constraint(R, J, d, iq, r_norm):
    """Givens rotations zero ``d[iq+1:]`` (applied to J's columns); R gains column iq.

    Returns ``(ok, r_norm)``; ``ok`` is False when the new normal is (numerically) dependent on
    the active ones."""
    n = J.shape[0]
    for j in range(n - 1, iq, -1):
        cc = d[j - 1]
        ss = d[j]
        h = math.hypot(cc, ss)
        if h == 0.0:
            continue
        d[j] = 0.0
        ss = ss / h
        cc = cc / h
        if cc < 0.0:
            cc = -cc
            ss = -ss
            d[j - 1] = -h
        else:
            d[j - 1] = h
        xny = ss / (1.0 + cc)
        for k in range(n):
            t1 = J[k, j - 1]
            t2 = J[k, j]
            J[k, j - 1] = t1 * cc + t2 * ss
            J[k, j] = xny * (t1 + J[k, j - 1]) - t2
    for i in range(iq + 1):
        R[i, iq] = d[i]
    if abs(d[iq]) <= _EPS * r_norm:
        return False, r_norm
    return True, max(r_norm, abs(d[iq]))


@njit(cache=True)
def _delete_constraint(R, J, active, u, meq, iq, drop):
    """Remove constraint ``drop`` from the active set (positions ≥ meq); restore R's triangle
    by Givens rotations (applied to J's columns too). Returns the new ``iq``."""
    qq = -1
    for i in range(meq, iq):
        if active[i] == drop:
            qq = i
            break
    if qq < 0:
        return iq
    _shift_out(R, active, u, J.shape[0], qq, iq)
    iq -= 1
    if iq > 0:
        _restore_triangle(R, J, qq, iq)
    return iq


@njit(cache=True)
def _shift_out(R, active, u, n, qq, iq):
    """Active position ``qq`` removed: the later ones (and R's columns) move one to the left."""
    for i in range(qq, iq - 1):
        active[i] = active[i + 1]
        u[i] = u[i + 1]
        for j in range(n):
            R[j, i] = R[j, i + 1]
    active[iq - 1] = active[iq]
    u[iq - 1] = u[iq]
    active[iq] = -1
    u[iq] = 0.0
    for j in range(iq):
        R[j, iq - 1] = 0.0


@njit(cache=True)
def _restore_triangle(R, J, qq, iq):
    """Givens rotations on rows j, j+1 of R (columns j, j+1 of J) for j = qq … iq−1: R upper
    triangular again after a column was removed (no division by a zero norm: such a pair is skipped)."""
    n = J.shape[0]
    for j in range(qq, iq):
        cc = R[j, j]
        ss = R[j + 1, j]
        h = math.hypot(cc, ss)
        if h == 0.0:
            continue
        cc = cc / h
        ss = ss / h
        R[j + 1, j] = 0.0
        if cc < 0.0:
            R[j, j] = -h
            cc = -cc
            ss = -ss
        else:
            R[j, j] = h
        xny = ss / (1.0 + cc)
        for k in range(j + 1, iq):
            t1 = R[j, k]
            t2 = R[j + 1, k]
            R[j, k] = t1 * cc + t2 * ss
            R[j + 1, k] = xny * (t1 + R[j, k]) - t2
        for k in range(n):
            t1 = J[k, j]
            t2 = J[k, j + 1]
            J[k, j] = t1 * cc + t2 * ss
            J[k, j + 1] = xny * (J[k, j] + t1) - t2


@njit(cache=True)
def _dot_row(C, i, x):
    acc = 0.0
    for k in range(x.shape[0]):
        acc += C[i, k] * x[k]
    return acc


@njit(cache=True)
def _add_equalities(C, b, meq, J, R, x, u, active, is_active, d, z, r, r_norm):
    """Phase 1: the equality rows, one full step each. A row numerically dependent on the ones
    already active is skipped when it holds (``0 = 0``: e.g. a task row in a lost direction) and
    makes the problem infeasible otherwise. Returns ``(iq, r_norm, ok)``."""
    n = J.shape[0]
    iq = 0
    for i in range(meq):
        normal = C[i]
        if not _step_directions(J, R, normal, iq, d, z, r):
            return iq, r_norm, False
        zn = 0.0
        zz = 0.0
        for k in range(n):
            zn += z[k] * normal[k]
            zz += z[k] * z[k]
        residual = b[i] - _dot_row(C, i, x)
        scale = 0.0
        for k in range(n):
            scale += normal[k] * normal[k]
        scale = math.sqrt(scale)
        if _in_active_span(zn, zz, scale, r_norm):
            # the normal lies in the span of the active ones: consistent or contradictory
            if abs(residual) <= 1e-9 * (scale * (1.0 + _max_abs(x)) + abs(b[i])):
                continue
            return iq, r_norm, False
        t2 = residual / zn  # zn > 0: _in_active_span
        for k in range(n):
            x[k] += t2 * z[k]
        u[iq] = t2
        for k in range(iq):
            u[k] -= t2 * r[k]
        active[iq] = i
        ok, r_norm = _add_constraint(R, J, d, iq, r_norm)
        if not ok:
            return iq, r_norm, False
        is_active[i] = True
        iq += 1
    return iq, r_norm, True


@njit(cache=True)
def _in_active_span(zn, zz, scale, r_norm):
    """Whether the normal n (‖n‖ = ``scale``) lies numerically in the span of the active normals,
    so that no primal step along ``z = J₂J₂ᵀn`` reaches it: ``zz = ‖z‖²`` at rounding level, or
    ``zn = nᵀz = ‖J₂ᵀn‖²`` (≥ 0 in exact arithmetic) not above ``1e-13 ‖n‖‖z‖`` (n and z
    orthogonal to rounding: cos∠(n, z) ≤ 1e-13). The second test is needed: z can be rounding
    noise above the first test's absolute level while nᵀz is 0 or negative — then ``−s/zn`` would
    divide by zero or step backwards. Where both tests pass, ``zn > 0`` and the primal step
    ``|s|‖z‖/zn < 1e13 |s|/‖n‖`` is finite."""
    return zz <= _EPS * _EPS * max(1.0, r_norm) or not zn > 1e-13 * scale * math.sqrt(zz)


@njit(cache=True)
def _max_abs(x):
    out = 0.0
    for k in range(x.shape[0]):
        out = max(out, abs(x[k]))
    return out


@njit(cache=True)
def _most_violated(C, b, x, meq, is_active, excluded, s, tol):
    """Index of the most violated inactive inequality (``C_i x − b_i < −tol_i``), or −1."""
    best = 0.0
    ip = -1
    for i in range(meq, C.shape[0]):
        si = _dot_row(C, i, x) - b[i]
        s[i] = si
        if not is_active[i] and not excluded[i] and si < -tol[i] and si < best:
            best = si
            ip = i
    return ip


@njit(cache=True)
def _dual_ratio(u, r, active, meq, iq):
    """Largest dual step keeping the active inequalities' multipliers ≥ 0: ``(t1, blocking row)``."""
    t1 = _INF
    drop = -1
    for k in range(meq, iq):
        if r[k] > 0.0:
            ratio = u[k] / r[k]
            if ratio < t1:
                t1 = ratio
                drop = active[k]
    return t1, drop


@njit(cache=True)
def _full_step_taken(R, J, d, iq, r_norm, ip, is_active, excluded, u, active):
    """After a full primal step onto row ``ip``: add it to the active set. Returns ``(iq, r_norm)``."""
    ok, r_norm = _add_constraint(R, J, d, iq, r_norm)
    if ok:
        is_active[ip] = True
        return iq + 1, r_norm
    # degenerate: the row is numerically dependent on the active set (and met now)
    excluded[ip] = True
    u[iq] = 0.0
    active[iq] = -1
    return iq, r_norm


@njit(cache=True)
def _enforce(C, b, meq, ip, J, R, x, u, active, is_active, excluded, s, d, z, r, iq, r_norm, it, max_iter):
    """Steps 2a–2c of the method for the violated row ``ip``: primal and dual steps, dropping
    blocking rows, until ``ip`` is active. Returns ``(status, iq, r_norm, it)``."""
    n = J.shape[0]
    normal = C[ip]
    scale = 0.0
    for k in range(n):
        scale += normal[k] * normal[k]
    scale = math.sqrt(scale)
    u[iq] = 0.0
    active[iq] = ip
    while True:
        if not _step_directions(J, R, normal, iq, d, z, r):
            return QP_INFEASIBLE, iq, r_norm, it
        t1, drop = _dual_ratio(u, r, active, meq, iq)
        zn = 0.0
        zz = 0.0
        for k in range(n):
            zn += z[k] * normal[k]
            zz += z[k] * z[k]
        # no primal step where n is (numerically) in the active span: a dual step only (zn may be 0)
        t2 = _INF if _in_active_span(zn, zz, scale, r_norm) else -s[ip] / zn
        t = min(t1, t2)
        if t >= _INF:
            return QP_INFEASIBLE, iq, r_norm, it
        if t2 < _INF:
            for k in range(n):
                x[k] += t * z[k]
        for k in range(iq):
            u[k] -= t * r[k]
        u[iq] += t
        if t == t2:
            iq, r_norm = _full_step_taken(R, J, d, iq, r_norm, ip, is_active, excluded, u, active)
            return QP_OPTIMAL, iq, r_norm, it
        # partial step (or dual step only): the blocking row leaves the active set
        is_active[drop] = False
        iq = _delete_constraint(R, J, active, u, meq, iq, drop)
        active[iq] = ip
        s[ip] = _dot_row(C, ip, x) - b[ip]
        it += 1
        if it >= max_iter:
            return QP_ITERATION_CAP, iq, r_norm, it


@njit(cache=True)
def _row_tolerances(C, b):
    """Violation tolerance per row, relative to the row's scale and |b|."""
    q, n = C.shape
    tol = np.empty(q)
    for i in range(q):
        nrm = 0.0
        for k in range(n):
            nrm += C[i, k] * C[i, k]
        tol[i] = 1e-12 * (math.sqrt(nrm) + abs(b[i]))
    return tol


@njit(cache=True)
def active_set_qp(H, g, C, b, meq, max_iter, x, lam):
    """Solve the QP of the module doc; ``x`` (n,) and the multipliers ``lam`` (q,) are written.

    Args:
        H: (n, n) symmetric positive definite (only read).
        g: (n,) linear term.
        C, b: (q, n) rows and (q,) right-hand sides; rows ``< meq`` are equalities.
        meq: number of equality rows (first in C).
        max_iter: cap on add/drop iterations (a guard; see the module doc).
        x: (n,) output, the minimiser. lam: (q,) output, ``λ ≥ 0`` for inequalities, with
            ``H x + g = Cᵀ λ`` at the optimum.

    Returns:
        ``(status, iterations)``: :data:`QP_OPTIMAL`, :data:`QP_INFEASIBLE` (``x`` is then the
        last iterate), :data:`QP_ITERATION_CAP` or :data:`QP_NOT_CONVEX` (H not positive definite).
    """
    n = H.shape[0]
    q = C.shape[0]
    L = np.zeros((n, n))
    lam[:] = 0.0
    if not cholesky_shifted_into(H, 0.0, L):  # L's upper triangle stays the zeros it starts as
        x[:] = 0.0
        return QP_NOT_CONVEX, 0
    J = np.zeros((n, n))
    _init_unconstrained(L, g, J, x)
    R = np.zeros((n, n))
    d = np.zeros(n)
    z = np.zeros(n)
    r = np.zeros(n + 1)
    u = np.zeros(n + 1)
    active = np.full(n + 1, -1, np.int64)
    is_active = np.zeros(q, np.bool_)
    excluded = np.zeros(q, np.bool_)
    s = np.zeros(q)
    tol = _row_tolerances(C, b)
    iq, r_norm, ok = _add_equalities(C, b, meq, J, R, x, u, active, is_active, d, z, r, 1.0)
    if not ok:
        return QP_INFEASIBLE, 0
    excluded[:meq] = True  # equalities are never candidates of the inequality loop
    it = 0
    status = QP_OPTIMAL
    ip = _most_violated(C, b, x, meq, is_active, excluded, s, tol)
    while ip >= 0 and status == QP_OPTIMAL:
        if it >= max_iter:
            status = QP_ITERATION_CAP
            break
        it += 1
        status, iq, r_norm, it = _enforce(C, b, meq, ip, J, R, x, u, active, is_active, excluded, s, d, z, r,
                                          iq, r_norm, it, max_iter)
        ip = _most_violated(C, b, x, meq, is_active, excluded, s, tol)
    for k in range(iq):
        if active[k] >= 0:
            lam[active[k]] = u[k]
    return status, it
