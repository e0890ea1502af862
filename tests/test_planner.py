"""The local planner (Fig. 11): references, the loop, its log, and the scenarios."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pnskit
from pnskit.control import Circle, JointPath, Log, Planner, PoseTarget, StraightLine, pose_error
from pnskit.scenarios import METHODS, SCENARIOS, make_scenario, make_solver

Q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])


def _fd_twist(ref, t, h=1e-6):
    Mp, Mm = ref.pose(t + h), ref.pose(t - h)
    return np.concatenate([(Mp.translation - Mm.translation) / (2 * h), pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * h)])


def test_reference_twists_are_pose_derivatives(arm):
    """Each reference's feed-forward twist is the time derivative of its pose (central differences)."""
    start = arm.placement(Q0)
    refs = [
        StraightLine(duration=2.0, start=start, end=start.translation + [0.1, -0.2, 0.05]),
        Circle(duration=3.0, start=start, centre=start.translation + [0.05, 0.0, 0.0], normal=[0, 0.3, 1]),
        JointPath(duration=2.0, arm=arm, q_start=Q0, q_end=Q0 + 0.3),
    ]
    for ref in refs:
        for t in np.linspace(0.05, ref.duration - 0.05, 9):
            np.testing.assert_allclose(ref.twist(t), _fd_twist(ref, t), atol=1e-7, err_msg=type(ref).__name__)
    # a full circle comes back to the start
    np.testing.assert_allclose(refs[1].pose(3.0).translation, start.translation, atol=1e-12)


def test_closed_loop_line_and_circle_are_tracked(arm):
    start = arm.placement(Q0)
    # The paper's kinematic loop: the 0.47 m/s circle needs more acceleration than the arm's
    # envelope has (see test_envelope_* for the default, enveloped solver).
    solver = pnskit.PNS.paper(arm)
    for ref in (
        StraightLine(duration=1.0, start=start, end=start.translation + [0.1, 0.05, -0.05], gain=20.0),
        Circle(duration=1.5, start=start, centre=start.translation + [0.06, 0, 0], gain=20.0),
    ):
        log = Planner(arm, solver).run(Q0, ref)
        # Euler lag at 1 kHz: about ½·dt·v²/(r·K) ≤ 1.2e-4 m for the 6 cm circle at 0.47 m/s
        assert np.nanmax(log.tracking_error) < 2e-4
        assert log.task_error.max() < 1e-9
        end = ref.pose(ref.duration)
        closed = np.linalg.norm(pose_error(end, arm.placement(log.q[-1])))
        ref.gain = 0.0
        log_open = Planner(arm, solver).run(Q0, ref)
        drift = np.linalg.norm(pose_error(end, arm.placement(log_open.q[-1])))
        assert closed < 1e-5 and closed < 0.2 * drift


def test_pose_target_converges(arm):
    target = arm.placement(Q0 + np.array([0.2, 0.05, -0.1, 0.1, 0.2, -0.1, 0.2, 0.3]))
    log = Planner(arm, pnskit.PNS(arm), rate=500.0).run(Q0, PoseTarget(duration=4.0, goal=target, gain=3.0))
    err = np.linalg.norm(pose_error(target, arm.placement(log.q[-1])))
    assert err < 1e-4


def test_plain_callable_twist_and_bad_input(arm):
    # The paper's method (no envelope): the bare twist is integrated exactly, from t = 0.
    log = Planner(arm, pnskit.PNS.paper(arm), rate=200.0).run(Q0, lambda t: np.array([0.0, 0.0, 0.05, 0, 0, 0]), 0.5)
    assert len(log) == 101 and np.isnan(log.tracking_error).all()
    # E rose 0.05 m/s × 0.5 s (up to Euler error of the last step)
    assert log.position[-1, 2] - log.position[0, 2] == pytest.approx(0.025, abs=1e-6)
    with pytest.raises(ValueError, match="duration"):
        Planner(arm, pnskit.PNS(arm)).run(Q0, lambda t: np.zeros(6))
    with pytest.raises(ValueError, match="twist at t="):
        Planner(arm, pnskit.PNS(arm)).run(Q0, lambda t: np.full(6, np.nan), 0.01)
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        Planner(arm, pnskit.PNS(arm)).run(Q0, lambda t: np.zeros(5), 0.01)
    with pytest.raises(ValueError, match="rate"):
        Planner(arm, pnskit.PNS(arm), rate=0.0)
    with pytest.raises(ValueError, match="non-finite"):
        Planner(arm, pnskit.PNS(arm)).run(np.full(8, np.inf), lambda t: np.zeros(6), 0.01)


@pytest.mark.parametrize("duration", [0.0, -1.0, np.inf, np.nan, True, "1"])
def test_a_constant_twist_without_a_positive_duration_is_refused_where_it_is_made(arm, duration):
    from pnskit.control.reference import ConstantTwist
    from pnskit.errors import InputError

    with pytest.raises(InputError, match=r"ConstantTwist: duration \[s\] must be"):
        ConstantTwist(duration=duration, start=arm.placement(Q0), twist_value=np.r_[0.01, 0, 0, 0, 0, 0])
    ConstantTwist(duration=np.float64(0.5), start=arm.placement(Q0), twist_value=np.zeros(6))  # numpy floats serve


def test_log_round_trip(arm, tmp_path):
    sc = make_scenario("joint_limit", arm)
    log = Planner(arm, make_solver("pns", arm, sc.q0), rate=250.0).run(sc.q0, sc.reference)
    path = log.save(tmp_path / "run.npz")
    back = Log.load(path)
    for name in ("t", "q", "qdot", "qddot", "singular_values", "distance", "task_error", "position"):
        np.testing.assert_array_equal(getattr(back, name), getattr(log, name))
    assert list(back.active_constraints) == list(log.active_constraints)
    assert list(back.nearest_manifold) == list(log.nearest_manifold)
    assert back.method == log.method and back.joint_names == arm.joint_names
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        Log.load(tmp_path / "nope.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="not a pnskit log"):
        Log.load(tmp_path / "other.npz")


def test_joint_limit_scenario_decelerates_continuously(arm):
    """Fig. 13 through the planner: TL comes to rest before its limit, q̈ stays small and continuous."""
    sc = make_scenario("joint_limit", arm)
    log = Planner(arm, make_solver("pns", arm, sc.q0)).run(sc.q0, sc.reference)
    tl = arm.joint_index("TL")
    assert log.q[:, tl].min() >= arm.lower[tl]
    active = np.array(["limit:TL:lower" in a for a in log.active_constraints])
    assert active.any() and not active[0]
    assert abs(log.qdot[-1, tl]) < 1e-3  # at rest at the end
    # continuity: the largest step change of q̈ when the row switches on is no larger than
    # elsewhere by more than a small factor (no jump)
    jerk = np.abs(np.diff(log.qddot, axis=0)).max(axis=1)
    switch = np.flatnonzero(np.diff(active.astype(int)) != 0)
    assert switch.size >= 1
    assert np.abs(log.qddot).max() < 2.0
    assert jerk[switch].max() < 0.05
    # the pseudo-inverse on the same path violates the limit
    log_pinv = Planner(arm, make_solver("pinv", arm, sc.q0)).run(sc.q0, sc.reference)
    assert log_pinv.q[:, tl].min() < arm.lower[tl] - 0.1


def test_pinv_passes_through_L2_and_wrist(arm):
    """The constructed paths do lead the pseudo-inverse into the manifolds they were built on."""
    from pnskit.avoidance.distance import SingularityDistance
    from pnskit.singularity import PUBLISHED

    table1 = SingularityDistance(PUBLISHED)
    for name, manifold, tol in (("line_through_L2", "L2", 1e-3), ("line_through_wrist", "A3", 1e-3)):
        sc = make_scenario(name, arm)
        log = Planner(arm, make_solver("pinv", arm, sc.q0), monitor=table1).run(sc.q0, sc.reference)
        assert log.distance[0] > 0.15
        k = int(np.argmin(log.distance))
        assert log.nearest_manifold[k] == manifold
        assert log.distance[k] < tol
        assert log.t[k] == pytest.approx(sc.duration / 2, abs=0.05)


def test_scenarios_and_methods_registry(arm):
    assert set(SCENARIOS) == {"line_through_L2", "line_through_wrist", "joint_limit", "avoid_L2"}
    assert "pns+sphere" in METHODS and "pinv" in METHODS
    with pytest.raises(ValueError, match="unknown scenario"):
        make_scenario("nope", arm)
    with pytest.raises(ValueError, match="unknown method"):
        make_solver("nope", arm)


@pytest.mark.parametrize("scenario", ["avoid_L2", "line_through_wrist"])
def test_avoidance_goes_around_where_pinv_goes_through(arm, scenario):
    """Scenario (d) (and the wrist path): PNS + safety sphere keeps d ≥ d_circ and tracks E exactly."""
    from pnskit.avoidance.defaults import DEFAULT_D_CIRC

    sc = make_scenario(scenario, arm)
    pinv = Planner(arm, make_solver("pinv", arm, sc.q0)).run(sc.q0, sc.reference)
    assert pinv.distance.min() < 1e-3
    log = Planner(arm, make_solver("pns+sphere", arm, sc.q0)).run(sc.q0, sc.reference)
    assert log.distance.min() >= DEFAULT_D_CIRC
    # Exact along the path; the constant-speed line ends with a dead stop (the reference's twist
    # drops to 0 after its duration), which no arm with finite acceleration can follow.
    on_path = log.reference_time < sc.duration - 1e-9
    assert log.task_error[on_path].max() <= 1e-6
    assert np.nanmax(log.tracking_error[on_path]) <= 1e-6
    assert log.summary(arm)["envelope_violations"] == 0
    assert any(a.startswith(("sphere:", "sphere_profile:")) for a in log.active_constraints)
    assert (np.abs(log.qdot) <= arm.velocity_limit).all()


class _GcProbe:
    """A PNS proxy that records whether the cyclic collector runs during its steps (and may fail)."""

    def __init__(self, solver, fail_at: int | None = None) -> None:
        self.solver, self.frame, self.fail_at = solver, solver.frame, fail_at
        self.enabled: list[bool] = []

    def step(self, q, xdot, qdot_prev=None, dt=None):
        import gc

        self.enabled.append(gc.isenabled())
        if self.fail_at is not None and len(self.enabled) > self.fail_at:
            raise RuntimeError("a failing tick")
        return self.solver.step(q, xdot, qdot_prev=qdot_prev, dt=dt)


def test_the_loop_pauses_the_cyclic_collector_and_creates_no_cycles(arm):
    """pause_gc: off during the ticks, restored after (also when a tick raises, and left off when it
    was off); and nothing the loop drops needs the collector: a 2 s run with it paused leaves no
    unreachable objects for gc.collect() to find (the oracle for "no reference cycles")."""
    import gc

    q0 = arm.neutral() + 0.3
    ref = StraightLine(start=arm.placement(q0), end=arm.placement(q0).translation + [0.05, 0.0, 0.0],
                       duration=2.0)
    solver = pnskit.PNS(arm, avoid_singularities=True)
    Planner(arm, solver, monitor=None).run(q0, ref)  # a first run: whatever is built once is built
    assert gc.isenabled()
    gc.collect()
    probe = _GcProbe(solver)
    Planner(arm, probe, monitor=None).run(q0, ref)
    assert gc.isenabled() and len(probe.enabled) > 1000 and not any(probe.enabled)
    gc.disable()
    try:
        log = Planner(arm, solver, monitor=None).run(q0, ref)
        assert not gc.isenabled()  # left as it was
        assert gc.collect() == 0, "the loop left reference cycles behind"
    finally:
        gc.enable()
    assert log.completed
    probe = _GcProbe(solver)
    Planner(arm, probe, monitor=None, pause_gc=False).run(q0, ref)
    assert all(probe.enabled)
    with pytest.raises(RuntimeError, match="failing tick"):  # a step fault: stopped, the log kept, raised on request
        Planner(arm, _GcProbe(solver, fail_at=10), monitor=None).run(q0, ref).raise_for_fault()
    assert gc.isenabled()


def test_summary_keys_carry_their_units(arm):
    """Log.summary's dimensional keys end in their unit; the older names still read the same value;
    the values agree with the log's own arrays (max |q̈|, max tracking error, time scaled, delay)."""
    from pnskit.control.log import SUMMARY_ALIASES, Summary

    q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    start = arm.placement(q0)
    line = StraightLine(duration=0.1, start=start, end=start.translation + [0.0, 0.0, 0.01])
    log = Planner(arm, pnskit.PseudoInverse(arm), rate=200.0).run(q0, line)
    s = log.summary(arm)
    assert isinstance(s, Summary)
    assert {"max_qddot_rad_s2", "max_tracking_error_m", "min_distance_rad", "time_scaled_s", "delay_s"} <= set(s)
    assert not set(SUMMARY_ALIASES) & set(s)  # old names are read, not listed
    for old, new in SUMMARY_ALIASES.items():
        assert old in s and s[old] == s[new] and s.get(old) == s[new]
    assert s["max_qddot_rad_s2"] == np.abs(log.qddot).max()
    assert s["max_tracking_error_m"] == np.nanmax(log.tracking_error)
    assert s["delay_s"] == max(0.0, log.t[-1] - log.duration)
    with pytest.raises(KeyError):
        s["duration"]


def test_poses_only_shows_the_pose_and_twist_and_hides_the_joint_path(arm):
    """PosesOnly.of(a JointPath): the same target and twist at every time, no joint preference and
    no preview of its own; without a reference to show it says so."""
    from pnskit.control.reference import JointPath, PosesOnly
    from pnskit.errors import InputError

    q0 = np.r_[0.1, 0.35, 0.4, 0.6, -0.9, 0.3, 0.8, 0.2]
    step = np.r_[0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]  # TL ends inside its [0, 0.6]
    inner = JointPath(duration=1.0, gain=5.0, arm=arm, q_start=q0, q_end=q0 + step)
    assert inner.joint_preference(0.5, q0) is not None  # the inner reference has a joint path
    shown = PosesOnly.of(inner)
    assert (shown.duration, shown.gain) == (1.0, 5.0)
    for t in (0.0, 0.37, 1.0):
        p, R = shown.target(t)
        p_i, R_i = inner.target(t)
        assert np.array_equal(p, p_i) and np.array_equal(R, R_i)
        assert np.array_equal(shown.twist(t), inner.twist(t))
        assert shown.joint_preference(t, q0) is None
        assert shown.preview_scale(t, arm.velocity_limit, arm.acceleration_limit) == 1.0
    with pytest.raises(InputError, match="PosesOnly needs the reference"):
        PosesOnly(duration=1.0).twist(0.0)
