"""The envelope (speed, acceleration, position limits) and the conditioning guard.

Independent evidence: central differences for the guard's gradient, the limits themselves (never
the solver's own bookkeeping) for the envelope. The step QP has its own oracle tests
(``test_step_qp.py``).
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pnskit import PNS, ConditioningGuard, ConfigurationControl, Envelope, JointLimits, load_arm
from pnskit.singularity import COMPLETE

ARM = load_arm()
DT = 1e-3
SINGULAR = np.vstack([m.sample(5, rng=i) for i, m in enumerate(COMPLETE)])


# ------------------------------------------------------------------ the box
def test_box_is_invariant_along_a_run_of_extreme_commands():
    """Commands on the box's corners, run after run, never make the next box empty (braking distance)."""
    env = Envelope(ARM)
    rng = np.random.default_rng(0)
    for _ in range(30):
        q = ARM.random_configuration(rng)
        qd = np.zeros(8)
        for _ in range(400):
            box = env.box(q, qd, DT)
            assert box.consistent and np.all(box.lower <= box.upper)
            qd = np.where(rng.random(8) < 0.5, box.lower, box.upper)  # bang-bang, the worst case
            q = q + DT * qd
            assert np.all(q >= ARM.lower - 1e-12) and np.all(q <= ARM.upper + 1e-12)


def test_box_repairs_an_inconsistent_state_by_priority():
    env = Envelope(ARM)
    q = ARM.neutral()
    qd = 3.0 * ARM.velocity_limit  # measured above the speed limit
    box = env.box(q, qd, DT)
    assert not box.consistent
    assert np.all(box.upper <= ARM.velocity_limit + 1e-15)  # speed first, acceleration gives way


def test_acceleration_limits_from_the_spec_and_defaults():
    assert ARM.acceleration_limit.tolist() == [2.0, 0.5, 4.0, 4.0, 4.0, 4.0, 8.0, 8.0]
    spec = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "robot-spec.md")
    if os.path.exists(spec):  # the spec's column, read independently
        rows = [ln for ln in open(spec, encoding="utf-8") if ln.startswith("| q")]
        col = [float(r.split("|")[-2].split()[0]) for r in rows]
        assert col == ARM.acceleration_limit.tolist()
    other = load_arm(acceleration_limit=np.full(8, 3.0))
    assert np.all(other.acceleration_limit == 3.0)
    with pytest.raises(ValueError, match="acceleration_limit"):
        load_arm(acceleration_limit=[1.0] * 7)
    with pytest.raises(ValueError, match="positive"):
        load_arm(acceleration_limit=[0.0] * 8)


# ------------------------------------------------------------------ the guard
def test_guard_gradient_matches_central_differences():
    guard = ConditioningGuard(ARM)
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = ARM.random_configuration(rng)
        r, g = guard.ratio_gradient(q)
        fd = np.zeros(8)
        for k in range(8):
            e = np.zeros(8)
            e[k] = 1e-6
            s1, s0 = ARM.singular_values(q + e), ARM.singular_values(q - e)
            fd[k] = (s1[-1] / s1[0] - s0[-1] / s0[0]) / 2e-6
        np.testing.assert_allclose(g, fd, atol=1e-6)


def test_guard_keeps_the_ratio_on_an_approach():
    """A twist that drives the minimum-norm solution into L2: with the guard, σ_min/σ_max ≥ r_min."""
    from pnskit.control import Planner
    from pnskit.scenarios import straight_line_through_L2

    q0, line, duration = straight_line_through_L2(ARM)
    line.gain = 100.0
    guard = ConditioningGuard(ARM, ratio_min=0.02)
    plain = Planner(ARM, PNS(ARM), monitor=None).run(q0, line, duration=duration)
    guarded = Planner(ARM, PNS(ARM, constraints=[guard]), monitor=None).run(q0, line, duration=duration)
    assert plain.sigma_ratio.min() < 0.01
    assert guarded.sigma_ratio.min() >= 0.02 * (1 - 1e-3)


def test_guard_row_is_emitted_exactly_where_a_command_of_the_box_could_violate_it():
    """In a control step the guard's row (from the step's own SVD) is ∇r/‖∇r‖ by central differences
    of numpy's σ, its bound is :meth:`ConditioningGuard.bound`, and above r_min it is emitted
    if and only if some command of the step's envelope box violates it (the box's worst vertex,
    numpy); below r_min the no-deeper safety row (down to floor·r_min) and the soft escape."""
    from pnskit.pns.constraint import SAFETY, SOFT

    rng = np.random.default_rng(21)
    for arm in (ARM, __import__("pnskit").load_robot("xarm7")):
        solver = PNS(arm, constraints=[ConditioningGuard(arm)])
        guard = solver.constraints[0]
        seen = set()
        for i in range(60):
            q = SINGULAR[i % len(SINGULAR)] + rng.normal(0, 0.05, 8) if arm is ARM and i % 3 == 0 \
                else arm.random_configuration(rng)
            q = np.clip(q, arm.lower, arm.upper)
            qdot_prev = rng.uniform(-1, 1, arm.nq) * arm.velocity_limit * rng.uniform(0, 0.8)
            pr = solver.build_problem(q, np.zeros(6), qdot_prev=qdot_prev, dt=DT)
            lo, hi = pr.box.lower, pr.box.upper
            rows = guard.evaluate(pr.state, pr.qdot_unconstrained)
            rows = [] if rows is None else (rows if isinstance(rows, list) else [rows])
            s = np.linalg.svd(arm.jacobian(q), compute_uv=False)
            r = s[-1] / s[0]
            fd = np.zeros(arm.nq)
            for k in range(arm.nq):
                e = np.zeros(arm.nq)
                e[k] = 1e-6
                s1, s0 = arm.singular_values(q + e), arm.singular_values(q - e)
                fd[k] = (s1[-1] / s1[0] - s0[-1] / s0[0]) / 2e-6
            ghat = fd / np.linalg.norm(fd)
            b = guard.bound(r, fd, DT)
            worst = float(np.sum(np.maximum(-ghat * lo, -ghat * hi)))  # max −ĝ·q̇ over the box
            if r >= guard.ratio_min:
                in_zone = r < guard.zone * guard.ratio_min
                if abs(worst + b) > 1e-6 or in_zone:  # not on the edge (rounding of the differences)
                    assert (len(rows) == 1) == (in_zone or worst > -b), (i, r, worst, b)
                kinds = [(rw.labels, rw.level) for rw in rows]
                assert kinds in ([], [(("guard:sigma_ratio",), SAFETY)])
            else:
                want = [(("guard:escape",), SOFT)]
                if r >= guard.floor * guard.ratio_min:
                    want = [(("guard:no_deeper",), SAFETY)] + want
                assert [(rw.labels, rw.level) for rw in rows] == want
            for rw in rows:
                np.testing.assert_allclose(rw.A[0], ghat, atol=1e-5)
                if rw.labels != ("guard:no_deeper",):
                    assert rw.lower[0] == pytest.approx(b, rel=1e-5, abs=1e-9)
            seen.add(len(rows))
        assert {0, 1, 2} <= seen  # no row, the row, the ratchet with the escape


# ------------------------------------------------------------------ the solver's envelope
OPTIONS = (
    {},
    {"avoid_singularities": True},
    {"constraints": [JointLimits(ARM, zone=0.2)]},
    {"constraints": [JointLimits(ARM, zone=0.2)], "avoid_singularities": True},
    {"preferences": [ConfigurationControl(ARM, q_pref=ARM.neutral(), gain=2.0)],
     "weights": np.linspace(0.3, 3.0, 8)},
)
SOLVERS = [PNS(ARM, **kw) for kw in OPTIONS]


@st.composite
def states(draw):
    """A consistent state: q inside the limits, q̇_prev inside the previous box (or at rest)."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.integers(0, 3))
    if kind == 0:
        q = ARM.random_configuration(rng)
    elif kind == 1:
        q = np.clip(SINGULAR[rng.integers(len(SINGULAR))], ARM.lower, ARM.upper)
    elif kind == 2:
        q = ARM.neutral()
        q[1] = 0.3
    else:  # at a limit
        q = ARM.random_configuration(rng)
        j = rng.integers(8)
        q[j] = ARM.lower[j] if rng.random() < 0.5 else ARM.upper[j]
    box = Envelope(ARM).box(q, np.zeros(8), DT)  # a q̇_prev that an earlier step could have sent
    qd = box.lower + rng.random(8) * (box.upper - box.lower) if draw(st.booleans()) else np.zeros(8)
    prev_q = q - DT * qd
    if not (np.all(prev_q >= ARM.lower) and np.all(prev_q <= ARM.upper)):
        qd = np.zeros(8)
    xdot = rng.normal(size=6) * draw(st.sampled_from((0.0, 0.01, 0.1, 1.0, 1e3, 1e200)))
    z_r = None if draw(st.booleans()) else rng.normal(size=8) * draw(st.sampled_from((0.1, 10.0)))
    return q, qd, xdot, z_r, draw(st.integers(0, len(SOLVERS) - 1))


@settings(max_examples=int(os.environ.get("ENVELOPE_EXAMPLES", 600)), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(states())
def test_every_step_meets_the_envelope_exactly(state):
    q, qd, xdot, z_r, which = state
    solver = SOLVERS[which]
    r = solver.step(q, xdot, z_r, qdot_prev=qd, dt=DT)
    v, a = ARM.velocity_limit, ARM.acceleration_limit
    assert np.isfinite(r.qdot).all()
    assert np.all(np.abs(r.qdot) <= v * (1 + 1e-12))
    assert np.all(np.abs(r.qdot - qd) <= a * DT * (1 + 1e-12) + 1e-15)
    q_next = q + DT * r.qdot
    assert np.all(q_next >= ARM.lower - 1e-12) and np.all(q_next <= ARM.upper + 1e-12)
    assert 0.0 <= r.task_scale <= 1.0


def test_rows_with_bad_sides_are_a_clear_error():
    from pnskit.pns import ConstraintRows

    class BadSides:
        name = "bad_sides"

        def rows(self, q, qdot):
            return ConstraintRows(A=np.eye(8)[:1], b=np.zeros(1), urgency=np.ones(1), sides=np.array([2.0]))

    with pytest.raises(ValueError, match="sides"):
        PNS(ARM).step(ARM.neutral(), np.zeros(6), constraints=[BadSides()])
