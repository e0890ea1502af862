"""The named step algorithms, the step status and the diagnostics (pnskit.pns.outcome).

Each status value is reached by a constructed step and checked against what the step did (q̇
against q̇_unc, the rows, ‖J q̇ − s ẋ‖, the box); on a seeded sweep of control steps the status
and the deprecated aliases agree with each other and with those checks.
"""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from pnskit import PNS, JointLimits, load_arm
from pnskit.errors import InputError
from pnskit.pns import StepAlgorithm, StepDiagnostics, StepStatus
from pnskit.pns.constraint import HARD, SAFETY, Rows
from pnskit.pns.outcome import DropReason, QPOutcome, Relaxation, resolve_algorithm, step_status

ARM = load_arm()
DT = 1e-3
SLOW = np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.0])  # E along y at 1 cm/s


class Fixed:
    """A constraint proposing the same rows every step."""

    name = "fixed"

    def __init__(self, rows: Rows) -> None:
        self._rows = rows

    def rows(self, q, qdot_unconstrained):
        return self._rows


def _regular(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    while True:
        q = ARM.random_configuration(rng)
        if np.linalg.svd(ARM.jacobian(q), compute_uv=False)[-1] > 0.05:
            return q


def _legacy_status(r) -> StepStatus:
    """The status from the old fields alone (qp_status, relaxation, infeasible, drop_reasons, s)."""
    if r.qp_status.endswith((":infeasible", ":iteration_cap", ":not_convex")):
        return StepStatus.SOLVER_LIMIT
    if r.relaxation == 4:
        return StepStatus.RELAXED_HARD
    if r.relaxation == 3:
        return StepStatus.RELAXED_SAFETY
    if r.infeasible:
        return StepStatus.LEFT_PATH
    if r.relaxation == 1 or any(why != "relaxed" for why in r.drop_reasons):
        return StepStatus.ROWS_DROPPED
    if r.task_scale < 1.0 - 1e-9:
        return StepStatus.TIME_SCALED
    return StepStatus.CLOSED_FORM if r.qp_status == "closed_form" else StepStatus.CONSTRAINED


def _check_against_the_step(r, rows: list[Rows] = ()) -> None:
    """What the status claims, checked on q̇ itself."""
    J, s = r.jacobian, r.task_scale
    band = 1e-6 * (1.0 + np.linalg.norm(r.xdot))
    if r.status is StepStatus.CLOSED_FORM:
        assert np.array_equal(r.qdot, r.qdot_unconstrained) and s == 1.0
    if r.status in (StepStatus.CLOSED_FORM, StepStatus.CONSTRAINED, StepStatus.TIME_SCALED):
        for part in rows:  # every row held
            v = part.A @ r.qdot
            assert np.all(v >= part.lower - 1e-9) and np.all(v <= part.upper + 1e-9)
        if r.algorithm is StepAlgorithm.CONTROL:
            assert np.linalg.norm(J @ r.qdot - s * r.xdot) <= band  # on the path, at scale s
    if r.status is StepStatus.CONSTRAINED:
        assert s == pytest.approx(1.0, abs=1e-9) and not np.array_equal(r.qdot, r.qdot_unconstrained)
    if r.status is StepStatus.TIME_SCALED:
        assert s < 1.0 - 1e-9 and r.envelope.startswith("scaled")
    if r.status is StepStatus.LEFT_PATH:
        assert r.infeasible
    if r.bounds is not None:
        lo, hi = r.bounds
        assert np.all(r.qdot >= lo) and np.all(r.qdot <= hi)


def test_each_status_is_reached_and_matches_what_the_step_did():
    q = _regular(3)
    J = ARM.jacobian(q)
    rng = np.random.default_rng(3)
    a = rng.normal(size=(1, ARM.nq))
    free = PNS(ARM, acceleration_limits=False)  # the speed box only: room for a binding row
    unc = free.step(q, SLOW, dt=DT).qdot
    below = Rows.at_most(a, [float(a[0] @ unc) - 0.01], ("below",), SAFETY)
    three = Rows.equal(rng.normal(size=(3, ARM.nq)), [0.1, 0.2, 0.3], ("r0", "r1", "r2"), SAFETY, [3.0, 2.0, 1.0])
    hard3 = Rows.equal(np.eye(ARM.nq)[[0, 2, 4]], [0.1, 0.2, 0.3], ("j0", "j2", "j4"), HARD, [3.0, 2.0, 1.0])
    ahead = J[:1]  # E's x velocity: the task (along y) forbids it at every scale
    cases = {
        StepStatus.CLOSED_FORM: (PNS(ARM), np.full(6, 1e-5), None, DT),
        StepStatus.CONSTRAINED: (free, SLOW, below, DT),
        StepStatus.TIME_SCALED: (PNS(ARM), np.full(6, 2.0), None, DT),
        StepStatus.ROWS_DROPPED: (PNS(ARM), np.full(6, 0.1), three, None),
        StepStatus.LEFT_PATH: (free, SLOW, Rows.at_least(ahead, [0.01], ("ahead",), HARD), DT),
        StepStatus.RELAXED_SAFETY: (PNS(ARM), SLOW, Rows.at_least(np.ones((1, ARM.nq)), [1.0], ("sum",), SAFETY), DT),
        # two hard rows against the task: one iteration does not settle even the penalised stage
        StepStatus.SOLVER_LIMIT: (PNS(ARM, acceleration_limits=False, qp_max_iter=1), SLOW,
                                  Rows.at_least(J[:2], [0.01, 0.01], ("ahead", "up"), HARD), DT),
    }
    for want, (solver, xdot, part, dt) in cases.items():
        rows = [] if part is None else [part]
        r = solver.step(q, xdot, constraints=[Fixed(p) for p in rows], dt=dt)
        assert r.status is want, (want, r)
        assert _legacy_status(r) is want
        _check_against_the_step(r, rows)
    # the paper's step: its equality rows (eq. 7) → CONSTRAINED; hard rows over its budget k = 2 set
    # by override, the task giving way → LEFT_PATH
    r = PNS(ARM).step(q, np.full(6, 0.1), constraints=[Fixed(Rows.equal(three.A[:2], three.lower[:2],
                                                                         ("r0", "r1"), SAFETY, [2.0, 1.0]))])
    assert r.status is StepStatus.CONSTRAINED and r.diagnostics.kkt and r.qp_status == "kkt"
    np.testing.assert_allclose(three.A[:2] @ r.qdot, [0.1, 0.2], atol=1e-9)
    r = PNS(ARM).step(q, np.full(6, 0.1), constraints=[Fixed(hard3)])
    assert r.status is StepStatus.LEFT_PATH and r.diagnostics.hard_rows_forced
    assert r.qp_status == "kkt->hard_rows_enforced" and r.qdot[4] == 0.3 and r.task_error > 1e-3
    assert r.diagnostics.drop_reasons == (DropReason.BUDGET,) and r.drop_reasons == ("budget",)


def test_relaxed_hard_and_the_order_of_the_status_rule():
    """RELAXED_HARD on the diagnostics (no seeded step of the three backends reached the hard
    stage's optimum: they report it infeasible, SOLVER_LIMIT), and the rule's order: worst first."""
    d = StepDiagnostics(solver="active_set", qp_outcome=QPOutcome.OPTIMAL, relaxation=Relaxation.HARD)
    assert step_status(d, 0.3) is StepStatus.RELAXED_HARD
    assert step_status(StepDiagnostics(qp_outcome=QPOutcome.ITERATION_CAP, relaxation=Relaxation.HARD), 1.0) \
        is StepStatus.SOLVER_LIMIT
    assert step_status(StepDiagnostics(qp_outcome=QPOutcome.OPTIMAL, relaxation=Relaxation.SOFT), 0.5) \
        is StepStatus.ROWS_DROPPED
    assert step_status(StepDiagnostics(qp_outcome=QPOutcome.OPTIMAL, relaxation=Relaxation.SOFT,
                                       hard_rows_forced=True), 1.0) is StepStatus.LEFT_PATH
    assert step_status(StepDiagnostics(drop_reasons=(DropReason.RELAXED,)), 1.0) is StepStatus.CLOSED_FORM
    assert step_status(StepDiagnostics(kkt=True), 1.0) is StepStatus.CONSTRAINED


def test_a_seeded_sweep_of_control_steps_agrees_with_the_old_fields():
    """240 control steps: 120 from seeded states inside the envelope (the fixture of
    test_step_qp: random q̇_prev in the box, three speeds) and 120 of six seeded control loops
    (from the closed form's speed; q̇_prev the last command, q integrated), with joint-limit rows and the avoidance layer. The
    status is the old fields' status, each claim holds on q̇, and the aliases read the diagnostics."""
    rng = np.random.default_rng(5)
    solver = PNS(ARM, constraints=[JointLimits(ARM, zone=0.3)], avoid_singularities=True)
    seen: dict[StepStatus, int] = {}

    def check(r) -> None:
        assert r.algorithm is StepAlgorithm.CONTROL
        assert r.status is _legacy_status(r)
        _check_against_the_step(r)
        d = r.diagnostics
        assert r.relaxation == int(d.relaxation) and r.qp_iterations == d.qp_iterations
        assert r.qp_status == d.solver + d.qp_outcome.suffix and r.envelope.startswith(d.envelope.value)
        assert len(d.drop_reasons) == len(r.dropped_constraints) and d.terms is r.state.diagnostics
        seen[r.status] = seen.get(r.status, 0) + 1

    for _ in range(120):
        q = ARM.random_configuration(rng)
        box = solver.envelope.box(q, np.zeros(8), DT)
        qd = box.lower + rng.random(8) * (box.upper - box.lower)
        check(solver.step(q, rng.normal(size=6) * rng.choice([0.02, 0.2, 2.0]), qdot_prev=qd, dt=DT))
    for _ in range(6):
        q, xdot = ARM.random_configuration(rng), rng.normal(size=6) * 0.02
        qd = solver.step(q, xdot).qdot_unconstrained  # at speed already: the loop's steady state
        for _ in range(20):
            r = solver.step(q, xdot, qdot_prev=qd, dt=DT)
            check(r)
            qd = r.qdot
            q = q + DT * qd
    assert sum(seen.values()) == 240
    assert seen.get(StepStatus.CLOSED_FORM, 0) > 10 and seen.get(StepStatus.TIME_SCALED, 0) > 10, seen


def test_the_algorithm_is_resolved_by_one_rule_and_can_be_pinned():
    assert resolve_algorithm(None, True) is StepAlgorithm.CONTROL
    assert resolve_algorithm(None, False) is StepAlgorithm.PAPER
    assert resolve_algorithm(StepAlgorithm.PAPER, True) is StepAlgorithm.PAPER
    q, xdot = _regular(7), np.full(6, 2.0)
    assert PNS(ARM).step(q, xdot).algorithm is StepAlgorithm.PAPER  # a kinematic query
    assert PNS(ARM).step(q, xdot, dt=DT).algorithm is StepAlgorithm.CONTROL  # a control step
    assert PNS(ARM, velocity_limits=True).step(q, xdot).algorithm is StepAlgorithm.CONTROL  # explicit limit
    paper = PNS.paper(ARM).step(q, xdot, dt=DT)
    assert paper.algorithm is StepAlgorithm.PAPER and paper.envelope == "" and paper.bounds is None
    pinned = PNS(ARM, algorithm="paper").step(q, xdot, dt=DT)
    assert pinned.qdot.tobytes() == paper.qdot.tobytes()
    # pinned control without an envelope: the step QP in an unbounded box; with nothing binding it
    # is the paper's closed form to the bit, and an inequality row is held as one (not as eq. 7's equality)
    ctl = PNS(ARM, algorithm=StepAlgorithm.CONTROL)
    r = ctl.step(q, xdot)
    assert r.algorithm is StepAlgorithm.CONTROL and r.status is StepStatus.CLOSED_FORM
    assert r.qdot.tobytes() == PNS(ARM).step(q, xdot).qdot.tobytes()
    a = np.random.default_rng(7).normal(size=(1, ARM.nq))
    row = Rows.at_most(a, [float(a[0] @ r.qdot) - 0.1], ("row",), SAFETY)
    c = ctl.step(q, xdot, constraints=[Fixed(row)])
    assert c.status is StepStatus.CONSTRAINED and float(a[0] @ c.qdot) <= row.upper[0] + 1e-9
    assert np.linalg.norm(c.jacobian @ c.qdot - c.xdot) < 1e-6
    with pytest.raises(InputError, match="no envelope"):
        PNS(ARM, algorithm="paper", velocity_limits=True)
    with pytest.raises(InputError, match="algorithm must be"):
        PNS(ARM, algorithm="fast")


class _Against:
    """A soft row of the user's against the task's own joint motion: ``a·q̇ ≤ 0`` with a = J⁻¹ẋ."""

    def __init__(self, a: np.ndarray) -> None:
        self.a = a

    def rows(self, q, qdot):
        return Rows.at_most(self.a[None, :], [0.0], ("against",), "soft")


def test_a_soft_row_yields_to_the_task_where_there_is_no_null_space():
    """On a 6-joint arm J q̇ = s ẋ leaves only s free: a soft row against the task's motion could only be met by
    s = 0, and held the task there (a UR10 plan from a singular start stalled for good on two escape rows).
    It yields: the full speed, the row reported among the dropped ones."""
    ur5 = pnskit.load_robot("ur5")
    q = np.array([0.3, -1.2, 1.1, -1.4, 1.2, 0.4])
    x = np.array([0.02, -0.01, 0.015, 0.0, 0.05, 0.0])
    a = np.linalg.solve(ur5.jacobian(q), x)
    solver = pnskit.PNS(ur5, constraints=[_Against(a / np.linalg.norm(a))])
    r = solver.step(q, x, qdot_prev=np.linalg.solve(ur5.jacobian(q), x), dt=1e-3)
    assert r.task_scale == pytest.approx(1.0)
    assert "against" in r.dropped_constraints
    assert np.abs(ur5.jacobian(q) @ r.qdot - x).max() <= 1e-6
