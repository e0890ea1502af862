"""The QP of one control step, assembled and solved in one compiled call (:mod:`pnskit.pns.step_qp`).

Variables: the joint velocity ``q̇`` (m). Objective (all terms quadratic, one problem):

    ½ (q̇ − q̇_ref)ᵀ W (q̇ − q̇_ref)                criterion (6) about its optimum q̇_ref (W = B²)
  + ½ w_path  ‖(I − x̂x̂ᵀ) J q̇‖²                  path: the part of E's twist off the commanded direction
  + ½ w_speed (x̂ᵀ J q̇ − ‖ẋ‖)²                   speed: the time-scale s = x̂ᵀJq̇/‖ẋ‖ pulled to 1

(``x̂ = ẋ/‖ẋ‖``; for ẋ = 0 the path term is ``½ w_path ‖J q̇‖²``). Constraints: the box
``lo ≤ q̇ ≤ hi`` and the rows ``l ≤ A q̇ ≤ u`` (``l = u``: an equality).

Priorities are carried by the weights (w_path ≫ w_speed ≫ 1: off the path is worse than slow,
slow is worse than away from the preference) and by slack: when the rows contradict the box
(the dual method reports infeasibility), the rows from ``n_hard`` on get one slack variable
each, ``l_j ≤ A_j q̇ + σ_j``, ``A_j q̇ − σ_j ≤ u_j``, ``σ_j ≥ 0``, weighted far above the task;
if that is still infeasible (hard rows against the box) every row is relaxed. The box itself
is never relaxed: the caller builds it non-empty (:mod:`pnskit.pns.envelope`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .qp import QP_INFEASIBLE, QP_OPTIMAL, active_set_qp

__all__ = ["step_objective_into", "solve_step_qp", "INFO_SIZE"]

#: Length of the ``info`` array of :func:`solve_step_qp`: status, iterations, phase, max slack,
#: and one multiplier flag per row after that (see the function).
INFO_SIZE = 4


@njit(cache=True)
def step_objective_into(J, xdot, qdot_ref, w2, w_path, w_speed, H, g):
    """``H`` (m, m) and ``g`` (m,) of the objective of the module doc."""
    n, m = J.shape
    nx2 = 0.0
    for i in range(n):
        nx2 += xdot[i] * xdot[i]
    nx = math.sqrt(nx2)
    # T = w_path (I − x̂x̂ᵀ) + w_speed x̂x̂ᵀ ;  H = W + Jᵀ T J
    T = np.zeros((n, n))
    for i in range(n):
        T[i, i] = w_path
    if nx > 0.0:
        c = (w_speed - w_path) / nx2
        for i in range(n):
            for k in range(n):
                T[i, k] += c * xdot[i] * xdot[k]
    TJ = np.zeros((n, m))
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for k in range(n):
                acc += T[i, k] * J[k, j]
            TJ[i, j] = acc
    for a in range(m):
        for b in range(a, m):
            acc = 0.0
            for k in range(n):
                acc += J[k, a] * TJ[k, b]
            if a == b:
                acc += w2[a]
            H[a, b] = acc
            H[b, a] = acc
    # g = −W q̇_ref − w_speed ‖ẋ‖ Jᵀ x̂ = −W q̇_ref − w_speed Jᵀ ẋ
    for j in range(m):
        acc = 0.0
        for k in range(n):
            acc += J[k, j] * xdot[k]
        g[j] = -w2[j] * qdot_ref[j] - w_speed * acc


@njit(cache=True)
def _fill(C, b, r, coef, nvar, rhs, col0, slack_col):
    """Row r of C: ``coef`` on the first len(coef) variables (+1 on ``slack_col`` if ≥ 0)."""
    for k in range(nvar):
        C[r, k] = 0.0
    for k in range(coef.shape[0]):
        C[r, col0 + k] = coef[k]
    if slack_col >= 0:
        C[r, slack_col] = 1.0
    b[r] = rhs


@njit(cache=True)
def _constraints(lo, hi, A, l, u, relax_from, nvar, m):
    """Constraint rows ``C y ≥ b`` (equalities first) of the box and rows on ``y = (q̇, σ)``.

    Rows ``j ≥ relax_from`` get slack column ``m + (j − relax_from)`` (relaxed rows are never
    equalities: ``|A_j q̇ − b_j| ≤ σ_j``); ``σ ≥ 0`` rows are appended. Returns (C, b, meq, owner)
    where ``owner[i]`` is the row index j of constraint i (−1 for box and slack bounds)."""
    n_rows = l.shape[0]
    neq = 0
    nin = 0
    for i in range(m):
        if lo[i] == hi[i]:
            neq += 1
        else:
            nin += (1 if math.isfinite(lo[i]) else 0) + (1 if math.isfinite(hi[i]) else 0)
    for j in range(n_rows):
        if l[j] == u[j] and j < relax_from:
            neq += 1
        else:
            nin += (1 if math.isfinite(l[j]) else 0) + (1 if math.isfinite(u[j]) else 0)
    n_slack = nvar - m
    total = neq + nin + n_slack
    C = np.zeros((total, nvar))
    b = np.zeros(total)
    owner = np.full(total, -1, np.int64)
    unit = np.ones(1)
    e = 0
    k = neq
    for i in range(m):
        if lo[i] == hi[i]:
            C[e, i] = 1.0
            b[e] = lo[i]
            e += 1
            continue
        if math.isfinite(lo[i]):
            C[k, i] = 1.0
            b[k] = lo[i]
            k += 1
        if math.isfinite(hi[i]):
            C[k, i] = -1.0
            b[k] = -hi[i]
            k += 1
    for j in range(n_rows):
        sc = m + (j - relax_from) if j >= relax_from else -1
        if l[j] == u[j] and sc < 0:
            _fill(C, b, e, A[j], nvar, l[j], 0, -1)
            owner[e] = j
            e += 1
            continue
        if math.isfinite(l[j]):
            _fill(C, b, k, A[j], nvar, l[j], 0, sc)
            owner[k] = j
            k += 1
        if math.isfinite(u[j]):
            _fill(C, b, k, -A[j], nvar, -u[j], 0, sc)
            owner[k] = j
            k += 1
    for s in range(n_slack):
        _fill(C, b, k, unit, nvar, 0.0, m + s, -1)
        k += 1
    return C, b, neq, owner


@njit(cache=True)
def _relaxed_objective(H, g, m, n_slack, w_slack):
    """H, g on y = (q̇, σ): ``blockdiag(H, w_slack I)``, ``(g, 0)``."""
    nv = m + n_slack
    Hy = np.zeros((nv, nv))
    gy = np.zeros(nv)
    for a in range(m):
        gy[a] = g[a]
        for c in range(m):
            Hy[a, c] = H[a, c]
    for s in range(n_slack):
        Hy[m + s, m + s] = w_slack
    return Hy, gy


@njit(cache=True)
def _solve_phase(H, g, lo, hi, A, l, u, relax_from, w_slack, max_iter, y):
    """One solve with the rows from ``relax_from`` relaxed (none when relax_from = len(l))."""
    m = H.shape[0]
    n_slack = l.shape[0] - relax_from
    if n_slack > 0:
        Hy, gy = _relaxed_objective(H, g, m, n_slack, w_slack)
    else:
        Hy, gy = H, g
    C, b, meq, owner = _constraints(lo, hi, A, l, u, relax_from, m + n_slack, m)
    lam = np.empty(C.shape[0])
    status, it = active_set_qp(Hy, gy, C, b, meq, max_iter, y, lam)
    return status, it, lam, owner


@njit(cache=True)
def solve_step_qp(H, g, lo, hi, A, l, u, n_hard, w_slack, max_iter, qdot, info, row_active):
    """Solve ``min ½q̇ᵀHq̇ + gᵀq̇`` over the box and rows, relaxing by priority (module doc).

    Args:
        H, g: the objective (:func:`step_objective_into`).
        lo, hi: (m,) the box, ``lo ≤ hi`` (never relaxed).
        A, l, u: (r, m), (r,), (r,) rows ``l ≤ A q̇ ≤ u``; rows ``< n_hard`` are relaxed only
            after all the others.
        w_slack: weight of the slack variables (far above the task's).
        max_iter: iteration cap per solve (a guard; see :mod:`.qp`).
        qdot: (m,) output. info: (:data:`INFO_SIZE`,) output: status (0 optimal, 1 infeasible,
            2 iteration cap, 3 not convex), total iterations, phase (0: rows held; 1: the soft
            rows relaxed; 2: every row relaxed), largest slack used.
        row_active: (r,) output, 1.0 where the row's multiplier is positive (it binds), 0 else.
    """
    m = H.shape[0]
    r = l.shape[0]
    y = np.empty(m + r)
    total = 0
    status = QP_INFEASIBLE
    lam = np.empty(0)
    owner = np.empty(0, np.int64)
    # phase 0: rows held; 1: the soft rows (≥ n_hard) relaxed; 2: every row relaxed
    stages = np.array([r, n_hard, 0])
    phase = 0
    for p in range(3):
        relax_from = stages[p]
        if (p == 1 and not 0 < n_hard < r) or (p == 2 and r == 0):
            continue  # nothing more to relax at this stage
        ys = y[: m + (r - relax_from)]
        status, it, lam, owner = _solve_phase(H, g, lo, hi, A, l, u, relax_from, w_slack, max_iter, ys)
        total += it
        phase = p
        if status != QP_INFEASIBLE:
            break
    for k in range(m):
        qdot[k] = y[k]
    slack = 0.0
    n_slack = r - stages[phase]
    for s in range(n_slack):
        slack = max(slack, y[m + s])
    for j in range(r):
        row_active[j] = 0.0
    if status == QP_OPTIMAL:
        for i in range(owner.shape[0]):
            if owner[i] >= 0 and lam[i] > 0.0:
                row_active[owner[i]] = 1.0
    info[0] = status
    info[1] = total
    info[2] = phase
    info[3] = slack
