"""One control step of :mod:`pnskit.pns.step_qp`, from the rows to the command, in one compiled call.

Given the envelope box, the constraint rows (``lo ≤ A q̇ ≤ hi`` with a level each: 0 hard,
1 safety, 2 soft) and the closed-form PNS solution, :func:`control_step_into`

1. tightens the box by the single-joint hard rows, then the single-joint safety rows, each
   clamped into what the levels above leave (the box stays non-empty; clamped rows "yield");
2. returns the closed form when it meets the box and the other rows and no singular value was
   modified (and the path speed may be 1);
3. else assembles the step QP in ``y = (q̇, s)`` — criterion (6) (with a tracked joint path, if
   any), the speed term, the rows hard, safety, the task ``|J q̇ − s ẋ| ≤ tol`` (per row), soft —
   and solves it
   by the dual active-set method, relaxing the lowest levels first (:mod:`.step_qp`);
4. reports the command, the scale, the path error, the relaxation and, per row, whether it binds,
   is not met or yielded.

:func:`assemble_step` returns the same QP for the library backends (ProxQP, DAQP).
The weights are those of :mod:`pnskit.pns.step_qp` (passed in ``consts``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .step_qp import INFO_SIZE, solve_step_qp

__all__ = ["control_step_into", "prepare_step", "assemble_step", "report_step_into", "STEP_INFO_SIZE", "FLAG_ACTIVE",
           "FLAG_RELAXED", "FLAG_YIELDED", "CONSTS"]

#: ``info`` of :func:`control_step_into`: status (−1 closed form, else the QP's), iterations, the
#: relaxation (0 none … 4 hard), the largest slack, s, the path error.
STEP_INFO_SIZE = 6
FLAG_ACTIVE = 1
FLAG_RELAXED = 2
FLAG_YIELDED = 4
#: Layout of ``consts``: the weights of the step QP and its cap.
CONSTS = ("speed", "path", "soft", "safety", "hard", "path_over_speed", "speed_floor", "scale_atol", "max_iter",
          "task_tol")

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
def _general_order(level, joint):
    """Indices of the rows that are not box tightenings: hard, safety, then soft; and the counts."""
    r = level.shape[0]
    order = np.empty(r, np.int64)
    n = 0
    counts = np.zeros(3, np.int64)
    for lev in (_HARD, _SAFETY, _SOFT):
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
def _objective(w, zr, has_zr, qdot_unc, lo_env, hi_env, xdot, sigma_max, track_w, track_v, track_c, consts):
    """``(H, g, H_relaxed, g_relaxed, w_path, scale)`` on y = (q̇, s) (module doc of the step QP)."""
    m = w.shape[0]
    b2 = 0.0
    for k in range(m):
        b2 += w[k] * w[k]
    b2 /= m  # m ≥ 1 joints
    reach = _reach(qdot_unc, lo_env, hi_env)
    scale = b2 * (1.0 + reach)
    w_speed = consts[0] * scale
    sig = max(sigma_max, 1e-12)  # the floor: J = 0 (σ_max = 0) must not divide by zero
    w_path = consts[1] * scale / (sig * sig)
    nx = 0.0
    for i in range(xdot.shape[0]):
        nx += xdot[i] * xdot[i]
    nx = math.sqrt(nx)
    H = np.zeros((m + 1, m + 1))
    g = np.zeros(m + 1)
    for k in range(m):
        H[k, k] = w[k] * w[k]
        if has_zr:
            g[k] = -w[k] * zr[k]
    H[m, m] = w_speed
    g[m] = -w_speed
    if track_w > 0.0:  # ½W‖q̇ − s v − c‖²
        vv = 0.0
        vc = 0.0
        for k in range(m):
            H[k, k] += track_w
            H[k, m] = H[m, k] = -track_w * track_v[k]
            g[k] -= track_w * track_c[k]
            vv += track_v[k] * track_v[k]
            vc += track_v[k] * track_c[k]
        H[m, m] += track_w * vv
        g[m] += track_w * vc
    w_speed_relaxed = w_path * max(nx, consts[6]) ** 2 / consts[5]  # PATH_OVER_SPEED, a positive constant
    H_rel = H.copy()
    g_rel = g.copy()
    H_rel[m, m] += w_speed_relaxed - w_speed
    g_rel[m] += w_speed - w_speed_relaxed
    return H, g, H_rel, g_rel, w_path, scale


@njit(cache=True)
def assemble_step(J, xdot, qdot_unc, zr, has_zr, w, sigma_max, lo_env, hi_env, lo, hi, A, lo_r, hi_r, order,
                  counts, scale_max, track_w, track_v, track_c, consts):
    """The step QP on y = (q̇, s) for the tightened box ``lo, hi`` and the general rows ``order``:
    ``(H, g, H_relaxed, g_relaxed, lo_y, hi_y, A_y, l_y, u_y, stages, w_slack)``."""
    m = J.shape[1]
    n_task = J.shape[0]
    H, g, H_rel, g_rel, w_path, scale = _objective(w, zr, has_zr, qdot_unc, lo_env, hi_env, xdot, sigma_max,
                                                   track_w, track_v, track_c, consts)
    n_hs = counts[_HARD] + counts[_SAFETY]
    n_soft = counts[_SOFT]
    r = n_hs + n_task + n_soft
    A_y = np.zeros((r, m + 1))
    l_y = np.zeros(r)
    u_y = np.zeros(r)
    w_slack = np.zeros(r)
    weights = (consts[4] * scale, consts[3] * scale, consts[2] * scale)
    for n in range(order.shape[0]):
        j = order[n]
        row = n if n < n_hs else n + n_task
        nrm = _row_norm(A, j)
        for k in range(m):
            A_y[row, k] = A[j, k] / nrm
        l_y[row] = lo_r[j] / nrm
        u_y[row] = hi_r[j] / nrm
        lev = _HARD if n < counts[_HARD] else (_SAFETY if n < n_hs else _SOFT)
        w_slack[row] = weights[lev]
    nx2 = 0.0
    for i in range(n_task):
        nx2 += xdot[i] * xdot[i]
        for k in range(m):
            A_y[n_hs + i, k] = J[i, k]
        A_y[n_hs + i, m] = -xdot[i]
        l_y[n_hs + i] = -consts[9]  # |J q̇ − s ẋ| ≤ tol per row: room along a direction J has (nearly) lost
        u_y[n_hs + i] = consts[9]
        w_slack[n_hs + i] = w_path
    lo_y = np.empty(m + 1)
    hi_y = np.empty(m + 1)
    lo_y[:m] = lo
    hi_y[:m] = hi
    lo_y[m] = 0.0
    hi_y[m] = 0.0 if nx2 == 0.0 else min(max(scale_max, 0.0), 1.0)
    cand = np.array([r, n_hs + n_task, counts[_HARD], 0], np.int64)
    stages = np.empty(4, np.int64)
    ns = 0
    for v in cand:  # decreasing, without repeats
        if ns == 0 or v < stages[ns - 1]:
            stages[ns] = v
            ns += 1
    return H, g, H_rel, g_rel, lo_y, hi_y, A_y, l_y, u_y, stages[:ns], w_slack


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
    path = 0.0
    for i in range(n):
        e = v[i] - s * xdot[i]
        path += e * e
    path = math.sqrt(path)
    if (1.0 - s) * math.sqrt(nx2) <= atol:
        return 1.0, path
    return min(max(s, 0.0), 1.0), path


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


@njit(cache=True)
def _row_flags(qdot, lo, hi, A, lo_r, hi_r, joint, level, order, counts, row_on, relaxation, n_task, flags):
    """Per row: binds (multiplier > 0, or the command on its bound), not met (after a relaxation)."""
    m = qdot.shape[0]
    n_hs = counts[_HARD] + counts[_SAFETY]
    for n in range(order.shape[0]):
        j = order[n]
        row = n if n < n_hs else n + n_task
        if row_on.shape[0] > row and row_on[row] > 0.5:
            flags[j] |= FLAG_ACTIVE
        if relaxation in (1, 3, 4):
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
    for j in range(lo_r.shape[0]):
        i = joint[j]
        if i < 0 or level[j] == _SOFT:
            continue
        b_lo, b_hi = _joint_bounds(A[j, i], lo_r[j], hi_r[j])
        tol = 1e-9 * (1.0 + abs(qdot[i]))
        if (abs(qdot[i] - b_hi) <= tol and b_hi <= hi[i] + tol) or (abs(qdot[i] - b_lo) <= tol and b_lo >= lo[i] - tol):
            flags[j] |= FLAG_ACTIVE


@njit(cache=True)
def prepare_step(A, lo_r, hi_r, level, lo_env, hi_env, qdot_unc, exact, scale_max):
    """Stages 1–2 of the module doc: ``(closed, lo, hi, joint, order, counts, flags)`` — whether the
    closed form is the command, the tightened box, each row's single joint (−1: none), the general
    rows in priority order and their counts per level, and the rows' flags so far (yielded)."""
    r = lo_r.shape[0]
    lo = lo_env.copy()
    hi = hi_env.copy()
    flags = np.zeros(r, np.int64)
    joint = np.empty(r, np.int64)
    for j in range(r):
        joint[j] = _single_joint(A, j)
    _tighten(lo, hi, A, lo_r, hi_r, level, joint, _HARD, flags)
    _tighten(lo, hi, A, lo_r, hi_r, level, joint, _SAFETY, flags)
    order, counts = _general_order(level, joint)
    closed = exact and scale_max >= 1.0 and _meets(qdot_unc, lo, hi, A, lo_r, hi_r, order)
    return closed, lo, hi, joint, order, counts, flags


@njit(cache=True)
def report_step_into(J, xdot, y, lo, hi, A, lo_r, hi_r, level, joint, order, counts, row_on, relax_from, status,
                     iterations, slack, consts, qdot, info, flags):
    """Stage 4 of the module doc from a QP solution ``y`` (or the closed form, ``status`` −1)."""
    m = J.shape[1]
    n_task = J.shape[0]
    for k in range(m):
        qdot[k] = min(max(y[k], lo[k]), hi[k])
    n_hs = counts[_HARD] + counts[_SAFETY]
    n_rows = n_hs + n_task + counts[_SOFT]
    if status < 0 or relax_from >= n_rows:
        relaxation = 0
    elif relax_from >= n_hs + n_task:
        relaxation = 1
    elif relax_from >= n_hs:
        relaxation = 2
    else:
        relaxation = 3 if relax_from >= counts[_HARD] else 4
    if status < 0:
        s, path = 1.0, 0.0
    elif relaxation < 2:  # the task rows held: s is the QP's own scale (J q̇ ≈ s ẋ within the tolerance)
        s, path = _path_at_scale(J, xdot, qdot, min(max(y[m], 0.0), 1.0), consts[7])
    else:
        s, path = _scale_and_path(J, xdot, qdot, consts[7])
    info[0] = status
    info[1] = iterations
    info[2] = relaxation
    info[3] = slack
    info[4] = s
    info[5] = path
    _row_flags(qdot, lo, hi, A, lo_r, hi_r, joint, level, order, counts, row_on, relaxation, n_task, flags)


#: ``info[0]`` of :func:`control_step_into` when a row is not sound (``info[1]``: its index).
STATUS_UNSOUND = -2.0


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
def control_step_into(J, xdot, qdot_unc, zr, has_zr, w, sigma_max, lo_env, hi_env, A, lo_r, hi_r, level, exact,
                      scale_max, track_w, track_v, track_c, consts, qdot, info, flags_out, lo_out, hi_out):
    """The whole control step of the module doc (the compiled active-set method). Outputs: ``qdot``
    (m,), ``info`` (:data:`STEP_INFO_SIZE`,), ``flags_out`` (r,) per row (:data:`FLAG_ACTIVE`,
    :data:`FLAG_RELAXED`, :data:`FLAG_YIELDED`), the tightened box ``lo_out``, ``hi_out`` (m,).
    A row that is not sound (:func:`unsound_row`) stops the step: ``info[0]`` = :data:`STATUS_UNSOUND`,
    ``info[1]`` its index."""
    m = J.shape[1]
    bad = unsound_row(A, lo_r, hi_r)
    if bad >= 0:
        info[0] = STATUS_UNSOUND
        info[1] = bad
        return
    closed, lo, hi, joint, order, counts, flags = prepare_step(A, lo_r, hi_r, level, lo_env, hi_env, qdot_unc, exact,
                                                               scale_max)
    lo_out[:] = lo
    hi_out[:] = hi
    if closed:
        report_step_into(J, xdot, qdot_unc, lo, hi, A, lo_r, hi_r, level, joint, order, counts, np.zeros(0), 0, -1.0,
                         0.0, 0.0, consts, qdot, info, flags)
        flags_out[:] = flags
        return
    H, g, H_rel, g_rel, lo_y, hi_y, A_y, l_y, u_y, stages, w_slack = assemble_step(
        J, xdot, qdot_unc, zr, has_zr, w, sigma_max, lo_env, hi_env, lo, hi, A, lo_r, hi_r, order, counts,
        scale_max, track_w, track_v, track_c, consts)
    y = np.empty(m + 1)
    qinfo = np.empty(INFO_SIZE)
    row_on = np.empty(l_y.shape[0])
    max_iter = int(consts[8]) if consts[8] > 0 else 4 * (m + 1 + 2 * l_y.shape[0])
    solve_step_qp(H, g, H_rel, g_rel, lo_y, hi_y, A_y, l_y, u_y, stages, w_slack, max_iter, y, qinfo, row_on)
    report_step_into(J, xdot, y, lo, hi, A, lo_r, hi_r, level, joint, order, counts, row_on, stages[int(qinfo[2])],
                     qinfo[0], qinfo[1], qinfo[3], consts, qdot, info, flags)
    flags_out[:] = flags
