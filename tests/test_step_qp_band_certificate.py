"""The compiled step's proof that the task band is infeasible, against HiGHS and the stages in order.

Where the null-space solve (the task held exactly) is infeasible, :func:`pnskit.kernel.control_step._band_excluded`
widens the box and the rows by the band's reach and solves again; where that is infeasible too, the q̇
stages that hold the task are skipped. Checked here on seeded random steps whose box (q̇_prev ± a·dt)
may miss the task's subspace: (1) every proof is right — HiGHS finds no (q̇, s) in the box with the
rows, ``|J q̇ − s ẋ| ≤ tol`` and ``0 ≤ s ≤ s_max``; (2) the proof is not idle — it settles most steps
HiGHS finds infeasible; (3) where the null-space solve hands the step back (its Python
twin says so), the compiled step's command, flags, box and report (the iterations aside) are those of the
stages solved in order (:func:`~pnskit.kernel.control_step.solve_stages` on the same
assembled problem, no stage skipped, written back by the same report), bit for bit.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from pnskit.kernel.control_step import (
    _band_excluded,
    assemble_step,
    control_step_into,
    prepare_step,
    report_step_into,
    solve_stages,
)
from pnskit.kernel.step_records import StepBuffers, StepProblem
from pnskit.pns.step_qp import TASK_TOLERANCE
from test_nullspace_qp import CONSTS, _random_problem, _reduced


def _problem(rng):
    J, xdot, qdot_unc, zr, w, lo_env, hi_env, A, lo_r, hi_r, level, smax, track = _random_problem(rng, True)
    tw, tv, tc = (0.0, np.zeros(0), np.zeros(0)) if track is None else track
    sv = np.linalg.svd(J, compute_uv=False)
    return StepProblem(J, xdot, qdot_unc, zr, w, float(sv[0]), lo_env, hi_env, A, lo_r, hi_r, level, True,
                       float(smax), float(tw), tv, tc, np.ascontiguousarray(np.linalg.svd(J)[2].T))


def _band_feasible(qp, n_hs, n_task, with_soft, m):
    """HiGHS: is there y = (q̇, s) in the box with the hard and safety rows (and the soft rows) and the
    task band, all as the step QP poses them (``assemble_step``'s rows)?"""
    keep = np.zeros(len(qp.l), bool)
    keep[:n_hs + n_task] = True
    if with_soft:
        keep[:] = True
    A, lo, hi = qp.A[keep], qp.l[keep], qp.u[keep]
    A_ub, b_ub = np.vstack([A, -A]), np.r_[hi, -lo]
    fin = np.isfinite(b_ub)
    lp = linprog(np.zeros(m + 1), A_ub=A_ub[fin], b_ub=b_ub[fin], bounds=list(zip(qp.lower, qp.upper, strict=True)),
                 method="highs")
    assert lp.status in (0, 2), lp.message
    return lp.status == 0


def _in_order(p, consts):
    """The compiled step's outputs with the q̇ stages solved in order (no null-space solve, no proof)."""
    prep = prepare_step(p)
    qp = assemble_step(p, prep, consts)
    m, r = p.jacobian.shape[1], len(p.row_lower)
    y, on = np.empty(m + 1), np.empty(len(qp.l))
    n_hs = int(prep.counts[0] + prep.counts[1])
    rep = solve_stages(qp, n_hs, n_hs + p.jacobian.shape[0], 4 * (m + 1 + 2 * len(qp.l)), y, on, len(qp.l) + 1, 0)
    out = StepBuffers(np.empty(m), np.empty(r, np.int64), np.empty(m), np.empty(m))
    return out, report_step_into(p, prep, y, on, rep, consts, out)


def test_the_band_proof_is_right_where_it_is_made_and_the_command_is_the_stages_in_order():
    rng = np.random.default_rng(57)
    consts = CONSTS._replace(nullspace_first=True)
    proved = unproved = skipped_steps = 0
    for _ in range(200):
        p = _problem(rng)
        prep = prepare_step(p)
        if prep.closed:
            continue
        qp = assemble_step(p, prep, consts)
        n, m = p.jacobian.shape
        n_hs = int(prep.counts[0] + prep.counts[1])
        for with_soft in (False, True):
            excluded, _ = _band_excluded(qp, n_hs, with_soft, p, consts)
            feasible = _band_feasible(qp, n_hs, n, with_soft, m)
            assert not (excluded and feasible)  # (1) never a wrong proof
            if not feasible:
                proved += excluded
                unproved += not excluded
        m, r = p.jacobian.shape[1], len(p.row_lower)
        out = StepBuffers(np.empty(m), np.empty(r, np.int64), np.empty(m), np.empty(m))
        rep = control_step_into(tuple(p), tuple(consts), tuple(out))
        ref_out, ref = _in_order(p, consts)
        if not _reduced(p.jacobian, p.xdot, p.qdot_unc, prep.counts, qp).outcome.fallback:
            continue  # the null-space solve's command (the task held exactly): tests/test_nullspace_qp.py
        skipped_steps += rep.relaxation >= 1 and rep.iterations != ref.iterations
        # (3) the stages in order, bit for bit
        assert np.array_equal(out.qdot, ref_out.qdot) and np.array_equal(out.flags, ref_out.flags)
        assert np.array_equal(out.lower, ref_out.lower) and np.array_equal(out.upper, ref_out.upper)
        assert rep._replace(iterations=0) == ref._replace(iterations=0)
    # (2) the proof settles most of the infeasible bands (what it misses is solved in order, as before)
    assert proved >= 150 and unproved <= proved // 10, (proved, unproved)  # seed 57: 229 and 0
    assert skipped_steps >= 60, skipped_steps  # seed 57: 114
    assert TASK_TOLERANCE > 0.0  # the band the proof widens by (a zero band: the null-space problem itself)
