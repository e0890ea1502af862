"""The PNS step: KKT equivalence, constraint rows, singular configurations, baselines, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from pnskit import (
    PNS,
    ConfigurationControl,
    DampedLeastSquares,
    GradientProjection,
    JointLimits,
    PseudoInverse,
    load_arm,
)
from pnskit.pns import ConstraintRows
from pnskit.pns.step_qp import TASK_TOLERANCE
from pnskit.singularity import PUBLISHED

ARM = load_arm()
L2 = next(m for m in PUBLISHED if m.name == "L2")


def kkt(J, B, z_r, xdot):
    """Independent solve of min ½‖Bq̇ − z_r‖² s.t. J q̇ = ẋ (full KKT system)."""
    m, n = J.shape[1], J.shape[0]
    K = np.block([[B.T @ B, J.T], [J, np.zeros((n, n))]])
    rhs = np.concatenate([B.T @ z_r, xdot])
    return np.linalg.solve(K, rhs)[:m]


class RandomRows:
    """A constraint proposing fixed random rows A q̇ = b."""

    name = "random"

    def __init__(self, A, b, urgency=None):
        self.A, self.b = np.atleast_2d(A), np.atleast_1d(b)
        self.urgency = np.arange(len(self.b), 0, -1, dtype=float) if urgency is None else np.asarray(urgency)

    def rows(self, q, qdot_unconstrained):
        labels = tuple(f"r{i}" for i in range(len(self.b)))
        return ConstraintRows(self.A, self.b, self.urgency, labels)


def test_regular_steps_equal_independent_kkt_solution():
    rng = np.random.default_rng(0)
    cases = 0
    while cases < 1200:
        q = ARM.random_configuration(rng)
        J = ARM.jacobian(q)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.01:
            continue  # near a singularity: eq. 13 may act, not this test's subject
        w = rng.uniform(0.1, 5.0, ARM.nq)
        xdot = rng.normal(size=6) * rng.uniform(0.01, 3)
        z_r = rng.normal(size=ARM.nq) if cases % 3 else None
        r = PNS(ARM, weights=w).step(q, xdot, z_r)
        assert not r.modified.any()
        ref = kkt(J, np.diag(w), np.zeros(ARM.nq) if z_r is None else z_r, xdot)
        np.testing.assert_allclose(r.qdot, ref, atol=1e-8, rtol=0)
        assert np.abs(J @ r.qdot - xdot).max() < 1e-10
        assert r.task_error < 1e-10
        cases += 1


def test_default_is_minimum_norm_and_matches_pinv():
    rng = np.random.default_rng(1)
    solver = PNS(ARM)
    for _ in range(50):
        q = ARM.random_configuration(rng)
        xdot = rng.normal(size=6)
        J = ARM.jacobian(q)
        r = solver.step(q, xdot)
        if not r.modified.any():
            np.testing.assert_allclose(r.qdot, np.linalg.pinv(J) @ xdot, atol=1e-9)
        np.testing.assert_allclose(r.singular_values, np.linalg.svd(J, compute_uv=False), rtol=1e-10, atol=1e-14)


def test_preferences_compose_into_z_r():
    rng = np.random.default_rng(2)
    w = rng.uniform(0.5, 2, ARM.nq)
    cc = ConfigurationControl(ARM, q_pref=ARM.random_configuration(rng), gain=2.0)
    extra = rng.normal(size=ARM.nq)
    with_pref = PNS(ARM, weights=w, preferences=[cc])
    plain = PNS(ARM, weights=w)
    for _ in range(20):
        q = ARM.random_configuration(rng)
        xdot = rng.normal(size=6)
        a = with_pref.step(q, xdot, z_r=extra)
        b = plain.step(q, xdot, z_r=w * cc(q) + extra)
        np.testing.assert_allclose(a.qdot, b.qdot, atol=1e-12)


def test_configuration_control_pulls_towards_preference_with_zero_task():
    q_pref = np.array([0.3, 0.2, 0.4, -0.5, 0.9, 0.3, 0.7, -0.2])
    cc = ConfigurationControl(ARM, q_pref=q_pref, gain=1.0, max_velocity=0.5)
    solver = PNS(ARM, preferences=[cc])
    q = np.array([0.0, 0.3, 0.5, -0.2, 1.0, 0.0, 0.5, 0.0])
    e0 = np.linalg.norm(q - q_pref)
    p0 = ARM.placement(q)
    errors = [e0]
    for _ in range(300):
        q = q + 0.01 * solver.step(q, np.zeros(6)).qdot
        errors.append(np.linalg.norm(q - q_pref))
    # the end point did not move (task ẋ = 0) but the posture error decreased
    # monotonically (gradient method: d/dt ½‖q − q_pref‖² = −K‖Nᵀ(q − q_pref)‖² ≤ 0)
    assert np.linalg.norm(ARM.placement(q).translation - p0.translation) < 1e-3
    assert np.all(np.diff(errors) <= 1e-9)
    assert errors[-1] < e0 - 0.02
    # saturation of the P-controllers
    v = cc(q_pref + 10.0)
    np.testing.assert_allclose(v, -0.5)


def test_feasible_constraint_rows_met_and_budget_reported():
    rng = np.random.default_rng(4)
    solver = PNS(ARM)
    for _ in range(300):
        q = ARM.random_configuration(rng)
        xdot = rng.normal(size=6)
        A = rng.normal(size=(3, ARM.nq))
        b = rng.normal(size=3)
        r = solver.step(q, xdot, constraints=[RandomRows(A, b)])
        # two rows fit (m − n = 2), the least urgent is dropped for the budget
        assert r.active_constraints == ("r0", "r1")
        assert r.dropped_constraints == ("r2",) and r.drop_reasons == ("budget",)
        assert np.abs(A[:2] @ r.qdot - b[:2]).max() < 1e-8
        # the task is untouched by the rows (J N = 0)
        if not r.modified.any():
            assert r.task_error < 1e-9
        assert r.qp_status == "kkt"  # eq. (7) in closed form: no iterative solver


def test_single_row_is_optimal_under_the_row():
    """One row: the result is the KKT solution with the row appended to J."""
    rng = np.random.default_rng(5)
    w = rng.uniform(0.5, 2, ARM.nq)
    solver = PNS(ARM, weights=w)
    for _ in range(100):
        q = ARM.random_configuration(rng)
        J = ARM.jacobian(q)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.01:
            continue
        xdot, a, beta = rng.normal(size=6), rng.normal(size=ARM.nq), rng.normal()
        z_r = rng.normal(size=ARM.nq)
        r = solver.step(q, xdot, z_r, constraints=[RandomRows(a, beta)])
        ref = kkt(np.vstack([J, a]), np.diag(w), z_r, np.append(xdot, beta))
        np.testing.assert_allclose(r.qdot, ref, atol=1e-8)


def test_dependent_and_ineffective_rows_are_dropped_with_reason():
    rng = np.random.default_rng(6)
    q = ARM.random_configuration(rng)
    J = ARM.jacobian(q)
    a = rng.normal(size=ARM.nq)
    rows = RandomRows(np.vstack([a, 2 * a, J[0]]), np.array([0.1, 0.2, 0.0]), urgency=[3, 2, 1])
    r = PNS(ARM).step(q, rng.normal(size=6), constraints=[rows])
    assert r.active_constraints == ("r0",)
    assert dict(zip(r.dropped_constraints, r.drop_reasons)) == {"r1": "dependent", "r2": "no_null_space_effect"}
    assert abs(a @ r.qdot - 0.1) < 1e-8
    # the consistent duplicate is met as well
    assert abs(2 * a @ r.qdot - 0.2) < 1e-8


@pytest.mark.parametrize("manifold", PUBLISHED, ids=lambda m: m.name)
def test_exact_singularities_give_bounded_finite_velocity(manifold):
    rng = np.random.default_rng(7)
    solver = PNS(ARM)
    for q in manifold.sample(8, rng=rng):
        xdot = rng.normal(size=6)
        r = solver.step(q, xdot)
        assert np.isfinite(r.qdot).all()
        assert r.modified.any()
        assert np.all(r.singular_values_modified >= r.sigma_crit)
        assert np.linalg.norm(r.qdot) <= 2 * np.linalg.norm(xdot) / r.sigma_crit


def test_at_L2_pns_is_bounded_and_plain_pinv_is_not():
    rng = np.random.default_rng(8)
    solver, pinv = PNS(ARM), PseudoInverse(ARM)
    for q in L2.sample(12, rng=rng):
        assert abs(q[2] % np.pi) < 1e-12 or abs(q[2] % np.pi - np.pi) < 1e-12  # SH ∈ {0, π}
        xdot = rng.normal(size=6)
        r = solver.step(q, xdot)
        bound = 2 * np.linalg.norm(xdot) / r.sigma_crit
        assert np.linalg.norm(r.qdot) <= bound
        with np.errstate(all="ignore"):
            plain = pinv.step(q, xdot).qdot
        assert not np.isfinite(plain).all() or np.linalg.norm(plain) > 1e6 * bound
    # and close to L2 (1e-7 rad away) the plain pseudo-inverse grows like 1/distance
    q = L2.sample(1, rng=rng)[0]
    q[4] += 1e-7
    xdot = rng.normal(size=6)
    assert np.linalg.norm(pinv.step(q, xdot).qdot) > 1e5 * np.linalg.norm(xdot)
    assert np.linalg.norm(solver.step(q, xdot).qdot) <= 2 * np.linalg.norm(xdot) / solver.step(q, xdot).sigma_crit


def test_weighted_bound_and_task_error_independent_of_null_space_part():
    rng = np.random.default_rng(9)
    for q in L2.sample(10, rng=rng):
        w = rng.uniform(0.2, 4, ARM.nq)
        xdot = rng.normal(size=6)
        r_w = PNS(ARM, weights=w).step(q, xdot, rng.normal(size=ARM.nq))
        r_0 = PNS(ARM).step(q, xdot)
        # ‖B q̇‖ ≤ ‖B q̇_p‖ (t = 0 is admissible) ⇒ ‖q̇‖ ≤ κ(B) ‖ẋ‖/σ_crit
        assert np.linalg.norm(PNS(ARM, weights=w).step(q, xdot).qdot) <= w.max() / w.min() * np.linalg.norm(
            xdot
        ) / r_0.sigma_crit * (1 + 1e-12)
        assert abs(r_w.task_error - r_0.task_error) < 1e-9 * max(1, r_0.task_error)
        # the residual is the analytic one along the propped-up direction
        U_x = np.linalg.svd(ARM.jacobian(q))[0].T @ xdot
        s, sm = r_0.singular_values, r_0.singular_values_modified
        assert abs(r_0.task_error - np.linalg.norm((s / sm - 1) * U_x)) < 1e-9


def test_velocity_limits_hold_and_the_task_is_time_scaled_not_bent():
    """Envelope > task: |q̇| ≤ v always; the full task when some t allows it (checked by an
    independent LP), else the largest scale s < 1 with the direction kept (J q̇ = s ẋ)."""
    rng = np.random.default_rng(10)
    solver = PNS(ARM, velocity_limits=True)
    lim = ARM.velocity_limit
    seen_full = seen_scaled = 0
    for i in range(120):
        q = ARM.random_configuration(rng)
        xdot = rng.normal(size=6) * rng.uniform(0.05, 2.0)
        r = solver.step(q, xdot)
        assert np.all(np.abs(r.qdot) <= lim * (1 + 1e-12))
        J = ARM.jacobian(q)
        # independent oracle: the largest s with some q̇ in the box and |J q̇ − s ẋ| ≤ the task
        # tolerance per row (the step QP's task rows), by HiGHS on (q̇, s); and with the task held exactly
        # (J q̇ = s ẋ, the null-space solve's problem): the command's s lies between the two, to 1e-7
        task = np.hstack([J, -xdot[:, None]])
        box = [(-v, v) for v in lim] + [(0.0, 1.0)]
        lp = linprog(np.r_[np.zeros(8), -1.0], A_ub=np.vstack([task, -task]), b_ub=np.full(12, TASK_TOLERANCE),
                     bounds=box, method="highs")
        exact = linprog(np.r_[np.zeros(8), -1.0], A_eq=task, b_eq=np.zeros(6), bounds=box, method="highs")
        assert lp.status == 0 and exact.status == 0
        assert exact.x[-1] - 1e-7 <= r.task_scale <= lp.x[-1] + 1e-7
        if r.modified.any():
            continue
        assert np.linalg.norm(J @ r.qdot - r.task_scale * xdot) < 1e-6  # √6 × the per-row band
        if r.task_scale == 1.0:
            seen_full += 1
        else:
            seen_scaled += 1
    assert seen_full > 10 and seen_scaled > 10


def test_envelope_needs_a_period_and_checks_its_inputs():
    q, xdot = ARM.random_configuration(11), np.full(6, 3.0)
    with pytest.raises(ValueError, match="need the control period"):
        PNS(ARM, acceleration_limits=True).step(q, xdot)
    with pytest.raises(ValueError, match="dt"):
        PNS(ARM).step(q, xdot, dt=0.0)
    with pytest.raises(ValueError, match="qdot_prev"):
        PNS(ARM).step(q, xdot, qdot_prev=np.full(8, np.nan), dt=1e-3)
    with pytest.raises(ValueError, match="qdot_prev"):
        PNS(ARM).step(q, xdot, qdot_prev=np.zeros(8))  # without dt
    r = PNS.paper(ARM).step(q, xdot, dt=1e-3)  # the paper's method by name: no envelope
    assert r.envelope == "" and r.task_scale == 1.0 and np.abs(r.qdot).max() > ARM.velocity_limit.max()


def test_a_step_depends_only_on_its_arguments():
    """No warm start and no per-step state on the solver: the same step gives the same bits after
    other steps ran, in the paper's step and in a control step with binding rows."""
    rng = np.random.default_rng(12)
    solver = PNS(ARM, constraints=[JointLimits(ARM, zone=0.3)], avoid_singularities=True)
    A = rng.normal(size=(1, ARM.nq))
    q = ARM.random_configuration(rng)
    xdot, qd = rng.normal(size=6) * 0.3, rng.normal(size=ARM.nq) * 0.3
    before = vars(solver).keys() | set()
    first = [solver.step(q, xdot, constraints=[RandomRows(A, 0.1)]), solver.step(q, xdot, qdot_prev=qd, dt=1e-3)]
    for _ in range(20):
        q2 = ARM.random_configuration(rng)
        solver.step(q2, rng.normal(size=6), constraints=[RandomRows(A, 0.1)])
        solver.step(q2, rng.normal(size=6), qdot_prev=rng.normal(size=ARM.nq), dt=1e-3)
    again = [solver.step(q, xdot, constraints=[RandomRows(A, 0.1)]), solver.step(q, xdot, qdot_prev=qd, dt=1e-3)]
    for a, b in zip(first, again):
        assert a.qdot.tobytes() == b.qdot.tobytes() and a.active_constraints == b.active_constraints
    assert first[1].qp_status != "closed_form" or first[1].envelope == "inside"
    assert vars(solver).keys() == before  # nothing was added to the solver by stepping


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(q=np.full(8, np.nan)), "q has non-finite"),
        (dict(q=np.zeros(7)), r"q must have shape \(8,\)"),
        (dict(q=[0, 0, 0, 0, 0, 0, 0, np.inf]), "WP=inf"),
        (dict(xdot=np.zeros(5)), r"xdot must have shape \(6,\)"),
        (dict(xdot=[0, 0, np.nan, 0, 0, 0]), "xdot has non-finite"),
        (dict(xdot=[0, 0, -np.inf, 0, 0, 0]), "xdot has non-finite"),
        (dict(z_r=np.zeros(3)), r"z_r must have shape \(8,\)"),
        (dict(z_r=np.full(8, np.nan)), "z_r has non-finite"),
        (dict(xdot="fast"), "xdot must be a numeric"),
    ],
)
def test_bad_step_input_raises_value_error_naming_it(kwargs, match):
    args = dict(q=ARM.neutral() + 0.3, xdot=np.ones(6), z_r=None) | kwargs
    with pytest.raises(ValueError, match=match):
        PNS(ARM).step(args["q"], args["xdot"], args["z_r"])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(weights=np.zeros(8)), "weights must be positive"),
        (dict(weights=[1.0] * 7), r"weights must have shape"),
        (dict(weights=[1.0] * 7 + [np.nan]), "weights has non-finite"),
        (dict(epsilon=0.0), "epsilon"),
        (dict(epsilon=float("nan")), "epsilon"),
        (dict(frame="nope"), "unknown frame"),
        (dict(velocity_limits=[-1.0] * 8), "velocity limits"),
        (dict(acceleration_limits=[0.0] * 8), "acceleration limits"),
        (dict(max_rows=3), "max_rows"),
    ],
)
def test_bad_solver_options_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PNS(ARM, **kwargs)


def test_huge_but_finite_input_gives_finite_velocity():
    rng = np.random.default_rng(13)
    solver = PNS(ARM)
    q = ARM.random_configuration(rng)
    x = rng.normal(size=6)
    for scale in (1e120, 1e200, 1e300, 1.7e308):
        r = solver.step(q, x / np.abs(x).max() * scale)
        assert np.isfinite(r.qdot).all() and r.scaled
    # the scaled path is exact where representable: q̇ is linear in ẋ
    r1 = solver.step(q, x)
    r2 = solver.step(q, x * 1e150)
    np.testing.assert_allclose(r2.qdot / 1e150, r1.qdot, rtol=1e-12)


def test_avoid_singularities_appends_the_avoidance_layer(monkeypatch):
    """The sugar calls the installed builder with the options as given and appends what it returns
    after the solver's own terms."""
    import pnskit._extension as extension

    calls = {}

    def fake(arm, options, paper):
        calls["options"], calls["paper"] = options, paper
        return (lambda q: np.full(arm.nq, 0.1),), (RandomRows(np.eye(1, arm.nq), 0.05),)

    monkeypatch.setattr(extension, "_builder", fake)
    solver = PNS(ARM, avoid_singularities=True, avoidance_options={"d_safe": 0.2})
    assert calls == {"options": {"d_safe": 0.2}, "paper": False} and solver.avoid_singularities
    assert len(solver.preferences) == 1 and len(solver.constraints) == 1
    r = solver.step(ARM.random_configuration(0), np.zeros(6))
    assert r.active_constraints == ("r0",) and abs(r.qdot[0] - 0.05) < 1e-8
    PNS.paper(ARM, avoid_singularities=True)
    assert calls == {"options": None, "paper": True}


def test_the_solver_core_imports_no_avoidance_layer():
    """``pnskit.pns.PNS`` knows nothing of maps: its avoid_singularities= goes through the extension
    point the package root fills (the import-direction test checks the imports themselves)."""
    import pnskit.pns

    assert pnskit.pns.PNS is PNS and not PNS(ARM).avoid_singularities
    with pytest.raises(ValueError, match="avoidance_options are given but avoid_singularities is False"):
        PNS(ARM, avoidance_options={"d_safe": 0.2})


# ---------------------------------------------------------------- baselines
def test_baselines_match_their_formulas():
    rng = np.random.default_rng(14)
    cc = ConfigurationControl(ARM, q_pref=ARM.random_configuration(rng), gain=1.5)
    dls = DampedLeastSquares(ARM, lambda_max=0.1, region=0.3)
    gp = GradientProjection(ARM, preferences=[cc], alpha=0.7)
    pinv = PseudoInverse(ARM)
    for _ in range(40):
        q = ARM.random_configuration(rng)
        xdot = rng.normal(size=6)
        J = ARM.jacobian(q)
        Jp = np.linalg.pinv(J)
        np.testing.assert_allclose(pinv.step(q, xdot).qdot, Jp @ xdot, atol=1e-9)
        smin = np.linalg.svd(J, compute_uv=False)[-1]
        lam2 = 0.0 if smin >= 0.3 else (1 - (smin / 0.3) ** 2) * 0.1**2
        ref = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), xdot)
        np.testing.assert_allclose(dls.step(q, xdot).qdot, ref, atol=1e-9)
        h = cc(q)
        np.testing.assert_allclose(gp.step(q, xdot).qdot, Jp @ xdot + 0.7 * (np.eye(8) - Jp @ J) @ h, atol=1e-9)


def test_baselines_report_rows_they_cannot_enforce():
    rng = np.random.default_rng(15)
    r = PseudoInverse(ARM).step(ARM.random_configuration(rng), rng.normal(size=6),
                                constraints=[RandomRows(rng.normal(size=(2, 8)), np.zeros(2))])
    assert r.dropped_constraints == ("r0", "r1") and set(r.drop_reasons) == {"unsupported"}


def test_dls_is_bounded_at_singularity():
    rng = np.random.default_rng(16)
    dls = DampedLeastSquares(ARM, lambda_max=0.05, region=0.05)
    for q in L2.sample(5, rng=rng):
        xdot = rng.normal(size=6)
        assert np.linalg.norm(dls.step(q, xdot).qdot) <= np.linalg.norm(xdot) / (2 * 0.05 * 0.999)


def test_joint_limit_constraint_is_enforced_by_pns():
    jl = JointLimits(ARM, zone=0.2)
    solver = PNS(ARM, constraints=[jl])
    rng = np.random.default_rng(17)
    hits = 0
    for _ in range(200):
        q = ARM.random_configuration(rng)
        q[1] = rng.uniform(0.0, 0.15)  # TL inside its lower zone
        xdot = rng.normal(size=6) * 0.2
        r = solver.step(q, xdot)
        first = jl.rows(q, r.qdot_unconstrained)
        first_pass = set(first.labels) if first is not None else set()
        for lab in r.active_constraints:
            hits += 1
            j = ARM.joint_index(lab.split(":")[1])
            s_lo, s_hi = jl.scaling(q)
            s = (s_lo if lab.endswith("lower") else s_hi)[list(jl.joint_names).index(ARM.joint_names[j])]
            if lab in first_pass:  # eq. (8) on the unconstrained velocity
                assert abs(r.qdot[j] - s * r.qdot_unconstrained[j]) < 1e-8
        if r.rows is not None:  # every enforced row holds, second-pass rows included
            A, b = r.rows
            assert np.abs(A @ r.qdot - b).max() < 1e-8
        assert len(r.active_constraints) <= 2
    assert hits > 50


def test_results_of_earlier_steps_are_not_overwritten_by_later_ones():
    """ProxQP's result vector is a view into the solver: the step must copy it."""
    rng = np.random.default_rng(18)
    solver = PNS(ARM)
    A = rng.normal(size=(1, ARM.nq))
    first = solver.step(ARM.random_configuration(rng), rng.normal(size=6), constraints=[RandomRows(A, 0.1)])
    t0, qd0 = first.t.copy(), first.qdot.copy()
    for _ in range(3):
        solver.step(ARM.random_configuration(rng), rng.normal(size=6), constraints=[RandomRows(A, -0.3)])
    np.testing.assert_array_equal(first.t, t0)
    np.testing.assert_array_equal(first.qdot, qd0)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_other_arms_kkt_and_budget(name):
    """m = 7 (one redundant DOF) and m = 6 (none): the paper's step keeps eq. (7)'s budget m − 6 and
    matches the KKT solution; a control step holds every row and gives the task way instead."""
    robots = pytest.importorskip("pnskit.robots")
    arm = robots.load_robot(name)
    w = np.linspace(0.5, 2.0, arm.nq)
    solver = PNS(arm, frame=arm.end_frame, weights=w)
    assert solver.k == arm.nq - 6
    rng = np.random.default_rng(19)
    checked = held = 0
    for _ in range(60):
        q = arm.random_configuration(rng)
        J = arm.jacobian(q, arm.end_frame)
        xdot, z_r = rng.normal(size=6) * 0.05, rng.normal(size=arm.nq) * 0.05
        rows = RandomRows(rng.normal(size=(2, arm.nq)), np.zeros(2))
        r = solver.step(q, xdot, z_r, constraints=[rows])
        assert np.isfinite(r.qdot).all()
        assert len(r.active_constraints) == solver.k and r.qp_status in ("kkt", "closed_form")
        # a control step (the envelope on): both rows hold, the task is scaled or left (reported)
        c = solver.step(q, xdot, z_r, constraints=[rows], dt=1e-3)
        assert np.abs(rows.A @ c.qdot).max() < 1e-9 * (1 + np.abs(c.qdot).max())
        if solver.k < 2:
            assert c.task_scale < 1.0 or c.relaxation == 1
        held += 1
        if r.modified.any() or r.infeasible or np.linalg.svd(J, compute_uv=False)[-1] < 0.02:
            continue
        Jr = np.vstack([J, rows.A[: solver.k]])
        ref = kkt(Jr, np.diag(w), z_r, np.concatenate([xdot, np.zeros(solver.k)]))
        np.testing.assert_allclose(r.qdot, ref, atol=1e-7)
        checked += 1
    assert checked > 10 and held == 60


def test_velocity_is_continuous_through_the_handling_threshold():
    """Approaching L2, q̇(s) has no jump where σ_6 crosses 2σ_crit (eq. 13 is C¹ there),
    whereas a truncated pseudo-inverse (rcond) jumps where σ_6 crosses its cut."""
    rng = np.random.default_rng(20)
    q_sing = L2.sample(1, rng=rng)[0]
    direction = np.zeros(ARM.nq)
    direction[4] = 1.0  # EL towards its singular value
    xdot = rng.normal(size=6)
    solver = PNS(ARM, epsilon=1e-3)
    truncated = PseudoInverse(ARM, rcond=2e-3)

    def max_jump(step, h):
        s = np.arange(-0.03, -0.0005, h)  # up to, not through, the singularity
        qd = np.array([step(q_sing + si * direction, xdot).qdot for si in s])
        return np.abs(np.diff(qd, axis=0)).max()

    crossed = [solver.step(q_sing + si * direction, xdot).modified[-1] for si in (-0.03, -0.0005)]
    assert crossed == [False, True]  # the path does cross the threshold 2σ_crit
    j1, j2 = max_jump(solver.step, 2e-4), max_jump(solver.step, 1e-4)
    assert j2 < 0.7 * j1  # Lipschitz: halves with the spacing
    t1, t2 = max_jump(truncated.step, 2e-4), max_jump(truncated.step, 1e-4)
    assert t2 > 0.7 * t1 and t2 > 10 * j2  # a genuine jump that does not shrink


def test_crossing_an_exact_singularity_flips_the_propped_up_term():
    """Documented limitation of eq. (13): through σ_6 = 0 the singular pair (u_6, v_6)
    changes relative sign while σ_mod stays ≥ σ_crit, so q̇ jumps by 2|u_6ᵀẋ|/σ_crit
    (bounded, but not continuous). DLS's σ/(σ² + λ²) is odd in σ and does not jump."""
    rng = np.random.default_rng(21)
    q_sing = L2.sample(1, rng=rng)[0]
    d = np.zeros(ARM.nq)
    d[4] = 1e-7
    xdot = rng.normal(size=6)
    solver = PNS(ARM)
    a, b = solver.step(q_sing - d, xdot), solver.step(q_sing + d, xdot)
    u6 = np.linalg.svd(ARM.jacobian(q_sing - d))[0][:, 5]
    jump = np.linalg.norm(a.qdot - b.qdot)
    assert jump == pytest.approx(2 * abs(u6 @ xdot) / a.sigma_crit, rel=1e-4)
    dls = DampedLeastSquares(ARM)
    assert np.linalg.norm(dls.step(q_sing - d, xdot).qdot - dls.step(q_sing + d, xdot).qdot) < 1e-3
