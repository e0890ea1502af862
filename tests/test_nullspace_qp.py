"""The step QP in null-space coordinates (``q̇ = s q̇_p + N t``) against independent oracles.

Oracles: numpy's SVD and pseudo-inverse for N and J⁺ẋ; the full step QP in y = (q̇, s) with the
task as the equality ``J q̇ = s ẋ`` — a KKT certificate solved in the full space by numpy (the active
set read off the optimum, stationarity with multipliers of the right sign by scipy's bounded least
squares) and the q̇-space compiled solve with a zero task band; HiGHS for the feasibility of the held
task; recorded steps of a control run compared with today's q̇-space solve.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.optimize import linprog, lsq_linear

import pnskit.pns.step_qp as step_qp_module
from pnskit import PNS, InputError, load_arm
from pnskit.control import Planner
from pnskit.control.tasks import Task
from pnskit.kernel.control_step import assemble_step, control_step_into, prepare_step
from pnskit.kernel.linalg import small_svd
from pnskit.kernel.nullspace_qp import NS_INFO_SIZE, exact_particular, solve_nullspace_basis_into
from pnskit.kernel.nullspace_qp import null_space as ns_basis
from pnskit.kernel.pns_core import pns_core
from pnskit.kernel.step_qp import solve_step_qp
from pnskit.kernel.step_records import StepBuffers, StepConstants, StepProblem
from pnskit.pns.nullspace_qp import ReducedOutcome, reduce_step, solve_reduced, solve_step_nullspace
from pnskit.pns.step_qp import (
    PATH_OVER_SPEED,
    SCALE_ATOL,
    SPEED_FLOOR,
    TASK_TOLERANCE,
    WEIGHT_HARD,
    WEIGHT_PATH,
    WEIGHT_SAFETY,
    WEIGHT_SOFT,
    WEIGHT_SPEED,
)

ARM = load_arm()
DATA = Path(__file__).parent / "data" / "tasks_rtr6.json"
#: The compiled step's constants as ``StepQP`` builds them (the null-space solve off: these tests call it).
CONSTS = StepConstants(WEIGHT_SPEED, WEIGHT_PATH, WEIGHT_SOFT, WEIGHT_SAFETY, WEIGHT_HARD, PATH_OVER_SPEED,
                       SPEED_FLOOR, SCALE_ATOL, 0, TASK_TOLERANCE)
#: The stored inputs' names → the problem record's fields (as ``tests/test_kernel_guards.py``).
FIELDS = {"J": "jacobian", "xdot": "xdot", "qdot_unc": "qdot_unc", "zr": "z_r", "w": "weights",
          "sigma_max": "sigma_max", "lo_env": "lower", "hi_env": "upper", "A": "A", "lo_r": "row_lower",
          "hi_r": "row_upper", "level": "level", "exact": "exact", "scale_max": "scale_max", "track_w": "track_weight",
          "track_v": "track_velocity", "track_c": "track_correction"}


def _assembled(J, xdot, qdot_unc, zr, w, lo_env, hi_env, A, lo_r, hi_r, level, scale_max=1.0, track=None,
               consts=CONSTS):
    """``(prepare_step's counts, assemble_step's problem)`` of one step (the closed form refused)."""
    tw, tv, tc = (0.0, np.zeros(0), np.zeros(0)) if track is None else track
    sv = np.linalg.svd(J, compute_uv=False)
    p = StepProblem(J, xdot, qdot_unc, zr, w, float(sv[0]), lo_env, hi_env, A, lo_r, hi_r, level, False,
                    float(scale_max), float(tw), tv, tc)
    prep = prepare_step(p)
    return prep.counts, assemble_step(p, prep, consts)


def _reduced(J, xdot, qdot_p, counts, asm):
    H, g, Hr, gr, lo_y, hi_y, A_y, l_y, u_y, _, w_slack = asm
    return solve_step_nullspace(J, xdot, qdot_p, H, g, Hr, gr, lo_y, hi_y, A_y, l_y, u_y, w_slack,
                                int(counts[0] + counts[1]), J.shape[0])


def _qspace(asm, m):
    """Today's compiled q̇-space solve of an assembled problem: ``(y, QPReport)``."""
    y, on = np.empty(m + 1), np.empty(len(asm.l))
    return y, solve_step_qp(asm, 4 * (m + 1 + 2 * len(asm.l)), y, on)


def _random_problem(rng, infeasible_box=False):
    """A random well-posed step: J (6 × m, σ ratio ≥ 0.05), B, z_r, a feasible point y0 = (s0 q̇_p + N t0, s0)
    of the held task inside the box and the general rows (hard, safety, soft), sometimes a tracked path
    and s_max < 1. ``infeasible_box``: the box of q̇_prev ± a·dt instead (q̇_prev random), which may miss
    the task's subspace at every s."""
    m = int(rng.choice([7, 8]))
    while True:
        J = rng.normal(size=(6, m))
        sv = np.linalg.svd(J, compute_uv=False)
        if sv[-1] > 0.05 * sv[0]:
            break
    xdot = rng.normal(size=6) * 0.3
    w = rng.uniform(0.5, 2.0, m)
    zr = rng.normal(size=m) * 0.5 if rng.random() < 0.6 else np.zeros(0)
    qdot_unc = pns_core(J, xdot, 1e-3, 1e-300, zr, w, False)[9]
    qp = np.linalg.pinv(J) @ xdot
    N = np.linalg.svd(J)[2][6:].T
    scale_max = 1.0 if rng.random() < 0.7 else float(rng.uniform(0.3, 1.0))
    s0 = float(rng.uniform(0.05, scale_max))
    q0 = s0 * qp + N @ rng.normal(size=m - 6) * 0.3
    if infeasible_box:
        centre = q0 + rng.normal(size=m) * rng.choice([0.05, 0.3])
        half = rng.uniform(0.02, 0.2, m)
        lo_env, hi_env = centre - half, centre + half
    else:
        lo_env, hi_env = q0 - rng.uniform(0.0, 0.4, m), q0 + rng.uniform(0.0, 0.4, m)
    r = int(rng.integers(0, 5))
    A = rng.normal(size=(r, m))
    v = A @ q0
    lo_r, hi_r = v - rng.uniform(0.0, 0.3, r), v + rng.uniform(0.0, 0.3, r)
    lo_r[rng.random(r) < 0.3] = -np.inf
    level = rng.integers(0, 3, r).astype(np.int64)
    track = (float(rng.uniform(0.1, 2.0)), rng.normal(size=m), rng.normal(size=m) * 0.1) if rng.random() < 0.3 \
        else None
    return J, xdot, qdot_unc, zr, w, lo_env, hi_env, A, lo_r, hi_r, level, scale_max, track


def _constraints_on_y(asm, n_hs, n_task):
    """The box and the non-task rows of the assembled problem as ``C y ≥ b``."""
    _, _, _, _, lo_y, hi_y, A_y, l_y, u_y, _, _ = asm
    keep = np.r_[np.arange(n_hs), np.arange(n_hs + n_task, len(l_y))].astype(int)
    eye = np.eye(len(lo_y))
    C = np.vstack([eye, -eye, A_y[keep], -A_y[keep]])
    b = np.concatenate([lo_y, -hi_y, l_y[keep], -u_y[keep]])
    fin = np.isfinite(b)
    return C[fin], b[fin]


def _kkt_certificate(asm, J, xdot, y, n_hs):
    """The full QP ``min ½yᵀHy + gᵀy, [J −ẋ] y = 0, C y ≥ b``: its equality-constrained QP with the constraints
    active at ``y`` as equalities, solved in y by scipy (the affine set ``M y = r`` as ``y_p + Z w`` from
    lstsq and ``null_space`` of the stacked M, then ``(ZᵀHZ) w = −Zᵀ(H y_p + g)``), then the multipliers of
    stationarity with μ ≥ 0 (bounded least squares). Returns ``(ŷ, stationarity residual / scale, min slack
    of C ŷ ≥ b, the conditioning bound ε‖∇f‖/λ_min(ZᵀHZ), max |Zᵀ∇f(y)| / scale at the given y)``."""
    H, g = asm[0], asm[1]
    C, b = _constraints_on_y(asm, n_hs, J.shape[0])
    E = np.hstack([J, -xdot[:, None]])
    act = C @ y - b <= 1e-12 * (1.0 + np.abs(b))
    Ca, ba = C[act], b[act]
    ne, na = len(E), int(act.sum())
    M = np.vstack([E, Ca])
    rhs = np.concatenate([np.zeros(ne), ba])
    y_p = np.linalg.lstsq(M, rhs, rcond=None)[0]
    Z = null_space(M, rcond=1e-12)
    y_hat = y_p
    for _ in range(3):  # Newton steps on the affine set: refine where ZᵀHZ spans the speed weight's ~10⁸
        if Z.shape[1]:
            y_hat = y_hat - Z @ np.linalg.solve(Z.T @ H @ Z, Z.T @ (H @ y_hat + g))
    grad = H @ y_hat + g
    # the optimum is defined to ε‖∇f‖/λ_min(ZᵀHZ) by any method (∇f carries the speed weight's ~10⁸)
    lam_min = float(np.linalg.eigvalsh(Z.T @ H @ Z).min()) if Z.shape[1] else np.inf
    cond = float(np.finfo(float).eps * np.linalg.norm(grad) / lam_min)
    scale = 1.0 + np.abs(g).max() + np.abs(H).max() * np.abs(y_hat).max()
    proj = float(np.abs(Z.T @ (H @ y + g)).max(initial=0.0) / scale)
    Mt = np.hstack([E.T, Ca.T])
    lb = np.r_[np.full(ne, -np.inf), np.zeros(na)]
    mult = lsq_linear(Mt, grad, bounds=(lb, np.full(ne + na, np.inf)), method="bvls", tol=1e-14).x
    return (y_hat, float(np.abs(Mt @ mult - grad).max() / scale), float((C @ y_hat - b).min(initial=0.0)), cond,
            proj)


def test_null_space_and_particular_solution_match_numpy_also_rank_deficient_and_zero():
    """N (orthonormal, J N = 0, dimension m − rank) and J⁺ẋ against numpy's SVD and pinv, with a
    rank-deficient J (a repeated row, a zero column) and J = 0 (σ_max = 0: rank 0, N = I, J⁺ẋ = 0,
    nothing divides by zero)."""
    rng = np.random.default_rng(11)
    for case in range(60):
        m = int(rng.integers(6, 10))
        J = rng.normal(size=(6, m))
        if case % 3 == 1:
            J[5] = J[4]  # rank 5
        if case % 3 == 2:
            J[:, 0] = 0.0
            J[3] = 2.0 * J[1] - J[2]
        xdot = rng.normal(size=6)
        rtol = 1e-10
        _, s, V, rank = ns_basis(J, rtol)
        assert rank == np.linalg.matrix_rank(J, tol=rtol * np.linalg.svd(J, compute_uv=False)[0])
        N = V[:, rank:]
        np.testing.assert_allclose(N.T @ N, np.eye(m - rank), atol=1e-13)
        assert np.abs(J @ N).max(initial=0.0) <= 1e-12 * np.abs(J).max()
        np.testing.assert_allclose(exact_particular(J, xdot, rtol), np.linalg.pinv(J, rcond=rtol) @ xdot,
                                   atol=1e-10 * (1 + np.abs(np.linalg.pinv(J, rcond=rtol) @ xdot).max()))
    Z = np.zeros((6, 8))
    _, s, V, rank = ns_basis(Z, 1e-10)
    assert rank == 0 and np.all(s == 0.0)
    np.testing.assert_allclose(V.T @ V, np.eye(8), atol=1e-15)
    assert np.all(exact_particular(Z, np.ones(6), 1e-10) == 0.0)


def test_reduced_optimum_is_the_full_qps_optimum_on_240_random_problems():
    """On 240 seeded well-posed steps (m = 7 or 8, box, hard/safety/soft rows, a tracked path and
    s_max < 1 on some): the reduced optimum lifted to q̇ = s q̇_p + N t holds J q̇ = s ẋ (to 1e-10), and
    in the full space (m + 1 variables, the task as an equality) it satisfies the KKT conditions — its
    projected gradient is at rounding (≤ 1e-14 of the scale), the equality QP of its active set solved by
    scipy returns it to 1e-8 or to that QP's own conditioning ε‖∇f‖/λ_min(ZᵀHZ) where larger (the speed
    weight's gradient ~10⁸: up to ~5e-8), stationarity holds with μ ≥ 0 to 1e-12 of the scale, the
    constraints to 1e-12 — and the q̇-space compiled solve with a zero task band returns the same (q̇, s)
    to the same level. DAQP solves every one and agrees to 1e-8; ProxQP holds the task on about half and
    there agrees in s and the objective, not in t (its tolerance barely resolves the criterion)."""
    rng = np.random.default_rng(21)
    worst = {"kkt": 0.0, "zero band": 0.0, "stationarity": 0.0, "projected gradient": 0.0, "daqp": 0.0, "proxqp": 0.0}
    solved = {"daqp": 0, "proxqp": 0}
    binding = 0
    for _ in range(240):
        J, xdot, qdot_unc, zr, w, lo_env, hi_env, A, lo_r, hi_r, level, smax, track = _random_problem(rng)
        m = J.shape[1]
        counts, asm = _assembled(J, xdot, qdot_unc, zr, w, lo_env, hi_env, A, lo_r, hi_r, level, smax, track)
        n_hs = int(counts[0] + counts[1])
        red = _reduced(J, xdot, qdot_unc, counts, asm)
        assert red.outcome is ReducedOutcome.HELD and red.qdot is not None
        y = np.r_[red.qdot, red.task_scale]
        assert np.abs(J @ red.qdot - red.task_scale * xdot).max() <= 1e-10 * (1 + np.abs(xdot).max())
        y_hat, stat, slack, cond, proj = _kkt_certificate(asm, J, xdot, y, n_hs)
        worst["kkt"] = max(worst["kkt"], float(np.abs(y_hat - y).max()))
        assert np.abs(y_hat - y).max() <= max(1e-8, cond)
        worst["stationarity"] = max(worst["stationarity"], stat)
        worst["projected gradient"] = max(worst["projected gradient"], proj)
        assert slack >= -1e-12
        zero = CONSTS._replace(task_tolerance=0.0)
        asm0 = _assembled(J, xdot, qdot_unc, zr, w, lo_env, hi_env, A, lo_r, hi_r, level, smax, track, zero)[1]
        y0, info0 = _qspace(asm0, m)
        assert info0.status == 0 and info0.relax_from == len(asm0.l)
        worst["zero band"] = max(worst["zero band"], float(np.abs(y0 - y).max()))
        binding += int((np.abs(red.qdot - asm[4][:m]) < 1e-9).any() or (np.abs(red.qdot - asm[5][:m]) < 1e-9).any())
        problem = reduce_step(J, xdot, qdot_unc, *asm[:9], asm[10], n_hs, 6)
        same = solve_reduced(problem)
        assert same.qdot is not None
        np.testing.assert_allclose(same.qdot, red.qdot, atol=1e-12)
        for b in solved:
            sol = solve_reduced(problem, b)
            if sol.outcome is ReducedOutcome.HELD and sol.qdot is not None and sol.z is not None:
                solved[b] += 1
                worst[b] = max(worst[b], float(np.abs(sol.qdot - red.qdot).max()))
                f_ref, f = 0.5 * y @ asm[0] @ y + asm[1] @ y, 0.5 * sol.z @ problem.H @ sol.z + problem.g @ sol.z
                worst[b + " objective"] = max(worst.get(b + " objective", 0.0), (f - f_ref) / abs(f_ref))
                worst[b + " s"] = max(worst.get(b + " s", 0.0), abs(sol.task_scale - red.task_scale))
    assert worst["kkt"] <= 5e-8 and worst["stationarity"] <= 1e-12 and worst["projected gradient"] <= 1e-14, worst
    assert worst["zero band"] <= 5e-8, worst
    assert binding >= 150  # the box binds on most: the problems are not the unconstrained optimum
    assert solved["daqp"] == 240 and worst["daqp"] <= 1e-8, (solved, worst)
    # ProxQP declares many of these infeasible (the speed weight ~10⁸ on s stays in the reduced H): counted.
    # Where it solves, s and the objective agree, but t only to ~1e-2: within its tolerance (10⁻⁹ on the
    # scaled problem) the criterion, ~10⁻⁸ of the objective, is barely resolved
    assert solved["proxqp"] >= 100 and worst["proxqp s"] <= 1e-8 and worst["proxqp objective"] <= 1e-10, worst
    assert worst["daqp objective"] <= 1e-11, worst  # y- against z-space evaluation of f ~ 10⁸: rounding


def _largest_scale(J, xdot, lo_y, hi_y, A, lo_r, hi_r, rows):
    """HiGHS: max s over (q̇, s) with J q̇ = s ẋ, the box on y and the selected rows (status 2: none)."""
    m = J.shape[1]
    Ay = np.hstack([A[rows], np.zeros((int(rows.sum()), 1))])
    A_ub, b_ub = np.vstack([Ay, -Ay]), np.r_[hi_r[rows], -lo_r[rows]]
    fin = np.isfinite(b_ub)
    c = np.zeros(m + 1)
    c[m] = -1.0
    return linprog(c, A_ub=A_ub[fin] if fin.any() else None, b_ub=b_ub[fin] if fin.any() else None,
                   A_eq=np.hstack([J, -xdot[:, None]]), b_eq=np.zeros(6), bounds=list(zip(lo_y, hi_y, strict=True)),
                   method="highs")


def test_an_infeasible_held_task_is_reported_exactly_where_highs_finds_none():
    """Boxes of q̇_prev ± a·dt around a random q̇_prev (the start under acceleration limits): the reduced
    solve says INFEASIBLE (the caller's fallback) exactly where HiGHS finds no (q̇, s) with J q̇ = s ẋ,
    0 ≤ s ≤ s_max, the box and the hard and safety rows; where every row holds, the reduced s is HiGHS's
    largest s with every row to 1e-6 (the speed weight ~10⁸ keeps s at its largest feasible value)."""
    rng = np.random.default_rng(31)
    infeasible = feasible = 0
    for _ in range(150):
        J, xdot, qdot_unc, zr, w, lo_env, hi_env, A, lo_r, hi_r, level, smax, track = _random_problem(rng, True)
        counts, asm = _assembled(J, xdot, qdot_unc, zr, w, lo_env, hi_env, A, lo_r, hi_r, level, smax, track)
        red = _reduced(J, xdot, qdot_unc, counts, asm)
        lp = _largest_scale(J, xdot, asm[4], asm[5], A, lo_r, hi_r, level < 2)  # never relaxed: hard, safety
        assert lp.status in (0, 2)
        if lp.status == 2:
            assert red.outcome is ReducedOutcome.INFEASIBLE and red.outcome.fallback and red.qdot is None
            infeasible += 1
            continue
        assert not red.outcome.fallback
        feasible += 1
        if red.outcome is ReducedOutcome.HELD:  # every row held: the largest s with the soft rows too
            lp = _largest_scale(J, xdot, asm[4], asm[5], A, lo_r, hi_r, level >= 0)
            assert lp.status == 0 and abs(red.task_scale - (-lp.fun)) <= 1e-6
    assert infeasible >= 30 and feasible >= 30, (infeasible, feasible)


def _record_kernel_inputs(monkeypatch) -> list:
    """A list that fills with ``(StepProblem, StepConstants)`` copies of every call of the compiled control
    step the step QP makes, until ``monkeypatch.undo()`` (the entry is wrapped; the kernel is not edited)."""
    recorded: list = []
    original = step_qp_module.control_step_fields_into

    def record(problem, constants, out):
        recorded.append((StepProblem(*(np.array(x, copy=True) if isinstance(x, np.ndarray) else x
                                       for x in problem)), StepConstants(*constants)))
        return original(problem, constants, out)

    monkeypatch.setattr(step_qp_module, "control_step_fields_into", record)
    # the composed step (the one-call step poses the same problems: tests/test_avoidance_step.py)
    monkeypatch.setattr(PNS, "_fused_step", lambda self, *a: None)
    monkeypatch.setattr(PNS, "path_step", lambda self, *a: None)  # and the one-call tick, which is the same step
    return recorded


def _recorded_steps(monkeypatch, task_index=0, duration=0.3):
    """The inputs of every compiled control step of a stored approach run (near the map), recorded by
    wrapping the kernel entry the step QP calls (the kernel is not edited)."""
    recorded = _record_kernel_inputs(monkeypatch)
    task = Task.from_dict(json.loads(DATA.read_text())["approach"][task_index])
    Planner(ARM, PNS(ARM, avoid_singularities=True), monitor=None).run(task.q_start, task.reference(ARM),
                                                                        duration=duration)
    monkeypatch.undo()
    return recorded


def test_recorded_control_steps_reduced_against_todays_q_space_solve(monkeypatch):
    """Every QP step of 0.3 s of a stored approach run near the map: the reduced solve holds the task
    wherever today's q̇-space solve does. Against today's solve (the task as a ±4·10⁻⁷ band) the command
    differs by up to ~10⁻⁵ rad/s on every step, because today's optimum sits on the band's edge (it uses
    the band to raise s); against the same q̇-space solve with a zero band it is the same to 1e-9."""
    steps = _recorded_steps(monkeypatch)
    n = held = differ = 0
    worst_dq = worst_ds = worst_zero = 0.0
    for p, consts in steps:
        prep = prepare_step(p)
        if prep.closed:
            continue
        n += 1
        J, xdot, qdot_unc, counts = p.jacobian, p.xdot, p.qdot_unc, prep.counts
        m = J.shape[1]
        asm = assemble_step(p, prep, consts)
        y, info = _qspace(asm, m)
        red = _reduced(J, xdot, qdot_unc, counts, asm)
        qd, inf = np.empty(m), np.empty(NS_INFO_SIZE)  # given the SVD (the PNS core's V): the same
        solve_nullspace_basis_into(J, xdot, small_svd(J)[2], 6, qdot_unc, *asm[:9], asm[10],
                                   int(counts[0] + counts[1]), 6, 0, qd, inf)
        if red.qdot is not None:
            assert inf[0] == 0 and np.abs(qd - red.qdot).max() <= 1e-12
        today_held = info.status == 0 and info.relax_from >= int(counts[0] + counts[1]) + J.shape[0]
        assert red.outcome.fallback == (not today_held)
        if not (today_held and y[m] > 0 and red.task_scale > 0):
            continue
        held += 1
        assert red.qdot is not None and red.path_error <= 1e-9
        assert abs(np.abs(J @ y[:m] - y[m] * xdot).max() - TASK_TOLERANCE) <= 1e-12  # today's: on the band edge
        dq = float(np.abs(red.qdot - y[:m]).max())
        worst_dq, worst_ds = max(worst_dq, dq), max(worst_ds, abs(red.task_scale - y[m]))
        differ += dq > 1e-6
        y0, _ = _qspace(assemble_step(p, prep, consts._replace(task_tolerance=0.0)), m)
        worst_zero = max(worst_zero, float(np.abs(y0 - np.r_[red.qdot, red.task_scale]).max()))
    assert n >= 100 and held >= 100, (n, held)
    assert worst_zero <= 1e-9, worst_zero
    assert worst_dq <= 1e-4 and worst_ds <= 1e-4, (worst_dq, worst_ds)
    assert differ >= held // 2  # the band's effect is on (nearly) every step, not an outlier


def test_bad_options_are_refused_with_the_name():
    J = np.random.default_rng(0).normal(size=(6, 8))
    problem = reduce_step(J, np.ones(6), np.zeros(8), np.eye(9), np.zeros(9), np.eye(9), np.zeros(9), -np.ones(9),
                          np.ones(9), np.zeros((0, 9)), np.zeros(0), np.zeros(0), np.zeros(0), 0, 0)
    assert problem.T.shape == (9, 3) and problem.rank == 6
    with pytest.raises(InputError, match="rank_rtol"):
        reduce_step(J, np.ones(6), np.zeros(8), np.eye(9), np.zeros(9), np.eye(9), np.zeros(9), -np.ones(9),
                    np.ones(9), np.zeros((0, 9)), np.zeros(0), np.zeros(0), np.zeros(0), 0, 0, rank_rtol=0.0)
    with pytest.raises(InputError, match="simplex_of_mine"):
        solve_reduced(problem, "simplex_of_mine")
    with pytest.raises(InputError, match="simplex_of_mine"):
        solve_reduced(problem, "simplex_of_mine", via_qpsolvers=True)
    with pytest.raises(InputError, match="max_iter"):
        solve_reduced(problem, "daqp", max_iter=0)


def test_degenerate_steps_divide_by_nothing():
    """The tick of issue 21's home-pose reproduction that once divided by zero (stored kernel inputs), a
    zero constraint row, and J = 0 (σ_max = 0: rank 0, N = I, q̇_p = 0): the reduced solve raises nothing and
    returns a finite command or a fallback."""
    data = dict(np.load(Path(__file__).parent / "data" / "step_degenerate_home.npz"))
    d = {k: (v.item() if v.ndim == 0 else v) for k, v in data.items()}
    m = d["J"].shape[1]
    cases = [d]
    zero_row = dict(d, A=np.vstack([d["A"], np.zeros((1, m))]), lo_r=np.r_[d["lo_r"], -1.0],
                    hi_r=np.r_[d["hi_r"], 1.0], level=np.r_[d["level"], 1].astype(np.int64))
    cases += [zero_row, dict(d, J=np.zeros_like(d["J"]), qdot_unc=np.zeros(m))]
    for c in cases:
        p = StepProblem(**{f: c[k] for k, f in FIELDS.items()})._replace(exact=False,
                                                                         sigma_max=max(c["sigma_max"], 0.0))
        prep = prepare_step(p)
        lo, hi, counts = prep.lower, prep.upper, prep.counts
        consts = StepConstants(*(int(v) if f == "max_iter" else float(v)
                                 for f, v in zip(StepConstants._fields, c["consts"])))  # stored: the first 10
        asm = assemble_step(p, prep, consts)
        for qp in (c["qdot_unc"], exact_particular(c["J"], c["xdot"], 1e-12)):
            red = _reduced(c["J"], c["xdot"], qp, counts, asm)
            if red.outcome.fallback:
                assert red.qdot is None
                continue
            assert red.qdot is not None and np.isfinite(red.qdot).all() and np.isfinite(red.task_scale)
            assert np.all(red.qdot >= lo - 1e-9) and np.all(red.qdot <= hi + 1e-9)


def test_the_fallback_is_reported_where_highs_finds_the_held_task_infeasible_at_the_singular_home_pose(monkeypatch):
    """Control steps leaving the bundled arm's singular home pose (issue 21's reproduction, two directions
    of E at 5 cm/s, 0.1 s of reference each (longer runs: the reference waits while s < 1); rank J = 5 at
    the start; ≤ ~300 of the steps and every one it hands back): with q̇_p = J⁺ẋ, the reduced solve reports
    the fallback exactly where HiGHS finds no (q̇, s) with J q̇ = s J J⁺ẋ, the box and the hard and safety rows — except on near-singular
    steps (σ_min/σ_max < 10⁻⁵, |J⁺ẋ| ~ 10⁴ rad/s: the feasible set is s ≈ 0 without interior, which HiGHS
    accepts at its 10⁻⁷ tolerance): counted, at most 1 %."""
    from pnskit.control.reference import ConstantTwist

    recorded = _record_kernel_inputs(monkeypatch)
    qh = np.r_[0.0, 0.3, np.zeros(6)]
    for a in (np.pi / 4, np.pi):
        v = 0.05 * np.array([np.cos(a) * np.cos(0.5), np.sin(a) * np.cos(0.5), -np.sin(0.5)])
        ref = ConstantTwist(start=ARM.placement(qh), twist_value=np.r_[v, 0, 0, 0], duration=0.1)
        Planner(ARM, PNS(ARM, avoid_singularities=True), monitor=None).run(qh, ref)
    monkeypatch.undo()
    agree = near_singular = fallback = 0
    every = max(1, len(recorded) // 300)
    for k, (p, consts) in enumerate(recorded):  # ≤ ~300 steps and every fallback: one LP each
        prep = prepare_step(p)
        if prep.closed:
            continue
        J, xdot, counts = p.jacobian, p.xdot, prep.counts
        asm = assemble_step(p, prep, consts)
        n_hs = int(counts[0] + counts[1])
        qp = exact_particular(J, xdot, 1e-12)
        red = solve_step_nullspace(J, xdot, qp, *asm[:9], asm[10], n_hs, 6, rank_rtol=1e-12)
        if k % every and not red.outcome.fallback:
            continue
        A_h = np.vstack([asm[6][:n_hs], -asm[6][:n_hs]])
        b_h = np.r_[asm[8][:n_hs], -asm[7][:n_hs]]
        fin = np.isfinite(b_h)
        lp = linprog(np.zeros(9), A_ub=A_h[fin] if fin.any() else None, b_ub=b_h[fin] if fin.any() else None,
                     A_eq=np.hstack([J, -(J @ qp)[:, None]]), b_eq=np.zeros(6),
                     bounds=list(zip(asm[4], asm[5], strict=True)), method="highs")
        assert lp.status in (0, 2)
        fallback += red.outcome.fallback
        if red.outcome.fallback == (lp.status == 2):
            agree += 1
            continue
        sv = np.linalg.svd(J, compute_uv=False)
        assert red.outcome.fallback and sv[-1] < 1e-5 * sv[0], (red.outcome, sv[-1] / sv[0])
        near_singular += 1
    assert agree >= 150 and fallback >= 10 and near_singular <= 0.01 * (agree + near_singular), \
        (agree, fallback, near_singular)


def _both(p, consts):
    """The compiled step with the null-space solve off and on: ``[(q̇, flags, box, report)] × 2``."""
    res = []
    for first in (False, True):
        m, r = p.jacobian.shape[1], len(p.row_lower)
        out = StepBuffers(np.empty(m), np.empty(r, np.int64), np.empty(m), np.empty(m))
        rep = control_step_into(tuple(p), tuple(consts._replace(nullspace_first=first)), tuple(out))
        res.append((out.qdot.copy(), out.flags.copy(), (out.lower.copy(), out.upper.copy()), rep))
    return res


def _same(r0, r1):
    """Two step reports alike but for the iterations (the null-space solve, and where it proves the band
    infeasible the stages it skips, change their count, not the outcome)."""
    return r0._replace(iterations=0) == r1._replace(iterations=0)


def test_the_step_wired_null_space_first_holds_the_task_exactly_and_falls_back_unchanged(monkeypatch):
    """The compiled control step with ``nullspace_first`` on every recorded step of 0.3 s of an approach run
    (the PNS core's V passed through the problem): where no singular value was modified and the reduced
    problem holds the task with s > 0, the command holds J q̇ = s ẋ to 1e-9 (today's: on its ±4·10⁻⁷ band),
    lies in the tightened box exactly, differs from today's by ≤ 1e-4 rad/s in q̇ and s, with the same
    relaxation and the same rows flagged; every other step (closed form, modified σ, fallback) is today's
    to the bit. Then random steps whose box misses the held task (q̇_prev ± a·dt): the reduced problem is
    infeasible and the command is today's q̇-space one, bit for bit (the iterations aside)."""
    steps = _recorded_steps(monkeypatch)
    reduced = same = flags_differ = 0
    worst = 0.0
    for p, consts in steps:
        assert p.right_vectors.shape == (p.jacobian.shape[1],) * 2
        (q0, f0, box0, r0), (q1, f1, box1, r1) = _both(p, consts)
        np.testing.assert_array_equal(box0[0], box1[0])
        assert np.all(q1 >= box1[0]) and np.all(q1 <= box1[1])
        if np.array_equal(q0, q1) and _same(r0, r1) and np.array_equal(f0, f1):
            same += 1
            continue
        assert p.exact and r1.status == 0 and r1.task_scale > 0
        reduced += 1
        assert r1.path_error <= 1e-9 * (1 + np.abs(p.xdot).max()), r1
        assert np.abs(p.jacobian @ q1 - r1.task_scale * p.xdot).max() <= 1e-9
        assert r1.relaxation == r0.relaxation and r0.relaxation < 2
        worst = max(worst, float(np.abs(q1 - q0).max()), abs(r1.task_scale - r0.task_scale))
        flags_differ += not np.array_equal(f0, f1)
    assert reduced >= 100 and worst <= 1e-4, (reduced, same, worst)
    assert flags_differ == 0, flags_differ
    rng = np.random.default_rng(41)
    fallback = 0
    for _ in range(60):
        J, xdot, qdot_unc, zr, w, lo_env, hi_env, A, lo_r, hi_r, level, smax, track = _random_problem(rng, True)
        tw, tv, tc = (0.0, np.zeros(0), np.zeros(0)) if track is None else track
        sv = np.linalg.svd(J, compute_uv=False)
        p = StepProblem(J, xdot, qdot_unc, zr, w, float(sv[0]), lo_env, hi_env, A, lo_r, hi_r, level, True,
                        float(smax), float(tw), tv, tc, np.ascontiguousarray(np.linalg.svd(J)[2].T))
        counts, asm = _assembled(J, xdot, qdot_unc, zr, w, lo_env, hi_env, A, lo_r, hi_r, level, smax, track)
        if not _reduced(J, xdot, qdot_unc, counts, asm).outcome.fallback:
            continue
        fallback += 1
        (q0, f0, _, r0), (q1, f1, _, r1) = _both(p, CONSTS)
        assert np.array_equal(q0, q1) and np.array_equal(f0, f1) and _same(r0, r1)
    assert fallback >= 10, fallback
