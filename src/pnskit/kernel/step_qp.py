"""The QP of one control step, with its rows relaxed by priority, in one compiled call.

    min ½ q̇ᵀ H q̇ + gᵀ q̇    s.t.   lo ≤ q̇ ≤ hi,    l_j ≤ A_j q̇ ≤ u_j  (rows in priority order)

(:mod:`pnskit.pns.step_qp` builds H, g and the rows: the hard rows, the safety rows, then the
task's rows.) The box is never relaxed: the caller builds it non-empty. When the rows contradict
the box (the dual active-set method proves it, :mod:`.qp`), the solve is repeated with the rows
from ``stages[p]`` on relaxed — lowest priority first — each relaxed row j with its own slack
variable σ_j ≥ 0 weighted ``½ w_j σ_j²``:

    l_j ≤ A_j q̇ + σ_j,    A_j q̇ − σ_j ≤ u_j        (an equality row: |A_j q̇ − b_j| ≤ σ_j).

With the box non-empty the last stage (every row relaxed) is always feasible. The QP arrives as
one record (:class:`~.step_records.StepQPData`), the outcome leaves as one (:class:`~.step_records.QPReport`).

A stage's feasibility depends on the rows it holds only (its slacks are free), and each stage holds
fewer rows than the one before: where a stage is infeasible, so is every stage before it. A caller
that has proven the stages from some ``relax_from`` on infeasible by a cheaper problem
(:func:`~.control_step.control_step_into` does, for the task band) skips them
(:func:`solve_step_qp_skipping`): the stage chosen and its solution are those of the stages in order.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .qp import QP_INFEASIBLE, QP_OPTIMAL, active_set_qp
from .step_records import QPReport

__all__ = ["step_constraints", "relaxed_objective", "solve_step_qp", "solve_step_qp_skipping"]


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
def _count(lo, hi, l, u, relax_from):
    """(equalities, inequalities) of the box and the rows as one-sided constraints."""
    neq = 0
    nin = 0
    for i in range(lo.shape[0]):
        if lo[i] == hi[i]:
            neq += 1
        else:
            nin += (1 if math.isfinite(lo[i]) else 0) + (1 if math.isfinite(hi[i]) else 0)
    for j in range(l.shape[0]):
        if l[j] == u[j] and j < relax_from:
            neq += 1
        else:
            nin += (1 if math.isfinite(l[j]) else 0) + (1 if math.isfinite(u[j]) else 0)
    return neq, nin


@njit(cache=True)
def step_constraints(lo, hi, A, l, u, relax_from, nvar, m):
    """Constraint rows ``C y ≥ b`` (equalities first) of the box and the rows on ``y = (q̇, σ)``.

    Rows ``j ≥ relax_from`` get slack column ``m + (j − relax_from)``; ``σ ≥ 0`` rows are
    appended. Returns ``(C, b, meq, owner)``, ``owner[i]`` the row index j of constraint i
    (−1 for the box and the slack bounds)."""
    neq, nin = _count(lo, hi, l, u, relax_from)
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
    for j in range(l.shape[0]):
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
def relaxed_objective(H, g, w_slack, relax_from):
    """H, g on ``y = (q̇, σ)``: ``blockdiag(H, diag(w_slack[relax_from:]))``, ``(g, 0)``."""
    m = H.shape[0]
    n_slack = w_slack.shape[0] - relax_from
    nv = m + n_slack
    Hy = np.zeros((nv, nv))
    gy = np.zeros(nv)
    for a in range(m):
        gy[a] = g[a]
        for c in range(m):
            Hy[a, c] = H[a, c]
    for s in range(n_slack):
        Hy[m + s, m + s] = w_slack[relax_from + s]
    return Hy, gy


@njit(cache=True)
def _solve_stage(H, g, lo, hi, A, l, u, relax_from, w_slack, max_iter, y):
    """One solve with the rows from ``relax_from`` relaxed (none when relax_from = len(l))."""
    m = H.shape[0]
    if relax_from < l.shape[0]:
        Hy, gy = relaxed_objective(H, g, w_slack, relax_from)
    else:
        Hy, gy = H, g
    C, b, meq, owner = step_constraints(lo, hi, A, l, u, relax_from, Hy.shape[0], m)
    lam = np.empty(C.shape[0])
    status, it = active_set_qp(Hy, gy, C, b, meq, max_iter, y, lam)
    for i in range(meq):
        lam[i] = 1.0  # an equality row always binds (its multiplier has either sign)
    return status, it, lam, owner


@njit(cache=True)
def solve_step_qp(qp, max_iter, qdot, row_active):
    """:func:`solve_step_qp_skipping` with no stage known infeasible: every stage in order."""
    return solve_step_qp_skipping(qp, max_iter, qdot, row_active, qp.l.shape[0] + 1, 0)


@njit(cache=True)
def solve_step_qp_skipping(qp, max_iter, qdot, row_active, infeasible_from, spent):
    """Solve the QP of the module doc, relaxing rows by priority until it is feasible.

    Args:
        qp: the QP (:class:`~.step_records.StepQPData`): ``H, g`` ((n, n) positive definite, (n,)); the
            objective of the stages after the first ``H_relaxed, g_relaxed`` (the caller's objective may
            weigh its terms differently once rows are relaxed); the box ``lower, upper`` (n,), never
            relaxed; the rows ``l ≤ A y ≤ u`` ((r, n), highest priority first); ``stages``, the
            ``relax_from`` of each stage, decreasing, from r (nothing relaxed) to 0 (every row relaxed)
            when r > 0; ``w_slack`` (r,), each row's slack weight when relaxed.
        max_iter: iteration cap per solve (a guard; see :mod:`.qp`).
        qdot: (n,) output, the solution.
        row_active: (r,) output, 1.0 where the row binds (positive multiplier or an equality held).
        infeasible_from: the stages with ``relax_from ≥ infeasible_from`` are known infeasible (the rows
            before it cannot hold the task: the caller's certificate, ``control_step._band_excluded``) and
            are not solved; the last stage is always solved. ``r + 1``: none known.
        spent: iterations spent before (the certificate's), added to the report's.

    Returns:
        :class:`~.step_records.QPReport`: the status (0 optimal, 1 infeasible, 2 iteration cap,
        3 not convex), the total iterations, the ``relax_from`` of the stage used, its largest slack.
    """
    m = qp.H.shape[0]
    r = qp.l.shape[0]
    stages = qp.stages
    y = np.empty(m + r)
    total = spent
    status = QP_INFEASIBLE
    lam = np.empty(0)
    owner = np.empty(0, np.int64)
    stage = 0
    last = stages.shape[0] - 1
    for p in range(stages.shape[0]):
        if stages[p] >= infeasible_from and p < last:
            continue
        ys = y[: m + (r - stages[p])]
        Hp, gp = (qp.H, qp.g) if p == 0 else (qp.H_relaxed, qp.g_relaxed)
        status, it, lam, owner = _solve_stage(Hp, gp, qp.lower, qp.upper, qp.A, qp.l, qp.u, stages[p], qp.w_slack,
                                              max_iter, ys)
        total += it
        stage = p
        if status != QP_INFEASIBLE:
            break
    for k in range(m):
        qdot[k] = y[k]
    slack = 0.0
    for s in range(r - stages[stage]):
        slack = max(slack, y[m + s])
    for j in range(r):
        row_active[j] = 0.0
    if status == QP_OPTIMAL:
        for i in range(owner.shape[0]):
            if owner[i] >= 0 and lam[i] > 0.0:
                row_active[owner[i]] = 1.0
    return QPReport(status, total, stages[stage], slack)
