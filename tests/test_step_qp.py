"""The step QP: the compiled dual active-set method against independent oracles, and its backends.

Oracles: a brute-force KKT solve over every active set (small problems: the unique optimum of a
strictly convex QP is the one feasible, dual-feasible active set with the lowest objective),
HiGHS for infeasibility, and the KKT conditions themselves (stationarity, primal and dual
feasibility, complementarity) for larger problems with ill-conditioned Hessians.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

import pnskit.pns.step_qp as step_qp_module
from oracles import envelope
from pnskit import PNS, InputError, JointLimits, load_arm
from pnskit.control import Planner
from pnskit.control.tasks import Task
from pnskit.kernel.control_step import FLAG_YIELDED, _tighten
from pnskit.kernel.qp import QP_INFEASIBLE, QP_ITERATION_CAP, QP_OPTIMAL, active_set_qp
from pnskit.pns.constraint import Rows
from pnskit.pns.step_qp import TASK_TOLERANCE, StepQP, available_backends, library_solve, proxsuite_solve, stack_rows

ARM = load_arm()
DATA = Path(__file__).parent / "data" / "tasks_rtr6.json"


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
    """The compiled step's box tightening (``kernel.control_step._tighten``, called as compiled) by one
    single-joint row per joint, ``t_lo ≤ a q̇_i ≤ t_hi`` with a coefficient a of either sign."""
    rng = np.random.default_rng(2)
    joint = np.arange(5, dtype=np.int64)
    level = np.zeros(5, np.int64)  # hard rows
    for _ in range(500):
        lo = rng.normal(size=5)
        hi = lo + rng.uniform(0, 1, 5)
        a, b = rng.normal(size=5), rng.normal(size=5)
        t_lo, t_hi = np.minimum(a, b), np.maximum(a, b)
        coef = rng.choice([-1.0, 1.0], 5) * 2.0 ** rng.integers(-3, 4, 5)  # powers of 2: a·t/a is t exactly
        # the row a q̇_i ∈ [r_lo, r_hi] that is q̇_i ∈ [t_lo, t_hi]
        r_lo, r_hi = np.where(coef > 0, coef * t_lo, coef * t_hi), np.where(coef > 0, coef * t_hi, coef * t_lo)
        new_lo, new_hi, flags = lo.copy(), hi.copy(), np.zeros(5, np.int64)
        _tighten(new_lo, new_hi, np.diag(coef), r_lo, r_hi, level, joint, 0, flags)
        assert np.all(lo <= new_lo) and np.all(new_lo <= new_hi) and np.all(new_hi <= hi)
        meet = (t_lo <= hi) & (t_hi >= lo)
        np.testing.assert_array_equal(new_lo[meet], np.maximum(lo, t_lo)[meet])
        np.testing.assert_array_equal(new_hi[meet], np.minimum(hi, t_hi)[meet])
        np.testing.assert_array_equal(flags & FLAG_YIELDED != 0, ~meet)  # a row the box overrides yields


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


def _args(pr, rows):
    return (pr.state.jacobian, pr.xdot, pr.qdot_unconstrained, pr.z_r, float(pr.handled.sigma[0]),
            pr.box.lower, pr.box.upper, rows, not pr.handled.modified.any())


def test_step_qp_keeps_the_task_exactly_when_highs_finds_it_feasible_and_daqp_agrees_where_it_solves():
    """The held task (phase 0) is used exactly when an independent LP (HiGHS) says it is feasible;
    DAQP (a dual active-set method in C, through qpsolvers) on the same problems gives the same
    command and the same binding rows wherever it holds the task at the same level (it reports some
    feasible problems infeasible, or finds no solution at all: counted, not hidden; its command then
    stays finite and inside the box)."""
    ours, theirs = StepQP(np.ones(8)), StepQP(np.ones(8), backend="daqp")
    agree = daqp_false_infeasible = daqp_none = 0
    for pr, rows in _control_problems(60, seed=3):
        a, b = ours.solve(*_args(pr, rows)), theirs.solve(*_args(pr, rows))
        assert a.status in ("closed_form", "active_set")
        assert b.status in ("closed_form", "daqp", "daqp:infeasible")
        assert np.isfinite(b.qdot).all() and np.all(b.qdot >= b.lower) and np.all(b.qdot <= b.upper)
        if a.status == "closed_form":
            continue
        feasible = _held_task_feasible(pr.state.jacobian, pr.xdot, a.lower, a.upper, rows)
        assert (a.relaxation == 0) == feasible
        if b.status == "daqp:infeasible":  # no solution even with every row relaxed
            assert b.relaxation >= 2
            daqp_none += 1
            continue
        if a.relaxation == b.relaxation:
            # DAQP's primal tolerance (10⁻⁶ per row) is wider than the task band (4·10⁻⁷): within
            # it the command may move by ~tolerance/σ_min
            np.testing.assert_allclose(a.qdot, b.qdot, atol=2e-5 * (1 + np.abs(a.qdot).max()))
            assert a.active == b.active
            agree += 1
        else:
            assert feasible and b.relaxation > a.relaxation
            daqp_false_infeasible += 1
    assert agree >= 45, (agree, daqp_false_infeasible, daqp_none)


def _seeded_qps(n_problems, seed):
    """Seeded QPs in the step's form ``C y ≥ b`` (:func:`pnskit.kernel.step_qp.step_constraints`): equalities
    first (general rows, sometimes a fixed variable), then a box (``owner = −1``) and general rows."""
    rng = np.random.default_rng(seed)
    for _ in range(n_problems):
        n = int(rng.integers(2, 10))
        M = rng.normal(size=(n, n))
        H = M @ M.T + 0.5 * np.eye(n)
        g = rng.normal(size=n) * 3.0
        lo, hi = -rng.uniform(0.1, 2, n), rng.uniform(0.1, 2, n)
        fixed = int(rng.integers(0, n)) if rng.random() < 0.2 else -1
        k, meq_rows = int(rng.integers(0, 8)), int(rng.integers(0, 3))
        E, e = rng.normal(size=(meq_rows, n)), rng.normal(size=meq_rows) * 0.2
        A, bl = rng.normal(size=(k, n)), -rng.uniform(0, 1, k)
        box_C, box_b = [], []
        for i in range(n):
            if i != fixed:
                box_C += [np.eye(n)[i], -np.eye(n)[i]]
                box_b += [lo[i], -hi[i]]
        fix_C = [np.eye(n)[fixed]] if fixed >= 0 else []
        C = np.vstack([*E, *fix_C, *box_C, *A]).reshape(-1, n)
        b = np.concatenate([e, [0.3 * lo[fixed]] if fixed >= 0 else [], box_b, bl])
        meq = meq_rows + len(fix_C)
        owner = np.concatenate([np.arange(meq_rows), -np.ones(len(fix_C) + len(box_C), np.int64),
                                meq_rows + np.arange(k)]).astype(np.int64)
        yield H, g, C, b, meq, owner


def test_library_backends_return_the_compiled_methods_solution_and_multipliers():
    """qpsolvers' DAQP and ProxQP (and ProxQP by proxsuite's own API) on seeded QPs with a box, general
    rows and equalities: the same optimum as the compiled active-set method, its multipliers mapped to
    its convention (``H y + g = Cᵀ lam``, lam ≥ 0 on the inequalities) and the same active rows; KKT
    stationarity of the mapped multipliers checked on its own (the signs of z, z_box, y). A feasible
    problem a library calls infeasible is counted (ProxQP with the box as bounds, through qpsolvers,
    does so on one of these), not hidden."""
    solvers = {"daqp": lambda *a: library_solve("daqp", *a), "proxqp": lambda *a: library_solve("proxqp", *a, 200),
               "proxsuite": lambda *a: proxsuite_solve(*a, 200)}
    solved = {k: 0 for k in solvers}
    missed = {k: 0 for k in solvers}
    infeasible = 0
    for H, g, C, b, meq, owner in _seeded_qps(200, seed=6):
        x, lam = np.empty(len(g)), np.empty(len(b))
        status, _ = active_set_qp(H, g, C, b, meq, 200, x, lam)
        if status == QP_INFEASIBLE:
            infeasible += 1
            assert not library_solve("daqp", H, g, C, b, meq, owner).found
            continue
        assert status == QP_OPTIMAL
        scale = 1.0 + np.abs(lam).max()
        for name, solve in solvers.items():
            sol = solve(H, g, C, b, meq, owner)
            if not sol.found:
                assert sol.x is None and sol.status == ":infeasible" and not sol.lam.any(), name
                missed[name] += 1
                continue
            assert np.abs(H @ sol.x + g - C.T @ sol.lam).max() <= 1e-5 * scale, name  # stationarity, our signs
            assert sol.lam[meq:].min() >= -1e-6 * scale, name
            np.testing.assert_allclose(sol.x, x, atol=1e-5 * (1 + np.abs(x).max()), err_msg=name)
            np.testing.assert_allclose(sol.lam, lam, atol=1e-4 * scale, err_msg=name)
            on = lam[meq:] > 1e-3 * scale
            np.testing.assert_array_equal(sol.lam[meq:] > 1e-3 * scale, on, err_msg=name)
            solved[name] += 1
    assert infeasible >= 5 and min(solved.values()) >= 100, (infeasible, solved)
    assert missed["daqp"] == missed["proxsuite"] == 0 and missed["proxqp"] <= 2, missed


def test_an_unknown_or_missing_backend_is_refused_when_the_solver_is_built():
    installed = available_backends()
    assert installed[0] == "active_set" and {"daqp", "proxqp"} <= set(installed)
    assert step_qp_module.BACKENDS == installed
    import qpsolvers.solvers

    known = sorted(n[: -len("_solve_problem")] for n in dir(qpsolvers.solvers) if n.endswith("_solve_problem"))
    missing = [n for n in known if n not in installed]
    for name in ["simplex_of_mine", *missing[:1]]:
        with pytest.raises(InputError, match=name) as err:
            StepQP(np.ones(8), backend=name)
        assert "daqp" in str(err.value) and "active_set" in str(err.value)
        with pytest.raises(InputError, match=name):
            PNS(ARM, qp=name)
    for bad in (3, ["daqp"], None):
        with pytest.raises(InputError, match="backend"):
            StepQP(np.ones(8), backend=bad)  # type: ignore[arg-type]


def test_daqp_without_a_box_matches_the_compiled_method():
    """The paper's step sends its inequality rows to the step QP with no box (±∞ bounds): through
    qpsolvers DAQP then gets no bound on q̇ and the same command and binding row as the compiled
    method (a seeded row ``a q̇ ≤ u`` that the closed form violates)."""
    rng = np.random.default_rng(8)
    ours, theirs = StepQP(np.ones(8)), StepQP(np.ones(8), backend="daqp")
    free = (np.full(8, -np.inf), np.full(8, np.inf))
    for pr, _ in _control_problems(20, seed=8):
        a = rng.normal(size=(1, 8))
        v = float((a @ pr.qdot_unconstrained)[0])
        cut = Rows.at_most(a, np.array([v - 0.05 * abs(v) - 1e-3]), ("cut",), level="safety")
        args = (pr.state.jacobian, pr.xdot, pr.qdot_unconstrained, pr.z_r, float(pr.handled.sigma[0]), *free,
                [cut], False)
        x, y = ours.solve(*args), theirs.solve(*args)
        assert x.status == "active_set" and y.status == "daqp" and x.relaxation == y.relaxation == 0
        assert x.active == y.active == ("cut",)
        np.testing.assert_allclose(y.qdot, x.qdot, atol=1e-9 * (1 + np.abs(x.qdot).max()))


def test_a_library_that_finds_no_solution_gives_a_finite_command_in_the_box():
    """DAQP stopped after one iteration (qp_max_iter=1) finds no solution at any stage: the status says
    ``:infeasible``, every level counts as relaxed (the task at least), and the command is the closed form clamped into the
    box — finite, inside the envelope, no NaN."""
    theirs = StepQP(np.ones(8), backend="daqp", max_iter=1)
    none = 0
    for pr, rows in _control_problems(10, seed=7):
        b = theirs.solve(*_args(pr, rows))
        assert np.isfinite(b.qdot).all() and np.all(b.qdot >= b.lower) and np.all(b.qdot <= b.upper)
        assert np.isfinite([b.task_scale, b.path_error, b.slack]).all()
        if b.status == "daqp:infeasible":
            np.testing.assert_array_equal(b.qdot, np.clip(pr.qdot_unconstrained, b.lower, b.upper))
            assert b.relaxation >= 2  # the last stage: every row relaxed, the task too
            none += 1
    assert none >= 5


def test_proxqp_reports_its_budget_and_the_command_stays_in_the_box():
    """ProxQP within a bounded iteration count, by proxsuite's API and through qpsolvers: on these
    problems it reaches its budget (the speed term's weight spreads H's diagonal over ~10⁸; the
    active-set methods are exact on it) — said in the status, and the command is still inside the box."""
    for qp in (StepQP(np.ones(8), backend="proxqp"), StepQP(np.ones(8), backend="proxqp", via_qpsolvers=True)):
        capped = 0
        for pr, rows in _control_problems(10, seed=4):
            b = qp.solve(*_args(pr, rows))
            assert b.status in ("closed_form", "proxqp", "proxqp:iteration_cap", "proxqp:infeasible")
            capped += b.status == "proxqp:iteration_cap"
            assert np.isfinite(b.qdot).all() and np.all(b.qdot >= b.lower) and np.all(b.qdot <= b.upper)
        assert capped >= 1


def test_a_planner_run_with_daqp_through_qpsolvers_stays_inside_the_envelope():
    """300 ticks of a stored approach task (near the map) with ``PNS(arm, avoid_singularities=True,
    qp="daqp")``: the step QPs are solved by DAQP (counted), the logged motion meets the envelope by
    finite differences of q (oracles.envelope) and the commanded speeds and accelerations, and the run
    follows the compiled solver's run of the same task (the same q to 10⁻⁶ rad)."""
    task = Task.from_dict(json.loads(DATA.read_text())["approach"][0])
    logs, statuses = {}, {}
    for qp in ("daqp", "active_set"):
        solver = PNS(ARM, avoid_singularities=True, qp=qp)
        seen: list[str] = []
        solve = solver.step_qp.solve

        def counted(*a, solve=solve, seen=seen, **k):
            sol = solve(*a, **k)
            seen.append(sol.status)
            return sol

        solver.step_qp.solve = counted
        logs[qp] = Planner(ARM, solver, monitor=None).run(task.q_start, task.reference(ARM), duration=0.3)
        statuses[qp] = seen
    log = logs["daqp"]
    assert len(log) >= 300 and log.completed
    assert sum(s.startswith("daqp") for s in statuses["daqp"]) >= 100, set(statuses["daqp"])
    assert np.isfinite(log.q).all() and np.isfinite(log.qdot).all()
    v, a, inside = envelope(ARM, log.t, log.q)
    assert v <= 1 + 1e-9 and a <= 1 + 1e-6 and inside
    assert np.all(np.abs(log.qdot) <= ARM.velocity_limit * (1 + 1e-12))
    qdd = np.diff(log.qdot, axis=0) / (log.t[1] - log.t[0])
    assert np.all(np.abs(qdd) <= ARM.acceleration_limit * (1 + 1e-9) + 1e-9)
    assert len(logs["active_set"]) == len(log)
    assert np.abs(log.q - logs["active_set"].q).max() <= 1e-6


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
