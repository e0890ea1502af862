"""The control loop's tracked distance query (``kernel.rank_projection.tracked_distance_into``).

Checked against independent evidence: its first query (nothing carried) is the query from q alone bit for bit;
along a real run every answer is the distance to a point of the family (numpy's SVD of Pinocchio's J there)
and never farther than the query from q alone except for as many ticks as its rotation of starts takes; a
run through the Planner gives the same log whatever the solver ran before (the Planner clears what is
carried), and a fresh solver's log.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import pnskit
from pnskit.avoidance.defaults import map_for_arm
from pnskit.avoidance.distance import SingularityDistance
from pnskit.control import Planner
from pnskit.control.reference import JointPath
from pnskit.control.tasks import approach_tasks
from pnskit.kernel.rank_projection import TRACK_REACH, TRACK_SCREENS


@pytest.fixture(scope="module")
def xarm7_run():
    """(arm, map, configurations of every tick of one approach run at 1 kHz)."""
    arm = pnskit.load_robot("xarm7")
    m = map_for_arm(arm)
    sd = SingularityDistance(m, joint_names=arm.joint_names)
    task = approach_tasks(arm, sd, 1, seed=3)[0]
    log = Planner(arm, pnskit.PNS(arm, avoid_singularities=True), rate=1000.0, monitor=None).run(
        task.q_start, task.reference(arm))
    return arm, m, np.ascontiguousarray(log.q, dtype=float)


def test_the_first_query_is_the_query_from_q_alone(xarm7_run):
    """Nothing carried (a fresh buffer), or a buffer from a configuration beyond TRACK_REACH: bit for bit the
    answer of ``distance_into``."""
    arm, m, Q = xarm7_run
    f = m.families[0]
    rng = np.random.default_rng(11)
    off_a, off_b = np.empty(arm.nq), np.empty(arm.nq)
    for q in Q[rng.integers(len(Q), size=12)]:
        d_a, b_a = f.distance_into(q, 0.5, off_a)
        track = np.zeros(f.track_size)
        d_b, b_b = f.tracked_distance_into(q, 0.5, off_b, track)
        assert (d_a, b_a) == (d_b, b_b) and np.array_equal(off_a, off_b)
        far = q + 2.0 * TRACK_REACH / math.sqrt(arm.nq) * np.sign(rng.normal(size=arm.nq)) * 1.01
        f.tracked_distance_into(np.ascontiguousarray(far), 0.5, off_b, track)  # now carries a foot near `far`
        d_c, b_c = f.tracked_distance_into(q, 0.5, off_b, track)
        assert (d_a, b_a) == (d_c, b_c) and np.array_equal(off_a, off_b)


def test_tracked_answers_are_points_of_the_family_and_lag_at_most_the_rotation(xarm7_run):
    """Along the run: d = ‖offset‖, the foot point q + offset singular by numpy's SVD of Pinocchio's J, and the
    tracked distance never above the query from q alone by more than 1e-6 rad for longer than the rotation of
    its 2R + 1 starts takes (⌈(2R + 1) / TRACK_SCREENS⌉ ticks)."""
    arm, m, Q = xarm7_run
    f = m.families[0]
    kin = f._kin
    rotation = -(-(2 * len(f._rel64) + 1) // TRACK_SCREENS)
    track = np.zeros(f.track_size)
    off_a, off_b = np.empty(arm.nq), np.empty(arm.nq)
    longest = run = within = 0
    for i, q in enumerate(Q):
        d_a, _ = f.distance_into(q, 0.5, off_a)
        d_b, _ = f.tracked_distance_into(q, 0.5, off_b, track)
        if not math.isfinite(d_b):
            assert not math.isfinite(d_a) or d_a >= 0.5
            run = 0
            continue
        within += d_b < 0.5
        assert d_b == pytest.approx(float(np.linalg.norm(off_b)), rel=1e-12, abs=1e-15)
        if i % 25 == 0:
            s = np.linalg.svd(kin.jac((q + off_b)[kin.keep]), compute_uv=False)
            assert s[-1] <= 1e-9 * s[0]
        run = run + 1 if d_b > d_a + 1e-6 else 0
        longest = max(longest, run)
    assert within > len(Q) // 2  # the run was near the family
    assert longest <= rotation


def test_a_run_does_not_depend_on_the_runs_before():
    """The same PNS object runs a short joint path inside the avoidance zone twice, then an approach task and
    the short path again: each run of the short path gives a fresh solver's log (the Planner clears the
    tracked foot points, PNS.reset; without it the second run would start from the first's foot points: its
    start is within TRACK_REACH of where the first ended, and the family within the query's radius)."""
    arm = pnskit.load_robot("xarm7")
    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    a, b = approach_tasks(arm, sd, 2, seed=5)[:2]
    delta = a.q_end - a.q_start
    short = JointPath(duration=0.2, arm=arm, q_start=a.q_start + 0.30 * delta, q_end=a.q_start + 0.34 * delta)
    assert 0.0 < sd(short.q_start)[1] < 0.25
    solver = pnskit.PNS(arm, avoid_singularities=True)

    def run(s, q0, reference):
        return Planner(arm, s, rate=1000.0, monitor=None).run(q0, reference)

    fresh = run(pnskit.PNS(arm, avoid_singularities=True), short.q_start, short)
    first = run(solver, short.q_start, short)
    assert np.linalg.norm(np.asarray(first.q)[-1] - short.q_start) < TRACK_REACH
    again = run(solver, short.q_start, short)
    run(solver, b.q_start, b.reference(arm))
    last = run(solver, short.q_start, short)
    for log in (first, again, last):
        for name in ("q", "qdot", "sigma_ratio"):
            assert np.array_equal(np.asarray(getattr(log, name)), np.asarray(getattr(fresh, name)), equal_nan=True)


def test_forget_clears_what_the_step_query_carries():
    arm = pnskit.load_robot("xarm7")
    solver = pnskit.PNS(arm, avoid_singularities=True)
    sd = next(t.distance for t in solver.constraints if hasattr(t, "distance"))
    q = np.ascontiguousarray(map_for_arm(arm).families[0].members[0] + 0.05)
    solver.step(q, np.zeros(6), qdot_prev=np.zeros(arm.nq), dt=1e-3)
    assert np.any(sd._track != 0.0)  # the step's query tracked the family
    solver.reset()
    assert not np.any(sd._track != 0.0)


def test_reset_at_the_first_configuration_primes_the_first_query():
    """``reset(q, dt)`` leaves the tracked buffer exactly as a step at rest at q from nothing does (the run's
    first tick then starts tracked); without dt it is refused; at an unusable q it forgets and does not raise."""
    arm = pnskit.load_robot("xarm7")
    q = np.ascontiguousarray(map_for_arm(arm).families[0].members[0] + 0.05)
    primed = pnskit.PNS(arm, avoid_singularities=True)
    stepped = pnskit.PNS(arm, avoid_singularities=True)
    sd_primed = next(t.distance for t in primed.constraints if hasattr(t, "distance"))
    sd_stepped = next(t.distance for t in stepped.constraints if hasattr(t, "distance"))
    primed.reset(q=q, dt=1e-3)
    stepped.step(q, np.zeros(6), qdot_prev=np.zeros(arm.nq), dt=1e-3)
    assert np.any(sd_primed._track != 0.0)
    assert np.array_equal(sd_primed._track, sd_stepped._track)
    with pytest.raises(pnskit.errors.InputError, match="dt"):
        primed.reset(q=q)
    primed.reset(q=np.full(arm.nq, np.nan), dt=1e-3)
    assert not np.any(sd_primed._track != 0.0)


class _Unprimed(pnskit.PNS):
    """The avoiding PNS whose reset takes no configuration: the Planner only clears what it carries."""

    def reset(self) -> None:  # type: ignore[override]
        super().reset()


def test_a_primed_run_is_the_unprimed_run_to_rounding():
    """The Planner primes the first step's query at q0 (PNS.reset(q, dt)); the run's log is the unprimed run's to
    rounding and a repeat of it bit for bit."""
    arm = pnskit.load_robot("xarm7")
    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    for task in approach_tasks(arm, sd, 2, seed=0):
        ref = task.reference(arm)
        logs = [Planner(arm, s, rate=1000.0, monitor=None).run(task.q_start, ref)
                for s in (pnskit.PNS(arm, avoid_singularities=True), pnskit.PNS(arm, avoid_singularities=True),
                          _Unprimed(arm, avoid_singularities=True))]
        assert np.array_equal(np.asarray(logs[0].q), np.asarray(logs[1].q))
        assert np.abs(np.asarray(logs[0].q) - np.asarray(logs[2].q)).max() <= 1e-9


def test_the_planner_primes_at_the_runs_first_configuration():
    arm = pnskit.load_robot("xarm7")
    calls = []

    class Spy(pnskit.PNS):
        def reset(self, q=None, dt=None):
            calls.append((None if q is None else np.array(q), dt))
            super().reset(q, dt)

    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    q0 = approach_tasks(arm, sd, 1, seed=1)[0].q_start
    Planner(arm, Spy(arm, avoid_singularities=True), rate=500.0, monitor=None).run(q0, lambda t: np.zeros(6), 0.01)
    assert len(calls) == 1 and np.array_equal(calls[0][0], q0) and calls[0][1] == 1 / 500.0
