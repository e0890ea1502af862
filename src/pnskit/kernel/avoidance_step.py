"""A control step with the singularity-distance layer in one compiled call.

``pnskit.PNS(arm, avoid_singularities=True)``'s control step composes, in Python, the envelope box,
the distance query of eq. (9), the repulsive force of eq. (10) (a preference of criterion 6), the PNS
core (eqs. 12–13 and the null-space optimum of criterion 6), the braking-aware sphere's rows (eq. 11 and
its speed cap), the conditioning guard's row and the step QP (:mod:`.control_step`). Each part is a
compiled kernel; :func:`avoidance_step_into` calls them in that order from one entry, so that the
tick pays one dispatch instead of a dozen and none of the Python between them. The arithmetic is the
kernels' own, in the same order, on the same inputs: the command is the composed step's bit for bit
(``tests/test_avoidance_step.py`` compares every field on seeded runs).

The Python side (:mod:`pnskit.avoidance.fused`) packs the terms' constants once
(:func:`avoidance_step_into`'s ``terms``) and turns the outputs into the step's result; the PNS solver
(:mod:`pnskit.pns.solver`) takes this path where its terms are exactly that layer's and the inputs
are clean, and the composed path everywhere else.

Row order (as the composed step stacks them): the sphere's radial rows (its safety rows, then its
soft rows — the escape pushes and the profile rows — in the kernel's order), its speed cap (one row per
joint of the map: box tightenings), then the guard's (``guard:no_deeper`` before ``guard:escape`` where
both are made). Each row's label is an index into the terms' label table: the M members' safety,
escape and profile labels, the cap's, then :data:`LABEL_GUARD_SAFETY` and the others at its end.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .buffers import matrix_at, vector_at
from .conditioning import GUARD_NONE, GUARD_RATCHET_ESCAPE, GUARD_SAFETY, guard_row_into
from .control_step import FLAG_ACTIVE, FLAG_RELAXED, FLAG_YIELDED, control_step_into
from .envelope import envelope_box_into
from .map_query import map_query_into
from .rank_projection import tracked_distance_into
from .repulsion import repulsion_into
from .sphere_rows import ROW_SAFETY, ROW_SOFT, sphere_step_into
from .step import _pns_buffer, buffer_size, buffer_views
from .step_records import STATUS_UNSOUND

#: Offsets of the guard's labels after the sphere's ``3M + n_cap`` in the label table.
LABEL_GUARD_SAFETY, LABEL_GUARD_ESCAPE, LABEL_GUARD_NO_DEEPER = 0, 1, 2
#: The rows' level codes (:data:`pnskit.pns.step_qp._LEVEL_CODE`).
_SAFETY, _SOFT = 1, 2
#: A status of :func:`avoidance_step_into` besides the step QP's: an input not finite (or a twist or tracked
#: path of entries ≥ 10⁹⁹: the composed step scales those), nothing done.
STATUS_NOT_CLEAN = -10
#: A status of :func:`avoidance_step_into`: the command overflowed (the composed step re-solves it scaled).
STATUS_OVERFLOW = -11
#: ``meta`` columns of a mapped family (:func:`avoidance_step_into`'s ``families``).
F_MEMBER, F_LB_ROW, F_KEEP, F_N, F_PIN, F_P, F_COMBOS, F_B, F_REL, F_R, F_CODIM, F_TRACK = range(12)


@njit(cache=True)
def _clean(a, bound):
    """Every entry of ``a`` finite and below ``bound`` in magnitude."""
    for i in range(a.shape[0]):
        if not abs(a[i]) < bound:
            return False
    return True


@njit(cache=True)
def _state_radius(qdot_prev, dt, d_safe, speed_cap, cap_radius, cap_target, cap_a, joints, acc, vlim):
    """The sphere's query radius of this step [rad] (``SafetySphere.state_radius``): d_safe, or where
    its cap could bind for the fastest the map's joints can move in this step (|q̇_prev| + a dt within
    their speed limits), ``d_f + v²/(2 a_c) + v dt``, at most the cap's whole zone."""
    if not speed_cap:
        return d_safe
    v2 = 0.0
    for i in range(joints.shape[0]):
        reach = acc[i] * dt + (abs(qdot_prev[joints[i]]) if qdot_prev.shape[0] else 0.0)
        lim = vlim[i]
        v = reach if reach < lim else lim
        v2 += v * v
    v = math.sqrt(v2)
    need = cap_target + v2 / (2.0 * cap_a) + v * dt
    r = cap_radius if cap_radius < need else need  # min(need, cap_radius) as Python's min
    return r if r > d_safe else d_safe  # max(d_safe, r) as Python's max


@njit(cache=True)
def _query(q, radius, query, families, dm, idx, d, off, br):
    """The distance query of ``SingularityDistance`` (eq. 9): the members within ``radius``, their
    distances, offsets q_sing − q and branches into ``idx``, ``d``, ``off``, ``br``; returns their
    number, or −1 where the Lipschitz bound of the last evaluation proves none is within ``radius``
    (nothing evaluated). ``query[-1]`` (nq + 2,) holds that evaluation's q, its smallest lower bound
    and whether it exists (updated here). The mapped families are tracked over the run
    (:func:`.rank_projection.tracked_distance_into`: ``families``' ``track`` buffer, the family's part from
    its ``F_TRACK`` column, updated here; ``screens`` starts a query)."""
    (has_stack, C, v, S2, pad, row_member, n_fast, rel_int, rel_float, rel_rev, iters, max_step, refine,
     all_bounded, margin, ref) = query
    (chain, keep, rev, pins, combos, rel, meta, p_iters, p_step, p_refine, p_tol, p_seed, track, screens) = families
    nq = q.shape[0]
    if ref[nq + 1] > 0.5 and ref[nq] - radius > 0.0:
        s = 0.0
        for j in range(nq):
            e = q[j] - ref[j]
            s += e * e
        if math.sqrt(s) < ref[nq] - radius - margin:
            return -1
    k = 0
    if has_stack:
        k, _ = map_query_into(q, radius, False, C, v, S2, pad, row_member, n_fast, rel_int, rel_float, rel_rev,
                              iters, max_step, refine, dm, idx, d, off, br)
    if meta.shape[0]:
        for f in range(meta.shape[0]):
            row = meta[f, F_LB_ROW]
            if row >= 0 and not dm[row] < radius:
                continue
            o, n = meta[f, F_KEEP], meta[f, F_N]
            po, P = meta[f, F_PIN], meta[f, F_P]
            co, B = meta[f, F_COMBOS], meta[f, F_B]
            ro, R = meta[f, F_REL], meta[f, F_R]
            to = meta[f, F_TRACK]
            df, bf, _ = tracked_distance_into(q, radius, chain, keep[o:o + n], rev[o:o + n], pins[po:po + P],
                                              combos[co:co + B * P].reshape((B, P)), rel[ro:ro + R],
                                              meta[f, F_CODIM], p_iters, p_step, p_refine, p_tol, p_seed, screens,
                                              track[to:], off[k])
            if df < radius:
                idx[k] = meta[f, F_MEMBER]
                d[k] = df
                br[k] = bf
                k += 1
    for j in range(nq):
        ref[j] = q[j]
    lb = 0.0
    if all_bounded:  # the smallest lower bound (NaN if one is, inf if there is none), as _smallest
        lb = math.inf
        for i in range(dm.shape[0]):
            if math.isnan(dm[i]):
                lb = math.nan
                break
            if dm[i] < lb:
                lb = dm[i]
    ref[nq] = lb
    ref[nq + 1] = 1.0
    return k


@njit(cache=True)
def avoidance_step_into(q, jacobian, chain, xdot, qdot_prev, dt, scale_max, track, core, box, query, families,
                        terms, constants, work):
    """One control step of ``PNS(arm, avoid_singularities=True)`` (module doc).

    Args:
        q: (m,) the configuration; ``jacobian`` (6, m) J at q, or (0, 0): J and the frame's placement
            from ``chain`` (the solver's compiled chain).
        xdot: (6,) the commanded twist; ``qdot_prev`` (m,) the previous command, or (0,) at rest;
            ``dt`` [s] the control period; ``scale_max`` the largest task scale of the step.
        track: ``(W, v, c, √(B² + W))`` of a tracked joint path (W = 0 and (0,) arrays: none).
        core: ``(ε, σ floor, B's diagonal, B = I)`` of the PNS core (eqs. 12–13).
        box: the envelope's ``(v, a, lower, upper, use_v, use_a, use_p)`` (:func:`.envelope_box_into`).
        query, families: the distance query's stacked members and mapped families (``_query``).
        terms: ``(sphere, force, guard)`` constants (:mod:`pnskit.avoidance.fused` documents each).
        constants: the step QP's :class:`~.step_records.StepConstants` as a plain tuple.
        work: ``(kept, kept_int, scratch, scratch_int)``, float64 and int64 arrays of the lengths
            :func:`buffer_sizes` gives, laid out as ``_views`` reads them: what the result keeps (written
            fresh each step) and the step's scratch (the pack's own).

    Returns:
        ``(σ_crit, box consistent, query radius [rad], query count (−1: skipped), force families, families q is
        on, rows, active rows, relaxed rows, yielded rows (their labels listed in the int scratch), status,
        unsound row, iterations, relaxation, slack, task scale, path error)``. A status below 0 other than the
        closed form's (:data:`STATUS_NOT_CLEAN`, :data:`STATUS_OVERFLOW`, ``STATUS_UNSOUND``) means no command:
        the composed step validates, scales or reports.
    """
    sphere, (f_d_safe, f_gain), guard = terms
    (out, lo, hi, dm, idx, d, off, br, force, A, row_lo, row_hi, level, label, qdot, flags, t_lo, t_hi, s_A, s_b,
     s_kind, s_family, cap, g_row, g_out, label_out) = _views(q.shape[0], sphere[15], sphere[12].shape[0],
                                                              query[4].shape[0], work)
    d_safe, speed_cap, cap_radius, cap_target, cap_a, cap_joints, cap_acc, cap_vlim, on_map = (
        sphere[1], sphere[8], sphere[9], sphere[10], sphere[11], sphere[12], sphere[13], sphere[14], sphere[16])
    epsilon, sigma_floor, weights, unit = core
    tw, tv, tc, track_w = track
    m = q.shape[0]
    if not (_clean(q, math.inf) and _clean(xdot, 1e99) and _clean(qdot_prev, math.inf) and _clean(tv, 1e99)
            and _clean(tc, 1e99)):
        return (0.0, True, 0.0, -1, 0, 0, 0, 0, 0, 0, STATUS_NOT_CLEAN, -1, 0, 0, 0.0, 0.0, 0.0)
    consistent = envelope_box_into(q, qdot_prev, dt, box[0], box[1], box[2], box[3], box[4], box[5], box[6], lo, hi)
    radius = _state_radius(qdot_prev, dt, d_safe, speed_cap, cap_radius, cap_target, cap_a, cap_joints, cap_acc,
                           cap_vlim)
    k = _query(q, radius, query, families, dm, idx, d, off, br)
    kk = k if k > 0 else 0
    n_force = repulsion_into(d[:kk], off[:kk], f_d_safe, f_gain, on_map, force)
    zr, zr_arg, w, u = _preference(force, weights, unit, tw, tv, tc, track_w)
    use_chain = jacobian.shape[0] == 0
    if not use_chain:
        for i in range(6):
            for j in range(m):
                out[i * m + j] = jacobian[i, j]
    sc = _pns_buffer(m, xdot, epsilon, sigma_floor, zr_arg, w, u, out, chain, use_chain, q)
    J, _, _, U, s, V, _, maskf, _, _, _, _, qdot_unc, _, _ = buffer_views(out, m)
    exact = True
    for a in range(maskf.shape[0]):
        if maskf[a] > 0.5:
            exact = False
    r = 0
    if kk > 0:
        r = _sphere_rows(d[:kk], off[:kk], idx, qdot_unc, dt, sphere, A, row_lo, row_hi, level, label, s_A, s_b,
                         s_kind, s_family, cap)
    if guard[0]:
        r = _guard_rows(J, U, s, V, lo, hi, dt, guard, 3 * sphere[15] + cap_joints.shape[0],
                        r, A, row_lo, row_hi, level, label, g_row, g_out)
    problem = (J, xdot, qdot_unc, zr, weights, s[0], lo, hi, A[:r], row_lo[:r], row_hi[:r], level[:r], exact,
               scale_max, tw, tv, tc, V)
    rep = control_step_into(problem, constants, (qdot, flags[:r], t_lo, t_hi))
    status = rep.status
    if not _clean(qdot, math.inf) and status != STATUS_UNSOUND:
        status = STATUS_OVERFLOW
    n_on = 0
    for i in range(kk):
        if d[i] <= on_map:
            n_on += 1
    na = nr = ny = 0
    if status != STATUS_UNSOUND:
        na, nr, ny = _listed(flags[:r], label[:r], label_out)
    return (sc, consistent, radius, k, n_force, n_on, r, na, nr, ny, status, rep.unsound_row, rep.iterations,
            rep.relaxation, rep.slack, rep.task_scale, rep.path_error)


def buffer_sizes(m: int, n_members: int, n_cap: int, n_pad: int) -> tuple[int, int, int, int]:
    """The lengths of :func:`avoidance_step_into`'s four ``work`` arrays (``_views``) for m joints, a map of
    ``n_members`` members and ``n_pad`` stacked rows, ``n_cap`` joints under the sphere's cap."""
    size = buffer_size(m)
    rows = 2 * n_members + n_cap + 2
    kept = size + 5 * m + n_members + n_members * m
    scratch = n_pad + m + rows * m + 2 * rows + 2 * n_members * m + 2 * n_members + 1 + m + 2
    return kept, 2 * n_members, scratch, 3 * rows + 4 * n_members + 2 * rows


@njit(cache=True)
def _views(m, n_members, n_cap, n_pad, work):
    """The step's arrays as views of ``work = (kept, kept_int, scratch, scratch_int)``: what the result keeps
    (the PNS buffer of :func:`.step.step_layout`, the box, the query's distances and offsets, the command and
    its tightened box; the query's members and branches) and the step's scratch (sizes: :func:`buffer_sizes`)."""
    kept, kept_i, scratch, scratch_i = work
    rows = 2 * n_members + n_cap + 2
    out, o = vector_at(kept, 0, buffer_size(m))
    lo, o = vector_at(kept, o, m)
    hi, o = vector_at(kept, o, m)
    d, o = vector_at(kept, o, n_members)
    off, o = matrix_at(kept, o, n_members, m)
    qdot, o = vector_at(kept, o, m)
    t_lo, o = vector_at(kept, o, m)
    t_hi, o = vector_at(kept, o, m)
    idx, o = vector_at(kept_i, 0, n_members)
    br, o = vector_at(kept_i, o, n_members)
    dm, o = vector_at(scratch, 0, n_pad)
    force, o = vector_at(scratch, o, m)
    A, o = matrix_at(scratch, o, rows, m)
    row_lo, o = vector_at(scratch, o, rows)
    row_hi, o = vector_at(scratch, o, rows)
    s_A, o = matrix_at(scratch, o, 2 * n_members, m)
    s_b, o = vector_at(scratch, o, 2 * n_members)
    cap, o = vector_at(scratch, o, 1)
    g_row, o = vector_at(scratch, o, m)
    g_out, o = vector_at(scratch, o, 2)
    level, o = vector_at(scratch_i, 0, rows)
    label, o = vector_at(scratch_i, o, rows)
    flags, o = vector_at(scratch_i, o, rows)
    s_kind, o = vector_at(scratch_i, o, 2 * n_members)
    s_family, o = vector_at(scratch_i, o, 2 * n_members)
    label_out, o = vector_at(scratch_i, o, 2 * rows)
    return (out, lo, hi, dm, idx, d, off, br, force, A, row_lo, row_hi, level, label, qdot, flags, t_lo, t_hi, s_A,
            s_b, s_kind, s_family, cap, g_row, g_out, label_out)


@njit(cache=True)
def _preference(force, weights, unit, tw, tv, tc, track_w):
    """``(z_r, the PNS core's z_r, its weights, B = I)``: z_r = B v of the force v (criterion 6); with a
    tracked path (W > 0) the core takes ``B' z' = (B z_r + W(v_ref + c)) / √(B² + W)`` on ``√(B² + W)``."""
    m = force.shape[0]
    zr = force.copy()
    if not unit:
        for j in range(m):
            zr[j] = weights[j] * force[j]
    if not tw > 0.0:
        return zr, zr, weights, unit
    arg = np.empty(m)
    for j in range(m):
        b = zr[j] if unit else weights[j] * zr[j]
        arg[j] = (b + tw * (tv[j] + tc[j])) / track_w[j]  # track_w = √(B² + W) > 0
    return zr, arg, track_w, False


@njit(cache=True)
def _sphere_rows(d, off, idx, qdot_unc, dt, sphere, A, row_lo, row_hi, level, label, s_A, s_b, s_kind, s_family,
                 cap):
    """The braking-aware sphere's rows at q̇_unc (:func:`.sphere_step_into`): its radial rows, the safety
    ones first, then the soft escapes, then its speed cap (one row per joint of the map) from row 0 on;
    returns the number of rows."""
    (inv_acc, d_safe, d_circ, floor, k_out, kappa, smooth, escape, speed_cap, _, cap_target, cap_a, cap_joints,
     _, _, n_members, on_map) = sphere
    m = qdot_unc.shape[0]
    n_cap = cap_joints.shape[0] if speed_cap else 0
    nr = sphere_step_into(d, off, qdot_unc, inv_acc, on_map, d_safe, d_circ, floor, k_out, kappa, smooth, dt,
                          cap_target if n_cap else 0.0, cap_a, escape, n_cap, s_A, s_b, s_kind, s_family, cap)
    r = 0
    for pass_kind in range(2):
        for i in range(nr):
            safety = s_kind[i] == ROW_SAFETY
            if safety != (pass_kind == 0):
                continue
            for j in range(m):
                A[r, j] = s_A[i, j]
            row_lo[r] = -math.inf
            row_hi[r] = s_b[i]
            level[r] = _SAFETY if safety else _SOFT
            label[r] = idx[s_family[i]] + (0 if safety else (n_members if s_kind[i] == ROW_SOFT else 2 * n_members))
            r += 1
    c = cap[0]
    if n_cap and math.isfinite(c):
        for i in range(n_cap):
            for j in range(m):
                A[r, j] = 0.0
            A[r, cap_joints[i]] = 1.0
            row_lo[r] = -c
            row_hi[r] = c
            level[r] = _SAFETY
            label[r] = 3 * n_members + i
            r += 1
    return r


@njit(cache=True)
def _guard_rows(J, U, s, V, lo, hi, dt, guard, base, r, A, row_lo, row_hi, level, label, g_row, g_out):
    """The conditioning guard's rows (:func:`.guard_row_into`) from the core's SVD and the step's box, after
    row ``r`` (``base``: where its labels start); returns the number of rows."""
    _, revolute, zone, ratio_min, g_floor, rate, max_escape, g_kappa, g_inv_acc = guard
    m = V.shape[0]
    in_zone = s[s.shape[0] - 1] < zone * ratio_min * s[0]
    kind = guard_row_into(J, U, s, V, revolute, lo, hi, True, in_zone, ratio_min, g_floor, rate, dt, max_escape,
                          g_kappa, g_inv_acc, g_row, g_out)
    if kind == GUARD_NONE:
        return r
    if kind == GUARD_RATCHET_ESCAPE:
        for j in range(m):
            A[r, j] = g_row[j]
        row_lo[r] = 0.0
        row_hi[r] = math.inf
        level[r] = _SAFETY
        label[r] = base + LABEL_GUARD_NO_DEEPER
        r += 1
    for j in range(m):
        A[r, j] = g_row[j]
    row_lo[r] = g_out[0]
    row_hi[r] = math.inf
    level[r] = _SAFETY if kind == GUARD_SAFETY else _SOFT
    label[r] = base + (LABEL_GUARD_SAFETY if kind == GUARD_SAFETY else LABEL_GUARD_ESCAPE)
    return r + 1


@njit(cache=True)
def _listed(flags, label, out):
    """The labels of the rows that bind, are not met after a relaxation, and yielded, each in row order,
    into ``out`` as ``[active | relaxed | yielded]``; returns their counts."""
    na = nr = ny = 0
    for i in range(flags.shape[0]):
        na += 1 if flags[i] & FLAG_ACTIVE else 0
        nr += 1 if flags[i] & FLAG_RELAXED else 0
        ny += 1 if flags[i] & FLAG_YIELDED else 0
    ia, ir, iy = 0, na, na + nr
    for i in range(flags.shape[0]):
        if flags[i] & FLAG_ACTIVE:
            out[ia] = label[i]
            ia += 1
        if flags[i] & FLAG_RELAXED:
            out[ir] = label[i]
            ir += 1
        if flags[i] & FLAG_YIELDED:
            out[iy] = label[i]
            iy += 1
    return na, nr, ny
