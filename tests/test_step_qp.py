"""The step QP: the compiled dual active-set method against independent oracles, and its backends.

Oracles: a brute-force KKT solve over every active set (small problems: the unique optimum of a
strictly convex QP is the one feasible, dual-feasible active set with the lowest objective),
HiGHS for infeasibility, and the KKT conditions themselves (stationarity, primal and dual
feasibility, complementarity) for larger problems with ill-conditioned Hessians.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.optimize import linprog

from pnskit import PNS, JointLimits, load_arm
from pnskit.kernel.qp import QP_INFEASIBLE, QP_ITERATION_CAP, QP_OPTIMAL, active_set_qp
from pnskit.pns.step_qp import TASK_TOLERANCE, StepQP, stack_rows, tighten_box

ARM = load_arm()


def _brute_force(H, g, C, b, meq):
    """The optimum by enumerating active sets (None: infeasible)."""
    q, n = C.shape
    best = None
    for k in range(0, min(n - meq, q - meq) + 1):
        for S in itertools.combinations(range(meq, q), k):
            act = list(range(meq)) + list(S)
            if act:
                Ca = C[act]
                K = np.block([[H, -Ca.T], [Ca, np.zeros((len(act), len(act)))]])
                try:
                    sol = np.linalg.solve(K, np.concatenate([-g, b[act]]))
                except np.linalg.LinAlgError:
                    continue
                x, lam = sol[:n], sol[n:]
                if np.any(lam[meq:] < -1e-9):
                    continue
            else:
                x = np.linalg.solve(H, -g)
            if np.all(C[meq:] @ x - b[meq:] >= -1e-9) and np.all(np.abs(C[:meq] @ x - b[:meq]) < 1e-9):
                f = 0.5 * x @ H @ x + g @ x
                if best is None or f < best[0] - 1e-12:
                    best = (f, x)
    return best


def test_active_set_qp_matches_brute_force_kkt_on_1500_small_problems():
    rng = np.random.default_rng(0)
    optimal = infeasible = 0
    for _ in range(1500):
        n = int(rng.integers(1, 5))
        q = int(rng.integers(0, 8))
        meq = int(rng.integers(0, min(q, n) + 1)) if q else 0
        M = rng.normal(size=(n, n))
        H = M @ M.T + 0.1 * np.eye(n)
        g = rng.normal(size=n)
        C, b = rng.normal(size=(q, n)), rng.normal(size=q)
        x, lam = np.empty(n), np.empty(q)
        status, _ = active_set_qp(H, g, C, b, meq, 100, x, lam)
        ref = _brute_force(H, g, C, b, meq)
        if ref is None:
            assert status == QP_INFEASIBLE
            infeasible += 1
            continue
        assert status == QP_OPTIMAL
        np.testing.assert_allclose(x, ref[1], atol=1e-7 * (1 + np.abs(ref[1]).max()))
        optimal += 1
    assert optimal > 700 and infeasible > 300  # both outcomes are exercised


def test_active_set_qp_meets_kkt_on_ill_conditioned_box_and_row_problems():
    """n = 6–11, a box, up to 9 general rows (some duplicated), H with condition up to 1e9."""
    rng = np.random.default_rng(1)
    worst_iterations = 0
    for _ in range(1000):
        n = int(rng.integers(6, 12))
        U = np.linalg.qr(rng.normal(size=(n, n)))[0]
        H = U @ np.diag(10 ** rng.uniform(0, 9, size=n)) @ U.T
        H = 0.5 * (H + H.T)
        g = rng.normal(size=n) * 10 ** rng.uniform(0, 6)
        lo, hi = -rng.uniform(0.1, 2, n), rng.uniform(0.1, 2, n)
        k = int(rng.integers(0, 10))
        A, bl = rng.normal(size=(k, n)), -rng.uniform(0, 1, k)
        if k > 1 and rng.random() < 0.3:
            A[1], bl[1] = A[0], bl[0]
        C = np.vstack([np.eye(n), -np.eye(n), A])
        b = np.concatenate([lo, -hi, bl])
        x, lam = np.empty(n), np.empty(len(b))
        status, it = active_set_qp(H, g, C, b, 0, 200, x, lam)
        worst_iterations = max(worst_iterations, it)
        assert status != QP_ITERATION_CAP
        if status == QP_INFEASIBLE:
            res = linprog(np.zeros(n), A_ub=-C, b_ub=-b, bounds=[(None, None)] * n, method="highs")
            assert res.status == 2  # HiGHS agrees: no feasible point
            continue
        assert status == QP_OPTIMAL
        scale = 1 + np.abs(g).max() + np.abs(H).max() * np.abs(x).max()
        assert np.abs(H @ x + g - C.T @ lam).max() <= 1e-7 * scale  # stationarity
        s = C @ x - b
        assert s.min() >= -1e-9 * (1 + np.abs(b).max())  # primal feasibility
        assert lam.min() >= 0.0  # dual feasibility
        assert np.abs(lam * s).max() <= 1e-7 * (1 + np.abs(lam).max())  # complementarity
    assert worst_iterations < 60


def test_tighten_box_keeps_the_outer_box_and_is_never_empty():
    rng = np.random.default_rng(2)
    for _ in range(500):
        lo = rng.normal(size=5)
        hi = lo + rng.uniform(0, 1, 5)
        a, b = rng.normal(size=5), rng.normal(size=5)
        t_lo, t_hi = np.minimum(a, b), np.maximum(a, b)
        new_lo, new_hi = tighten_box(lo, hi, t_lo, t_hi)
        assert np.all(lo <= new_lo) and np.all(new_lo <= new_hi) and np.all(new_hi <= hi)
        meet = (t_lo <= hi) & (t_hi >= lo)
        np.testing.assert_array_equal(new_lo[meet], np.maximum(lo, t_lo)[meet])
        np.testing.assert_array_equal(new_hi[meet], np.minimum(hi, t_hi)[meet])


def _control_problems(n, seed):
    """Step problems from seeded control states (inside the envelope), with joint-limit rows."""
    rng = np.random.default_rng(seed)
    solver = PNS(ARM, constraints=[JointLimits(ARM, zone=0.3)], avoid_singularities=True)
    out = []
    while len(out) < n:
        q = ARM.random_configuration(rng)
        box = solver.envelope.box(q, np.zeros(8), 1e-3)
        qd = box.lower + rng.random(8) * (box.upper - box.lower)
        xdot = rng.normal(size=6) * rng.choice([0.02, 0.2, 2.0])
        pr = solver.build_problem(q, xdot, qdot_prev=qd, dt=1e-3)
        rows = solver._evaluate(pr.constraints, pr.state, pr.qdot_unconstrained)
        out.append((pr, rows))
    return out


def _held_task_feasible(J, xdot, lo, hi, rows) -> bool:
    """HiGHS: is there (q̇, s) in the (tightened) box with 0 ≤ s ≤ 1, the hard and safety rows on
    several joints (single-joint ones are the box's tightenings) and |J q̇ − s ẋ| ≤ TASK_TOLERANCE
    per row (the task rows as the module doc poses them)?"""
    A, lower, upper, level, _ = stack_rows(rows, 8)
    A_ub, b_ub = [], []
    for a, l_, u_, lev in zip(A, lower, upper, level):
        if lev == 2 or np.count_nonzero(a) < 2:
            continue
        if np.isfinite(u_):
            A_ub.append(np.r_[a, 0.0])
            b_ub.append(u_)
        if np.isfinite(l_):
            A_ub.append(-np.r_[a, 0.0])
            b_ub.append(-l_)
    task = np.hstack([J, -xdot[:, None]])
    A_ub += list(task) + list(-task)
    b_ub += [TASK_TOLERANCE] * 12
    res = linprog(np.zeros(9), A_ub=np.array(A_ub), b_ub=b_ub,
                  bounds=[(lo[k], hi[k]) for k in range(8)] + [(0.0, 1.0)], method="highs")
    return res.status == 0


def test_step_qp_keeps_the_task_exactly_when_highs_finds_it_feasible_and_daqp_agrees_where_it_solves():
    """The held task (phase 0) is used exactly when an independent LP (HiGHS) says it is feasible;
    DAQP (a dual active-set method in C) on the same problems gives the same command wherever it
    also holds the task (it reports some feasible problems infeasible, and runs into its iteration
    cap on others: counted, not hidden)."""
    ours, theirs = StepQP(np.ones(8)), StepQP(np.ones(8), backend="daqp")
    agree = daqp_false_infeasible = daqp_capped = 0
    for pr, rows in _control_problems(60, seed=3):
        args = (pr.state.jacobian, pr.xdot, pr.qdot_unconstrained, pr.z_r, float(pr.handled.sigma[0]),
                pr.box.lower, pr.box.upper, rows, not pr.handled.modified.any())
        a, b = ours.solve(*args), theirs.solve(*args)
        assert a.status in ("closed_form", "active_set")
        assert b.status in ("closed_form", "daqp", "daqp:iteration_cap")
        if a.status == "closed_form":
            continue
        if b.status == "daqp:iteration_cap":
            daqp_capped += 1
            continue
        feasible = _held_task_feasible(pr.state.jacobian, pr.xdot, a.lower, a.upper, rows)
        assert (a.relaxation == 0) == feasible
        if a.relaxation == b.relaxation:
            # DAQP's primal tolerance (10⁻⁶ per row) is wider than the task band (4·10⁻⁷): within
            # it the command may move by ~tolerance/σ_min
            np.testing.assert_allclose(a.qdot, b.qdot, atol=2e-5 * (1 + np.abs(a.qdot).max()))
            agree += 1
        else:
            assert feasible and b.relaxation > a.relaxation
            daqp_false_infeasible += 1
    assert agree >= 30, (agree, daqp_false_infeasible, daqp_capped)


def test_proxqp_reports_its_budget_and_the_command_stays_in_the_box():
    """ProxQP (the design card's default) within a bounded iteration count: on these problems it
    reaches its budget (the speed term's weight spreads H's diagonal over ~10⁸; the active-set
    methods are exact on it) — said in the status, and the command is still inside the box."""
    theirs = StepQP(np.ones(8), backend="proxqp")
    capped = 0
    for pr, rows in _control_problems(10, seed=4):
        b = theirs.solve(pr.state.jacobian, pr.xdot, pr.qdot_unconstrained, pr.z_r, float(pr.handled.sigma[0]),
                         pr.box.lower, pr.box.upper, rows, not pr.handled.modified.any())
        assert b.status in ("closed_form", "proxqp", "proxqp:iteration_cap", "proxqp:infeasible")
        capped += b.status == "proxqp:iteration_cap"
        assert np.all(b.qdot >= b.lower) and np.all(b.qdot <= b.upper)
    assert capped >= 1


def test_no_step_of_a_control_run_reaches_the_iteration_cap():
    """The compiled method terminates finitely: across seeded control steps (regular, singular and
    joint-limit starts, binding rows) no solve reaches its cap, and the iterations stay small."""
    worst = 0
    for pr, rows in _control_problems(150, seed=5):
        a = StepQP(np.ones(8)).solve(pr.state.jacobian, pr.xdot, pr.qdot_unconstrained, pr.z_r,
                                     float(pr.handled.sigma[0]), pr.box.lower, pr.box.upper, rows,
                                     not pr.handled.modified.any())
        assert not a.status.endswith("cap")
        worst = max(worst, a.iterations)
    assert worst <= 60
