"""The MuJoCo plant: protocol, tracking of a slow regular joint path, effort clamp, bad input."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="pnskit.sim needs the optional extra pnskit[sim]")

from pnskit.control.plant import KinematicPlant, Plant, PlantState  # noqa: E402
from pnskit.sim import MujocoPlant, RecordingPlant, ServoGains, SimulationError  # noqa: E402

DT = 1e-3  # the planner's 1 kHz


def _quintic_path(arm, seed=0, duration=2.0, amplitude=0.5):
    """A slow regular joint-space path: quintic blend from q0 to q1 (zero speed and
    acceleration at both ends); set-points (q_cmd, q̇_cmd) for the end of each period."""
    rng = np.random.default_rng(seed)
    span = np.where(np.array(arm.joint_types) == "prismatic", 0.2, 1.0)
    q0 = np.clip(0.5 * arm.random_configuration(rng), arm.lower + 0.1 * span, arm.upper - 0.1 * span)
    q1 = np.clip(q0 + amplitude * span * rng.uniform(-1, 1, arm.nq), arm.lower, arm.upper)
    t = np.arange(1, int(round(duration / DT)) + 1) * DT
    x = t / duration
    s = 10 * x**3 - 15 * x**4 + 6 * x**5
    sd = (30 * x**2 - 60 * x**3 + 30 * x**4) / duration
    return q0, q0 + s[:, None] * (q1 - q0), sd[:, None] * (q1 - q0)


def _run(plant, arm, q0, Q, QD):
    plant.reset(q0)
    err, ratio, sat = np.empty(len(Q)), 0.0, 0
    for k, (q_cmd, qd_cmd) in enumerate(zip(Q, QD)):
        st = plant.step(q_cmd, qd_cmd, DT)
        err[k] = np.linalg.norm(plant.end_position() - arm.position(q_cmd))
        ratio = max(ratio, float(np.max(np.abs(st.effort) / plant.effort_limit)))
        sat += bool(st.saturated.any())
    return err, ratio, sat, st


@pytest.fixture(scope="module")
def plant(arm):
    return MujocoPlant(arm)


def test_satisfies_the_plant_protocol(plant, arm):
    assert isinstance(plant, Plant) and isinstance(KinematicPlant(arm.nq), Plant)
    st = plant.reset(arm.neutral())
    assert isinstance(st, PlantState)
    for field in (st.q, st.qdot, st.effort, st.saturated):
        assert field.shape == (arm.nq,)
    assert st.saturated.dtype == bool
    assert plant.effort_limit.shape == (arm.nq,) and plant.end_position().shape == (3,)
    assert plant.model is plant.sim.model and plant.data is not None


def test_reset_holds_the_pose_against_gravity(plant, arm):
    q0 = np.array([0.3, 0.2, 0.6, 0.5, -0.9, 0.3, 0.7, 0.1])
    st = plant.reset(q0)
    assert np.allclose(st.q, q0) and np.allclose(st.qdot, 0)
    for _ in range(500):
        st = plant.step(q0, np.zeros(arm.nq), DT)
    assert np.abs(st.q - q0).max() < 1e-6  # gravity compensation: no sag
    assert np.abs(st.effort).max() > 1.0  # ... but it does hold a weight (TL carries the arm)
    assert plant.time == pytest.approx(0.5)


@pytest.mark.parametrize("name,seed", [("rtr6", 0), ("rtr6", 1), ("ur5", 0), ("panda", 0)])
def test_slow_regular_path_tracks_the_kinematic_one_within_1mm(request, name, seed):
    arm = request.getfixturevalue(name)
    plant = MujocoPlant(arm)  # gravity on, default servo
    q0, Q, QD = _quintic_path(arm, seed)
    err, ratio, sat, st = _run(plant, arm, q0, Q, QD)
    assert err.max() < 1e-3, f"E off the kinematic path by {err.max() * 1e3:.3f} mm"
    assert sat == 0 and ratio < 1.0
    assert np.abs(st.q - Q[-1]).max() < 1e-3


def test_recording_plant_lines_up_with_the_set_points(arm):
    q0, Q, QD = _quintic_path(arm, amplitude=0.2)
    rec = RecordingPlant(MujocoPlant(arm))
    rec.reset(q0)
    for q_cmd, qd_cmd in zip(Q[:300], QD[:300]):
        rec.step(q_cmd, qd_cmd, DT)
    assert bool(RecordingPlant(rec.plant)) and rec.samples == 301 and np.allclose(rec.t, np.arange(301) * DT)
    assert rec.q.shape == (301, arm.nq) and rec.saturated.dtype == bool
    assert np.allclose(rec.q[0], q0) and np.abs(rec.q[1:] - Q[:300]).max() < 1e-3
    plan_E = np.array([arm.position(q) for q in np.vstack([q0, Q[:300]])])
    m = rec.summary(plan_position=plan_E, target_position=plan_E)
    assert 0 < m["max_path_error"] == m["max_tracking_error"] < 1e-3
    assert m["saturated_share"] == 0.0 and m["finite"] == 1.0 and 0 < m["max_effort_ratio"] < 1
    with pytest.raises(ValueError, match="plan_position"):
        rec.summary(plan_position=np.zeros((5, 2)))
    with pytest.raises(ValueError, match="nothing recorded"):
        RecordingPlant(MujocoPlant(arm, sim=rec.plant.sim)).summary()
    with pytest.raises(TypeError, match="end_position"):
        RecordingPlant(KinematicPlant(arm.nq))


def test_kinematic_plant_is_the_set_point(arm):
    p = KinematicPlant(arm.nq)
    q0, Q, QD = _quintic_path(arm)
    st = p.reset(q0)
    assert np.array_equal(st.q, q0) and not st.saturated.any()
    st = p.step(Q[0], QD[0], DT)
    assert np.array_equal(st.q, Q[0]) and np.array_equal(st.qdot, QD[0]) and not st.effort.any()


def test_effort_is_clamped_at_the_urdf_limits(plant, arm):
    q0 = np.array([0.0, 0.3, 0.5, 0.5, -0.8, 0.3, 0.7, 0.0])
    plant.reset(q0)
    span = np.where(np.array(arm.joint_types) == "prismatic", 0.2, 1.0)
    seen = np.zeros(arm.nq, dtype=bool)
    for _ in range(20):  # a huge step of the set-point
        st = plant.step(q0 + span, np.zeros(arm.nq), DT)
        assert (np.abs(st.effort) <= plant.effort_limit * (1 + 1e-12)).all()
        at_limit = np.isclose(np.abs(st.effort), plant.effort_limit, rtol=1e-9)
        assert not (at_limit & ~st.saturated).any()  # at the limit ⇒ flagged
        seen |= st.saturated
    assert seen[:5].all()
    assert np.all(plant.saturated_time <= 20 * DT + 1e-12) and plant.saturated_time[0] >= 10 * DT
    assert np.array_equal(plant.saturated_time > 0, seen)  # the positioning joints (large inertia, large gains) saturate
    assert np.allclose(plant.effort_limit, [150, 800, 150, 100, 100, 50, 30, 30])


def test_gravity_compensation_is_inside_the_clamp(arm):
    plant = MujocoPlant(arm, effort_limit=np.full(arm.nq, 1.0))  # too weak to hold the arm
    q0 = np.array([0.0, 0.3, 0.5, 0.5, -0.8, 0.3, 0.7, 0.0])
    plant.reset(q0)
    for _ in range(50):
        st = plant.step(q0, np.zeros(arm.nq), DT)
        assert (np.abs(st.effort) <= 1.0 + 1e-12).all()
    assert st.saturated[arm.joint_index("TL")]  # the lift cannot carry the arm with 1 N
    assert st.q[arm.joint_index("TL")] < q0[arm.joint_index("TL")] - 1e-3  # ... and sags


def test_velocity_servo_and_gravity_off(arm):
    q0, Q, QD = _quintic_path(arm, amplitude=0.2)
    plant = MujocoPlant(arm, gains=ServoGains.from_bandwidth(arm, mode="velocity"), gravity=False)
    err, _, sat, _ = _run(plant, arm, q0, Q[:500], QD[:500])
    assert np.allclose(plant.model.opt.gravity, 0) and sat == 0
    assert err.max() < 5e-3  # no position feedback: drift, but small over 0.5 s


def test_bad_input_is_named(plant, arm):
    q0 = arm.neutral()
    fresh = MujocoPlant(arm, sim=plant.sim)
    with pytest.raises(RuntimeError, match="reset"):
        fresh.step(q0, np.zeros(arm.nq), DT)
    plant.reset(q0)
    with pytest.raises(ValueError, match="q_cmd"):
        plant.step(np.full(arm.nq, np.nan), np.zeros(arm.nq), DT)
    with pytest.raises(ValueError, match="qdot_cmd"):
        plant.step(q0, np.zeros(arm.nq - 1), DT)
    with pytest.raises(ValueError, match="q_cmd"):
        plant.step(q0[:3], np.zeros(arm.nq), DT)
    with pytest.raises(ValueError, match="qdot0"):
        plant.reset(q0, np.full(arm.nq, np.inf))
    with pytest.raises(ValueError, match="multiple"):
        plant.step(q0, np.zeros(arm.nq), 1.2e-3 + 1e-7)
    with pytest.raises(ValueError, match="dt"):
        plant.step(q0, np.zeros(arm.nq), -1e-3)
    assert plant.substeps(1e-3) == 2 and plant.substeps(1e-3 + 5e-10) == 2
    with pytest.raises(ValueError, match="not both"):
        MujocoPlant(arm, sim=plant.sim, gravity=False)


def test_divergence_raises_instead_of_a_silent_reset(arm, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT in the working directory
    stiff = ServoGains(kp=np.full(arm.nq, 1e9), kv=np.full(arm.nq, 1e3))
    plant = MujocoPlant(arm, gains=stiff, effort_limit=np.full(arm.nq, 1e12), timestep=1e-3)
    plant.reset(arm.neutral() + 0.1)
    with pytest.raises(SimulationError, match="diverged"):
        for _ in range(2000):
            plant.step(arm.neutral() + 0.5, np.zeros(arm.nq), DT)


# ------------------------------------------------------- behind the planner
def test_planner_run_in_mujoco_tracks_the_kinematic_run(arm):
    import inspect

    import pnskit
    from pnskit.control import Planner, StraightLine

    if "plant" not in inspect.signature(Planner).parameters:
        pytest.skip("the Planner has no plant= keyword yet")
    q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    start = arm.placement(q0)
    line = StraightLine(duration=2.0, start=start, end=start.translation + [0.0, 0.1, -0.05], gain=100.0)
    plan = Planner(arm, pnskit.PNS(arm)).run(q0, line)
    recorder = RecordingPlant(MujocoPlant(arm))
    Planner(arm, pnskit.PNS(arm), plant=recorder).run(q0, line)
    assert recorder.samples >= len(plan)
    m = recorder.summary(plan_position=plan.position)
    assert m["max_path_error"] < 1e-3 and m["finite"] == 1.0 and m["saturated_share"] == 0.0


def test_simulated_run_replays_beside_its_plan(arm):
    """The viewer shows the simulated run (measured q) with the kinematic plan as the ghost."""
    import inspect

    import pnskit
    from pnskit.control import Planner, StraightLine
    from pnskit.viewer import ArmViewer

    if "plant" not in inspect.signature(Planner).parameters:
        pytest.skip("the Planner has no plant= keyword yet")
    q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    start = arm.placement(q0)
    line = StraightLine(duration=0.5, start=start, end=start.translation + [0.0, 0.05, 0.0], gain=100.0)
    plan = Planner(arm, pnskit.PseudoInverse(arm)).run(q0, line)
    sim = Planner(arm, pnskit.PseudoInverse(arm), plant=MujocoPlant(arm)).run(q0, line)
    assert sim.effort.shape == sim.q.shape and not sim.saturated.any()
    assert np.abs(sim.q - sim.q_command).max() < 1e-3  # measured vs set-point
    viewer = ArmViewer(arm, serve=False)
    traj = viewer.replay(sim, ghost=plan, max_frames=20)
    assert np.array_equal(traj.q, sim.q)
    html = viewer.html()
    assert "ghost" in viewer._robots and len(html) > 100_000


def test_compare_gives_kinematic_and_simulated_rows(arm, tmp_path, monkeypatch):
    import inspect

    import pnskit
    from pnskit.control import Planner, StraightLine
    from pnskit.sim import compare

    if "plant" not in inspect.signature(Planner).parameters:
        pytest.skip("the Planner has no plant= keyword yet")
    q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    start = arm.placement(q0)
    line = StraightLine(duration=0.5, start=start, end=start.translation + [0.0, 0.03, 0.0], gain=100.0)
    c = compare(arm, lambda: pnskit.PNS(arm), q0, line)
    m = c.metrics()
    assert m["max_path_error"] < 1e-3 and m["finite"] == 1.0 and m["sim_completed"] == 1.0
    plan_row, sim_row = c.rows(arm)
    assert plan_row.keys() == sim_row.keys() and (plan_row["run"], sim_row["run"]) == ("kinematic", "MuJoCo")
    assert float(sim_row["max |τ|/τmax"]) > 0 and sim_row["saturated [%]"] == "0.0"
    with pytest.raises(TypeError, match="make_solver"):
        compare(arm, pnskit.PNS(arm), q0, line)
    # a diverging simulation is reported, not raised
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT in the working directory
    wild = compare(arm, lambda: pnskit.PseudoInverse(arm), q0, line, timestep=1e-3,
                   gains=ServoGains(kp=np.full(arm.nq, 1e9), kv=np.full(arm.nq, 1e3)),
                   effort_limit=np.full(arm.nq, 1e12))
    assert wild.sim is None and "diverged" in wild.error and wild.rows(arm)[1]["run"] == "MuJoCo (diverged)"


def _ramp_lag(plant, q0, joint, speed=0.5, ticks=400):
    """The largest |q_cmd − q| [rad] of ``joint`` while its set-point ramps at ``speed`` [rad/s] from rest."""
    plant.reset(q0)
    v = np.zeros(len(q0))
    v[joint] = speed
    q_cmd, lag = q0.copy(), 0.0
    for _ in range(ticks):
        q_cmd = q_cmd + v * DT
        st = plant.step(q_cmd, v, DT)
        lag = max(lag, abs(q_cmd[joint] - st.q[joint]))
    return lag, st


def test_damping_is_fed_forward_inside_the_clamp():
    """A joint whose URDF damping dwarfs its servo gains (xArm7's last: b = 2 N·m·s/rad, kv ≈ 0.05) follows
    its set-point with the damping fed forward and lags far behind without it; the feed-forward
    counts in the effort clamp and its saturation flag."""
    from pnskit import load_robot

    arm = load_robot("xarm7")
    q0 = np.array([0.3, 0.2, -0.1, 0.9, 0.2, 0.7, 0.78])
    on, off = MujocoPlant(arm), MujocoPlant(arm, damping_compensation=False)
    assert on.sim.joint_damping[6] == 2.0 and on.gains.kv[6] < 0.1  # the case: damping ≫ kv
    lag_on, st = _ramp_lag(on, q0, 6)
    lag_off, _ = _ramp_lag(off, q0, 6)
    # measured 8.8 and 129 mrad: what is left is MuJoCo's soft dry friction (not fed forward)
    assert lag_on < 0.015 and lag_off > 0.1
    assert abs(st.qdot[6] - 0.5) < 0.02
    # damping only, no friction: the feed-forward is the damping's torque exactly
    bare = MujocoPlant(arm)
    bare.model.dof_frictionloss[:] = 0.0
    lag_exact, st = _ramp_lag(bare, q0, 6)
    assert lag_exact < 1e-4 and abs(st.effort[6] - 2.0 * 0.5) < 1e-2
    # inside the clamp: with 0.5 N·m allowed, the 1 N·m of b·v saturates and is flagged
    weak = MujocoPlant(arm, effort_limit=np.r_[np.full(6, 50.0), 0.5])
    weak.model.dof_frictionloss[:] = 0.0
    _, st = _ramp_lag(weak, q0, 6, ticks=50)
    assert st.saturated[6] and abs(st.effort[6]) <= 0.5 + 1e-12
