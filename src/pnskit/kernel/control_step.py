"""One control step of :mod:`pnskit.pns.step_qp`, from the rows to the command, in one compiled call.

Given the step's problem (:class:`~.step_records.StepProblem`: the envelope box, the constraint
rows ``lo ≤ A q̇ ≤ hi`` with a level each — 0 hard, 1 safety, 2 soft — and the closed-form PNS
solution), :func:`control_step_into`

1. tightens the box by the single-joint hard rows, then the single-joint safety rows, each
   clamped into what the levels above leave (the box stays non-empty; clamped rows "yield");
2. returns the closed form when it meets the box and the other rows and no singular value was
   modified (and the path speed may be 1);
3. else assembles the step QP in ``y = (q̇, s)`` — criterion (6) (with a tracked joint path, if
   any), the speed term, the rows hard, safety, the task ``|J q̇ − s ẋ| ≤ tol`` (per row), soft —
   and solves it by the dual active-set method, relaxing the lowest levels first (:mod:`.step_qp`; the soft
   rows, below the task, left out of the stages that relax the task, and the task rows there in the
   objective as the least-squares path error: :func:`solve_stages`, :func:`task_penalised`) —
   first, with :attr:`~.step_records.StepConstants.nullspace_first`, restricted to the task's
   solutions ``q̇ = s q̇_p + N t`` (:func:`~.nullspace_qp.solve_nullspace_step`, k + 1 variables, N from
   the PNS core's V), where that is the same problem (below), the q̇ problem where it is not;
4. writes the command, the tightened box and, per row, whether it binds, is not met or yielded
   (:class:`~.step_records.StepBuffers`), and returns the status, the scale, the path error and
   the relaxation (:class:`~.step_records.StepReport`).

Where the null-space solve is the command. It holds the task exactly (``J q̇ = s ẋ``) where the q̇
problem holds it within the band ``|J q̇ − s ẋ| ≤ tol``; the two agree to ~1e-5 rad/s (today's optimum
sits on the band's edge). It is tried only where no singular value was modified (``exact``: every
σ ≥ 2σ_crit, so rank J = n, q̇_p = J⁺ẋ is the handled q̇_p and no direction is nearly lost — there the
band's room, the escape from a singular configuration, is the q̇ problem's, kept) and ẋ ≠ 0, and its
command is taken only where it held the task with s > 0 (its only relaxation: the soft rows); an
infeasible reduced problem (the box or the hard and safety rows exclude the task at every s), an
iteration cap, or s = 0 leave the step to the q̇ problem's stages, unchanged. Where the null-space
problem was infeasible, the same problem with the box and the hard and safety rows widened by the band's
reach (:func:`_band_excluded`, one more solve in k + 1 variables) proves, where it is infeasible too, that
every q̇ stage holding the task rows is: those stages are not solved (:func:`.step_qp.solve_step_qp_skipping`;
the stage chosen and its solution are those of the stages in order, only the iterations spent proving the
first ones infeasible are saved). Its rows' ``row_on``
(the box, the hard and safety rows, the soft rows) are mapped onto the q̇ problem's rows, so the flags
and the report are the same kind either way; the command is clamped into the tightened box as always.

The stages are also compiled one by one for the library backends (ProxQP, DAQP, …), which read the
same problem: :func:`prepare_step` (1–2), :func:`assemble_step` (the QP of 3,
:class:`~.step_records.StepQPData`), :func:`report_step_into` (4). The weights are those of
:mod:`pnskit.pns.step_qp` (:class:`~.step_records.StepConstants`). The stages that pass the
records on are inlined into :func:`control_step_into` (``inline="always"``): as calls they cost
≈ 0.4 µs per step more than the separate arguments did (measured, the closed form's path).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .nullspace_qp import solve_nullspace_step
from .qp import QP_INFEASIBLE, QP_NOT_CONVEX, QP_OPTIMAL
from .step_qp import solve_step_qp_skipping
from .step_records import (
    NO_ROW,
    STATUS_CLOSED_FORM,
    STATUS_UNSOUND,
    PreparedStep,
    QPReport,
    StepBuffers,
    StepConstants,
    StepProblem,
    StepQPData,
    StepReport,
)

__all__ = ["control_step_into", "control_step_fields_into",
           "prepare_step", "assemble_step", "report_step_into", "unsound_row", "solve_stages",
           "task_penalised", "task_violation", "FLAG_ACTIVE", "FLAG_RELAXED", "FLAG_YIELDED", "STATUS_UNSOUND",
           "STATUS_CLOSED_FORM"]

#: Bits of :attr:`~.step_records.StepBuffers.flags`: the row binds, is not met after a relaxation,
#: yielded (a single-joint row clamped by a higher level).
FLAG_ACTIVE = 1
FLAG_RELAXED = 2
FLAG_YIELDED = 4

_HARD, _SAFETY, _SOFT = 0, 1, 2
_INF = math.inf
#: ‖ẋ‖² below which the path error is taken at s = 1 (‖ẋ‖ < 1e-150: no direction; s = ẋᵀv/‖ẋ‖²
#: could overflow). Far below any twist a task commands.
_TWIST2_FLOOR = 1e-300


@njit(cache=True)
def _single_joint(A, j):
    """The one joint row j acts on (−1: several or none)."""
    idx = -1
    for k in range(A.shape[1]):
        if A[j, k] != 0.0:
            if idx >= 0:
                return -1
            idx = k
    return idx


@njit(cache=True)
def _joint_bounds(a, lo, hi):
    """The bounds on q̇_i of a single-joint row ``lo ≤ a q̇_i ≤ hi`` (a ≠ 0: :func:`_single_joint`
    names a joint only for a non-zero coefficient)."""
    return (lo / a, hi / a) if a > 0.0 else (hi / a, lo / a)


@njit(cache=True)
def _tighten(lo, hi, A, lo_r, hi_r, level, joint, which, flags):
    """Box ∩ the single-joint rows of level ``which`` (clamped into the box: the box outranks)."""
    m = lo.shape[0]
    t_lo = np.full(m, -_INF)
    t_hi = np.full(m, _INF)
    for j in range(lo_r.shape[0]):
        i = joint[j]
        if i < 0 or level[j] != which:
            continue
        b_lo, b_hi = _joint_bounds(A[j, i], lo_r[j], hi_r[j])
        t_lo[i] = max(t_lo[i], b_lo)
        t_hi[i] = min(t_hi[i], b_hi)
    for i in range(m):
        if t_lo[i] > t_hi[i]:  # two rows of one level on one joint that do not meet: the middle
            t_lo[i] = t_hi[i] = 0.5 * (t_lo[i] + t_hi[i])
        new_lo = min(max(lo[i], t_lo[i]), hi[i])
        hi[i] = max(min(hi[i], t_hi[i]), new_lo)
        lo[i] = new_lo
    for j in range(lo_r.shape[0]):
        i = joint[j]
        if i < 0 or level[j] != which:
            continue
        b_lo, b_hi = _joint_bounds(A[j, i], lo_r[j], hi_r[j])
        if lo[i] > b_hi + 1e-12 * (1.0 + abs(b_hi)) or hi[i] < b_lo - 1e-12 * (1.0 + abs(b_lo)):
            flags[j] |= FLAG_YIELDED


@njit(cache=True)
def _general_order(level, joint, with_soft):
    """Indices of the rows that are not box tightenings: hard, safety, then soft (``with_soft``); and the
    counts."""
    r = level.shape[0]
    order = np.empty(r, np.int64)
    n = 0
    counts = np.zeros(3, np.int64)
    for lev in (_HARD, _SAFETY, _SOFT):
        if lev == _SOFT and not with_soft:
            break
        for j in range(r):
            if level[j] == lev and (joint[j] < 0 or lev == _SOFT):
                order[n] = j
                n += 1
                counts[lev] += 1
    return order[:n], counts


@njit(cache=True)
def _row_norm(A, j):
    """‖A_j‖, the scale a row is normalised by; 1 for a zero row (e.g. a guard's gradient that
    vanishes): ``lo ≤ 0 ≤ hi`` then holds or fails as it stands, and nothing divides by 0."""
    nrm = 0.0
    for k in range(A.shape[1]):
        nrm += A[j, k] * A[j, k]
    return math.sqrt(nrm) if nrm > 0.0 else 1.0


@njit(cache=True)
def _meets(qdot, lo, hi, A, lo_r, hi_r, order):
    """Whether q̇ meets the box and the general rows (to rounding)."""
    scale = 0.0
    for k in range(qdot.shape[0]):
        scale = max(scale, abs(qdot[k]))
    tol = 1e-12 * (1.0 + scale)
    for k in range(qdot.shape[0]):
        if qdot[k] < lo[k] - tol or qdot[k] > hi[k] + tol:
            return False
    for j in order:
        v = 0.0
        for k in range(qdot.shape[0]):
            v += A[j, k] * qdot[k]
        nrm = _row_norm(A, j)
        v /= nrm
        if v < lo_r[j] / nrm - tol or v > hi_r[j] / nrm + tol:
            return False
    return True


@njit(cache=True)
def _reach(qdot_unc, lo, hi):
    """‖q̇_unc‖² + ‖max(|lo|, |hi|)‖² over the finite entries (the scale of the speed weight)."""
    acc = 0.0
    for k in range(qdot_unc.shape[0]):
        acc += qdot_unc[k] * qdot_unc[k]
        a = max(abs(lo[k]), abs(hi[k]))
        if math.isfinite(a):
            acc += a * a
    return acc


@njit(cache=True)
def _add_tracking(H, g, p):
    """Criterion (6)'s tracked joint path ``½W‖q̇ − s v − c‖²`` added to H, g on y = (q̇, s)."""
    m = p.weights.shape[0]
    tw, tv, tc = p.track_weight, p.track_velocity, p.track_correction
    vv = 0.0
    vc = 0.0
    for k in range(m):
        H[k, k] += tw
        H[k, m] = H[m, k] = -tw * tv[k]
        g[k] -= tw * tc[k]
        vv += tv[k] * tv[k]
        vc += tv[k] * tc[k]
    H[m, m] += tw * vv
    g[m] += tw * vc


@njit(cache=True)
def _objective(p, c):
    """``(H, g, H_relaxed, g_relaxed, w_path, scale)`` on y = (q̇, s) (module doc of the step QP)
    for the problem ``p`` (:class:`~.step_records.StepProblem`) and the constants ``c``."""
    w = p.weights
    m = w.shape[0]
    b2 = 0.0
    for k in range(m):
        b2 += w[k] * w[k]
    b2 /= m  # m ≥ 1 joints
    reach = _reach(p.qdot_unc, p.lower, p.upper)
    scale = b2 * (1.0 + reach)
    w_speed = c.w_speed * scale
    sig = max(p.sigma_max, 1e-12)  # the floor: J = 0 (σ_max = 0) must not divide by zero
    w_path = c.w_path * scale / (sig * sig)
    nx = 0.0
    for i in range(p.xdot.shape[0]):
        nx += p.xdot[i] * p.xdot[i]
    nx = math.sqrt(nx)
    H = np.zeros((m + 1, m + 1))
    g = np.zeros(m + 1)
    has_zr = p.z_r.shape[0] > 0
    for k in range(m):
        H[k, k] = w[k] * w[k]
        if has_zr:
            g[k] = -w[k] * p.z_r[k]
    H[m, m] = w_speed
    g[m] = -w_speed
    if p.track_weight > 0.0:
        _add_tracking(H, g, p)
    w_speed_relaxed = w_path * max(nx, c.speed_floor) ** 2 / c.path_over_speed  # a positive constant
    H_rel = H.copy()
    g_rel = g.copy()
    H_rel[m, m] += w_speed_relaxed - w_speed
    g_rel[m] += w_speed - w_speed_relaxed
    return H, g, H_rel, g_rel, w_path, scale


@njit(cache=True)
def _stages(n_rows, n_held, n_hard):
    """The ``relax_from`` of each stage: r (none relaxed), then from the soft rows, the task rows, the
    safety rows, every row — decreasing, without repeats."""
    cand = np.array([n_rows, n_held, n_hard, 0], np.int64)
    stages = np.empty(4, np.int64)
    ns = 0
    for v in cand:
        if ns == 0 or v < stages[ns - 1]:
            stages[ns] = v
            ns += 1
    return stages[:ns]


@njit(cache=True)
def assemble_step(p, prep, c):
    """The step QP on y = (q̇, s) (:class:`~.step_records.StepQPData`) of the problem ``p``
    (:class:`~.step_records.StepProblem`) with its rows prepared (``prep``,
    :class:`~.step_records.PreparedStep`: the tightened box and the general rows) and the
    constants ``c`` (:class:`~.step_records.StepConstants`)."""
    J, xdot, A = p.jacobian, p.xdot, p.A
    order, counts = prep.order, prep.counts
    m = J.shape[1]
    n_task = J.shape[0]
    H, g, H_rel, g_rel, w_path, scale = _objective(p, c)
    n_hs = counts[_HARD] + counts[_SAFETY]
    r = n_hs + n_task + counts[_SOFT]
    A_y = np.zeros((r, m + 1))
    l_y = np.zeros(r)
    u_y = np.zeros(r)
    w_slack = np.zeros(r)
    weights = (c.w_hard * scale, c.w_safety * scale, c.w_soft * scale)
    for n in range(order.shape[0]):
        j = order[n]
        row = n if n < n_hs else n + n_task
        nrm = _row_norm(A, j)
        for k in range(m):
            A_y[row, k] = A[j, k] / nrm
        l_y[row] = p.row_lower[j] / nrm
        u_y[row] = p.row_upper[j] / nrm
        lev = _HARD if n < counts[_HARD] else (_SAFETY if n < n_hs else _SOFT)
        w_slack[row] = weights[lev]
    nx2 = 0.0
    for i in range(n_task):
        nx2 += xdot[i] * xdot[i]
        for k in range(m):
            A_y[n_hs + i, k] = J[i, k]
        A_y[n_hs + i, m] = -xdot[i]
        l_y[n_hs + i] = -c.task_tolerance  # |J q̇ − s ẋ| ≤ tol per row: room along a direction J has (nearly) lost
        u_y[n_hs + i] = c.task_tolerance
        w_slack[n_hs + i] = w_path
    lo_y = np.empty(m + 1)
    hi_y = np.empty(m + 1)
    lo_y[:m] = prep.lower
    hi_y[:m] = prep.upper
    lo_y[m] = 0.0
    hi_y[m] = 0.0 if nx2 == 0.0 else min(max(p.scale_max, 0.0), 1.0)
    stages = _stages(r, n_hs + n_task, counts[_HARD])
    return StepQPData(H, g, H_rel, g_rel, lo_y, hi_y, A_y, l_y, u_y, stages, w_slack)


@njit(cache=True)
def _scale_and_path(J, xdot, qdot, atol):
    """``(s, path error)`` of the command (:func:`pnskit.pns.step_qp` documents the rounding rule)."""
    n, m = J.shape
    v = np.zeros(n)
    for i in range(n):
        for k in range(m):
            v[i] += J[i, k] * qdot[k]
    nx2 = 0.0
    xv = 0.0
    for i in range(n):
        nx2 += xdot[i] * xdot[i]
        xv += xdot[i] * v[i]
    if not nx2 > _TWIST2_FLOOR:  # no direction to scale (and xv/nx2 could overflow): as ẋ = 0
        return 1.0, math.sqrt(np.sum(v * v))
    s = xv / nx2
    s = 1.0 if (1.0 - s) * math.sqrt(nx2) <= atol else min(max(s, 0.0), 1.0)
    path = 0.0
    for i in range(n):  # at the scale reported (a projection s < 0 clipped to 0 moves E off, not back along, ẋ)
        e = v[i] - s * xdot[i]
        path += e * e
    return s, math.sqrt(path)


@njit(cache=True)
def _path_at_scale(J, xdot, qdot, s, atol):
    """``(s, ‖J q̇ − s ẋ‖)`` at a given scale s (rounded to 1 where (1 − s)‖ẋ‖ ≤ atol)."""
    n, m = J.shape
    nx2 = 0.0
    for i in range(n):
        nx2 += xdot[i] * xdot[i]
    if (1.0 - s) * math.sqrt(nx2) <= atol:
        s = 1.0
    path = 0.0
    for i in range(n):
        e = -s * xdot[i]
        for k in range(m):
            e += J[i, k] * qdot[k]
        path += e * e
    return s, math.sqrt(path)


@njit(cache=True, inline="always")
def _flag_general_rows(p, prep, qdot, row_on, relaxation, flags):
    """Per general row (the QP's): binds (multiplier > 0), not met (after any relaxation)."""
    A, lo_r, hi_r, order, counts = p.A, p.row_lower, p.row_upper, prep.order, prep.counts
    m = qdot.shape[0]
    n_task = p.jacobian.shape[0]
    n_hs = counts[_HARD] + counts[_SAFETY]
    check = relaxation >= 1  # a relaxed stage: the rows it may not meet (the soft rows left out at 2–4 too)
    for n in range(order.shape[0]):
        j = order[n]
        row = n if n < n_hs else n + n_task
        if row_on.shape[0] > row and row_on[row] > 0.5:
            flags[j] |= FLAG_ACTIVE
        if not check:
            continue
        v = 0.0
        for k in range(m):
            v += A[j, k] * qdot[k]
        bnd = 0.0
        if math.isfinite(lo_r[j]):
            bnd = abs(lo_r[j])
        if math.isfinite(hi_r[j]):
            bnd = max(bnd, abs(hi_r[j]))
        tol = 1e-9 * (1.0 + bnd)
        if v < lo_r[j] - tol or v > hi_r[j] + tol:
            flags[j] |= FLAG_RELAXED


@njit(cache=True, inline="always")
def _flag_joint_rows(p, prep, qdot, flags):
    """Per single-joint hard or safety row (a box tightening): binds where the command sits on its
    bound and that bound is inside the tightened box."""
    lo, hi, joint = prep.lower, prep.upper, prep.joint
    for j in range(p.row_lower.shape[0]):
        i = joint[j]
        if i < 0 or p.level[j] == _SOFT:
            continue
        b_lo, b_hi = _joint_bounds(p.A[j, i], p.row_lower[j], p.row_upper[j])
        tol = 1e-9 * (1.0 + abs(qdot[i]))
        if (abs(qdot[i] - b_hi) <= tol and b_hi <= hi[i] + tol) or (abs(qdot[i] - b_lo) <= tol and b_lo >= lo[i] - tol):
            flags[j] |= FLAG_ACTIVE


@njit(cache=True, inline="always")
def prepare_step(p):
    """Stages 1–2 of the module doc for the problem ``p`` (:class:`~.step_records.StepProblem`):
    the :class:`~.step_records.PreparedStep` — whether the closed form is the command, the
    tightened box, each row's single joint (−1: none), the general rows in priority order and
    their counts per level, and the rows' flags so far (yielded)."""
    A, lo_r, hi_r, level = p.A, p.row_lower, p.row_upper, p.level
    r = lo_r.shape[0]
    lo = p.lower.copy()
    hi = p.upper.copy()
    flags = np.zeros(r, np.int64)
    joint = np.empty(r, np.int64)
    for j in range(r):
        joint[j] = _single_joint(A, j)
    _tighten(lo, hi, A, lo_r, hi_r, level, joint, _HARD, flags)
    _tighten(lo, hi, A, lo_r, hi_r, level, joint, _SAFETY, flags)
    # Soft rows sit below the task and take only what the null space leaves (eq. 7's redundancy budget).
    # Without a null space (m ≤ n: J q̇ = s ẋ fixes q̇ but for s) they could only slow the task, and
    # where the task heads against one (a path near the map) hold it at s = 0 for good: they yield.
    redundant = p.jacobian.shape[1] > p.jacobian.shape[0]
    if not redundant:
        for j in range(r):
            if level[j] == _SOFT:
                flags[j] |= FLAG_YIELDED
    order, counts = _general_order(level, joint, redundant)
    closed = p.exact and p.scale_max >= 1.0 and _meets(p.qdot_unc, lo, hi, A, lo_r, hi_r, order)
    return PreparedStep(closed, lo, hi, joint, order, counts, flags)


@njit(cache=True, inline="always")
def _relaxation(counts, n_task, qp):
    """The relaxation (0 none, 1 soft, 2 task, 3 safety, 4 hard) of the stage ``qp.relax_from``."""
    n_hs = counts[_HARD] + counts[_SAFETY]
    if qp.status < 0 or qp.relax_from >= n_hs + n_task + counts[_SOFT]:
        return 0
    if qp.relax_from >= n_hs + n_task:
        return 1
    if qp.relax_from >= n_hs:
        return 2
    return 3 if qp.relax_from >= counts[_HARD] else 4


@njit(cache=True, inline="always")
def report_step_into(p, prep, y, row_on, qp, c, out):
    """Stage 4 of the module doc: the command from a QP solution ``y`` = (q̇, s, …) (or the closed
    form, ``qp.status`` = :data:`~.step_records.STATUS_CLOSED_FORM`) written into ``out``
    (:class:`~.step_records.StepBuffers`: q̇ clamped into the tightened box, the box, the rows'
    flags), and the :class:`~.step_records.StepReport`. ``row_on``: 1.0 per QP row that binds;
    ``qp``: the solve's :class:`~.step_records.QPReport`."""
    m = p.jacobian.shape[1]
    qdot = out.qdot
    for k in range(m):
        qdot[k] = min(max(y[k], prep.lower[k]), prep.upper[k])
    out.lower[:] = prep.lower
    out.upper[:] = prep.upper
    relaxation = _relaxation(prep.counts, p.jacobian.shape[0], qp)
    if qp.status < 0:
        s, path = 1.0, 0.0
    elif relaxation < 2:  # the task rows held: s is the QP's own scale (J q̇ ≈ s ẋ within the tolerance)
        s, path = _path_at_scale(p.jacobian, p.xdot, qdot, min(max(y[m], 0.0), 1.0), c.scale_atol)
    else:
        s, path = _scale_and_path(p.jacobian, p.xdot, qdot, c.scale_atol)
    flags = out.flags
    flags[:] = prep.flags
    _flag_general_rows(p, prep, qdot, row_on, relaxation, flags)
    _flag_joint_rows(p, prep, qdot, flags)
    return StepReport(qp.status, NO_ROW, qp.iterations, relaxation, qp.slack, s, path)


@njit(cache=True)
def unsound_row(A, lo_r, hi_r):
    """The index of the first row with a non-finite coefficient or bounds that are NaN, empty
    (lower > upper) or infinite on the wrong side; −1 if every row is sound."""
    r, m = A.shape
    for j in range(r):
        lo, hi = lo_r[j], hi_r[j]
        if not (lo <= hi and lo < np.inf and hi > -np.inf):
            return j
        for k in range(m):
            if not math.isfinite(A[j, k]):
                return j
    return -1



@njit(cache=True)
def _band_excluded(qp, n_hs, with_soft, p, c):
    """Whether the box and the hard and safety rows (and the soft rows, ``with_soft``) exclude the task
    band ``|J q̇ − s ẋ| ≤ tol`` at every s — then every q̇ stage holding the task rows and those is
    infeasible: ``(proven, iterations)``.

    A q̇ in the band is ``s J⁺ẋ + N t + δ`` with ``δ = J⁺e``, ``|e_i| ≤ tol`` (plus the solver's
    violation tolerance, :mod:`.qp`), so ``‖δ‖ ≤ √n (tol + ε)/σ_min = ρ``. The rows are normalised
    (‖A_j‖ = 1) and the box rows are unit rows, so each moves by at most ρ along δ: where the null-space
    problem (k + 1 variables, the task exact) with the box and those rows widened by ρ (and by 1e-9
    relative, for rounding) is infeasible, so is the band. σ_min = min ‖J v_i‖ over J's right singular
    vectors i < n (``exact``: each ≥ 2σ_crit > 0; none positive: nothing proven, no division)."""
    J, V, xdot = p.jacobian, p.right_vectors, p.xdot
    n, m = J.shape
    smin = _INF
    jn = 0.0
    for i in range(n):
        acc = 0.0
        for a in range(n):
            v = 0.0
            for k in range(m):
                v += J[a, k] * V[k, i]
            acc += v * v
        smin = min(smin, math.sqrt(acc))
        for k in range(m):
            jn += J[i, k] * J[i, k]
    if not smin > 0.0:
        return False, 0
    xn = 0.0
    for i in range(n):
        xn += xdot[i] * xdot[i]
    tol = c.task_tolerance
    rho = math.sqrt(n) * (tol + 1e-12 * (1.0 + math.sqrt(jn) + math.sqrt(xn) + tol)) / smin
    lo = qp.lower.copy()
    hi = qp.upper.copy()
    for i in range(m):
        lo[i] -= rho + 1e-9 * (1.0 + abs(lo[i]))
        hi[i] += rho + 1e-9 * (1.0 + abs(hi[i]))
    n_soft = qp.l.shape[0] - n_hs - n if with_soft else 0
    n_rows = n_hs + n_soft  # the rows widened, first; the task rows after them (one stage: none relaxed)
    r = n_rows + n
    A = np.empty((r, m + 1))
    l = np.empty(r)
    u = np.empty(r)
    for j in range(r):
        src = j if j < n_hs else (j + n if j < n_rows else j - n_soft)
        A[j] = qp.A[src]
        l[j] = qp.l[src]
        u[j] = qp.u[src]
        if j < n_rows:
            l[j] -= rho + 1e-9 * (1.0 + abs(l[j]))
            u[j] += rho + 1e-9 * (1.0 + abs(u[j]))
    wide = StepQPData(qp.H, qp.g, qp.H_relaxed, qp.g_relaxed, lo, hi, A, l, u, qp.stages, np.zeros(r))
    y = np.empty(m + 1)
    row_on = np.empty(r)
    rep = solve_nullspace_step(wide, n_rows, n, V, n, p.qdot_unc, c.max_iter, y, row_on)
    return rep.status == QP_INFEASIBLE, rep.iterations


@njit(cache=True)
def _task_held_stages(qp, n_held):
    """``qp`` with only its stages that hold the task (``relax_from ≥ n_held``: every row held, then the soft
    rows relaxed)."""
    k = 0
    for v in qp.stages:
        if v >= n_held:
            k += 1
    return StepQPData(qp.H, qp.g, qp.H_relaxed, qp.g_relaxed, qp.lower, qp.upper, qp.A, qp.l, qp.u,
                      qp.stages[:k].copy(), qp.w_slack)


@njit(cache=True)
def _stages_below(stages, n_held):
    """The stages (``relax_from`` values, in order) below ``n_held``: those that relax the task."""
    return stages[stages < n_held].copy()


@njit(cache=True)
def task_penalised(qp, n_hs, n_held):
    """The step QP of the stages that relax the task: the soft rows left out and the task rows moved into the
    objective, in ``y = (q̇, s)`` and the slacks of the hard and safety rows only.

    A soft row (the sphere's and the guard's escape) ranks below the task: where the task must be
    relaxed, a soft row kept with its slack would trade its slack against the path error
    (w_soft σ² against w_path‖J q̇ − s ẋ‖², comparable at an exact singularity: 10⁻² m/s of E for
    10⁻¹ rad/s of escape, measured) and move E off the path to escape. Left out, the path error is
    only what the box and the hard and safety rows force.

    A relaxed task row j (``l_j ≤ a_j y + σ_j``, ``a_j y − σ_j ≤ u_j``, cost ``½ w_j σ_j²``) has the
    optimal slack ``σ_j = dist(a_j y, [l_j, u_j])``; its band is the task tolerance (±4·10⁻⁷ m/s), so
    with ``c_j`` the band's centre the term is ``½ w_j (a_j y − c_j)²`` up to that band:

        H = H_relaxed + Σ_j w_j a_jᵀ a_j,    g = g_relaxed − Σ_j w_j c_j a_j           (j: the task rows)

    — the least-squares path error of the relaxed stages (``pnskit.pns.step_qp``) without its n slack
    variables and 3n constraints (on the bundled arm 8 + 8 variables and 40 constraints become 8 + 2
    and 20). The rows are the hard and safety rows (``qp.A[:n_hs]``), the stages those of ``qp`` below
    ``n_held`` (each ≤ n_hs: ``relax_from`` = n_hs relaxes the task alone, smaller values the safety and
    hard rows too, with their slacks as before). Measured on the 136 relaxed steps of the bundled arm's
    approach tasks (``approach_tasks`` seed 0): 31 → 10 iterations and 47 → 15 µs for these stages (the
    step's p99 96 → 62–87 µs), the command within 1.5·10⁻⁴ rad/s of the slack form's (the band's room,
    ~tol/σ_min). On seeded random steps (``tests/test_step_qp_task_penalised.py``) its solution meets an
    independent KKT certificate, and the slack form's solve was the less optimal one where they differ."""
    H = qp.H_relaxed.copy()
    g = qp.g_relaxed.copy()
    nv = H.shape[0]
    for j in range(n_hs, n_held):
        w = qp.w_slack[j]
        c = 0.5 * (qp.l[j] + qp.u[j])
        for a in range(nv):
            wa = w * qp.A[j, a]
            if wa == 0.0:
                continue
            g[a] -= wa * c
            for b in range(nv):
                H[a, b] += wa * qp.A[j, b]
    stages = np.minimum(_stages_below(qp.stages, n_held), n_hs)
    return StepQPData(H, g, H, g, qp.lower, qp.upper, qp.A[:n_hs].copy(), qp.l[:n_hs].copy(),
                      qp.u[:n_hs].copy(), stages, qp.w_slack[:n_hs].copy())


@njit(cache=True)
def task_violation(qp, n_hs, n_held, y):
    """``max_j dist(a_j y, [l_j, u_j])`` over the task rows ``n_hs ≤ j < n_held`` of ``qp`` (0 with none): their
    slack in the relaxed stages, which :func:`task_penalised` does not carry as variables."""
    worst = 0.0
    for j in range(n_hs, n_held):
        v = 0.0
        for a in range(qp.A.shape[1]):
            v += qp.A[j, a] * y[a]
        worst = max(worst, qp.l[j] - v, v - qp.u[j])
    return worst


@njit(cache=True)
def solve_stages(qp, n_hs, n_held, max_iter, y, row_on, infeasible_from, spent):
    """The q̇ problem's stages in order (:func:`.step_qp.solve_step_qp_skipping`, the same arguments): those that
    hold the task (``relax_from ≥ n_held``, the rows from ``n_hs`` to ``n_held`` the task's) on ``qp``, then those
    that relax it on :func:`task_penalised` (the soft rows left out; ``row_on`` is 0 on them and on the task rows
    there). Returns the :class:`~.step_records.QPReport` (``relax_from`` in ``qp``'s
    rows; ``slack`` with the task rows' violation, :func:`task_violation`)."""
    r = qp.l.shape[0]
    lowest_held = r
    for v in qp.stages:
        if v >= n_held:
            lowest_held = min(lowest_held, v)
    if infeasible_from > lowest_held:  # a stage that holds the task may be feasible: those first
        res = solve_step_qp_skipping(_task_held_stages(qp, n_held), max_iter, y, row_on, infeasible_from, spent)
        if res.status != QP_INFEASIBLE:
            return res
        spent = res.iterations
    # the task must give: in the objective, without the soft rows (below the task, they never move E off the path)
    row_held = np.empty(n_hs)
    res = solve_step_qp_skipping(task_penalised(qp, n_hs, n_held), max_iter, y, row_held, n_hs + 1, spent)
    if res.status == QP_INFEASIBLE or res.status == QP_NOT_CONVEX:
        # even its last stage "infeasible", or H + w_path AᵀA not positive definite in floating point (a twist
        # of 10³ puts w_path‖ẋ‖² ~ 10¹⁸ beside B² ~ 1): a numerical failure; the slack form keeps H diagonal
        return _slack_stages(qp, n_held, max_iter, y, row_on, res.iterations)
    for j in range(r):
        row_on[j] = row_held[j] if j < n_hs else 0.0
    slack = max(res.slack, task_violation(qp, n_hs, n_held, y))
    return QPReport(res.status, res.iterations, res.relax_from, slack)


@njit(cache=True)
def _slack_stages(qp, n_held, max_iter, y, row_on, spent):
    """The stages that relax the task with a slack variable per task row (the soft rows left out): the form
    :func:`task_penalised` replaces, kept as the fallback where its last stage fails. The dual active-set method
    with weights up to 10²⁰ can call a feasible last stage infeasible in either form, rarely in both (seeded
    random steps: 3 and 5 of 1,200 in one form only, ``tests/test_step_qp_task_penalised.py``), and with a
    twist of 10³ the penalised H is not positive definite in floating point (73 of 9,000 seeded steps)."""
    slack_form = StepQPData(qp.H, qp.g, qp.H_relaxed, qp.g_relaxed, qp.lower, qp.upper, qp.A[:n_held].copy(),
                            qp.l[:n_held].copy(), qp.u[:n_held].copy(), _stages_below(qp.stages, n_held),
                            qp.w_slack[:n_held].copy())
    row_held = np.empty(n_held)
    res = solve_step_qp_skipping(slack_form, max_iter, y, row_held, n_held + 1, spent)
    for j in range(qp.l.shape[0]):
        row_on[j] = row_held[j] if j < n_held else 0.0
    return res


@njit(cache=True)
def control_step_into(problem, constants, out):
    """The whole control step of the module doc (the compiled active-set method).

    Args:
        problem: the :class:`~.step_records.StepProblem`, as a plain tuple of its fields
            (``tuple(problem)``: cheaper to dispatch, :mod:`.step_records`) or the record itself.
        constants: the :class:`~.step_records.StepConstants`, likewise.
        out: the :class:`~.step_records.StepBuffers` written (q̇ (m,), the rows' flags (r,), the
            tightened box (m,)), likewise.

    Returns:
        The :class:`~.step_records.StepReport`. A row that is not sound (:func:`unsound_row`) stops
        the step: status :data:`~.step_records.STATUS_UNSOUND`, ``unsound_row`` its index, ``out``
        not written.
    """
    p = StepProblem(*problem)
    c = StepConstants(*constants)
    o = StepBuffers(*out)
    bad = unsound_row(p.A, p.row_lower, p.row_upper)
    if bad >= 0:
        return StepReport(STATUS_UNSOUND, bad, 0, 0, 0.0, 0.0, 0.0)
    prep = prepare_step(p)
    if prep.closed:
        return report_step_into(p, prep, p.qdot_unc, np.zeros(0), QPReport(STATUS_CLOSED_FORM, 0, 0, 0.0), c, o)
    qp = assemble_step(p, prep, c)
    n, m = p.jacobian.shape
    y = np.empty(m + 1)
    row_on = np.empty(qp.l.shape[0])
    n_hs = prep.counts[_HARD] + prep.counts[_SAFETY]
    skip_from = qp.l.shape[0] + 1  # the q̇ stages known infeasible: none yet
    spent = 0
    if c.nullspace_first and p.exact and n <= m and p.right_vectors.shape[0] == m and qp.upper[m] > 0.0:
        res = solve_nullspace_step(qp, n_hs, n, p.right_vectors, n, p.qdot_unc, c.max_iter, y, row_on)
        if res.status == QP_OPTIMAL and y[m] > 0.0:
            return report_step_into(p, prep, y, row_on, res, c, o)
        r = qp.l.shape[0]
        if res.status == QP_INFEASIBLE:  # the rows above the task exclude it (held exactly)
            excluded, spent = _band_excluded(qp, n_hs, False, p, c)
            if excluded:  # and its band: the stages that hold the task and the rows above it are infeasible
                skip_from = n_hs + n
        elif res.relax_from < r:  # every row excludes the exact task
            excluded, spent = _band_excluded(qp, n_hs, True, p, c)
            if excluded:  # and its band: the first stage (every row held) is infeasible
                skip_from = r
    max_iter = c.max_iter if c.max_iter > 0 else 4 * (m + 1 + 2 * qp.l.shape[0])
    res = solve_stages(qp, n_hs, n_hs + n, max_iter, y, row_on, skip_from, spent)
    return report_step_into(p, prep, y, row_on, res, c, o)


@njit(cache=True)
def control_step_fields_into(problem, constants, out):
    """:func:`control_step_into` with its :class:`~.step_records.StepReport` returned as a plain tuple of
    the same fields, in order (the entry :class:`pnskit.pns.step_qp.StepQP` calls): numba boxes a named
    tuple through a Python call per return, a plain one in C — measured ≈ 2 µs less per step."""
    r = control_step_into(problem, constants, out)
    return (r.status, r.unsound_row, r.iterations, r.relaxation, r.slack, r.task_scale, r.path_error)
