"""The planned Trajectory: storage, the Reference it is, tracked by the Planner with PNS, executed in
MuJoCo, drawn in meshcat; the optional extra; TOPP-RA's timing checked by finite differences."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("toppra")

import pnskit  # noqa: E402
from oracles import envelope, pose_errors, sigma_ratios  # noqa: E402
from pnskit.control import Planner  # noqa: E402
from pnskit.plan import Obstacle, Trajectory, plan_path, time_optimal  # noqa: E402
from pnskit.plan.tasks import load_walking_tasks  # noqa: E402


@pytest.fixture(scope="module")
def planned(arm):
    task = load_walking_tasks()[4]
    ref = task.reference(arm)
    return task, ref, plan_path(arm, task.q0, ref, [Obstacle.box([0.1, 0.1, 0.1], [0.0, 0.8, 0.3], name="crate")])


def test_save_and_load_give_the_same_trajectory(arm, planned, tmp_path):
    _, _, traj = planned
    path = traj.save(tmp_path / "plan")
    back = Trajectory.load(path, arm)
    for name in ("t", "q", "qdot", "qddot", "tau", "target_position", "target_rotation"):
        assert np.array_equal(getattr(back, name), getattr(traj, name)), name
    assert (back.fraction, back.reason, back.joint_names) == (traj.fraction, traj.reason, traj.joint_names)
    assert [o.to_dict() for o in back.obstacles] == [o.to_dict() for o in traj.obstacles]
    assert back.info["stations"] == traj.info["stations"]
    assert np.allclose(back.twist(0.5 * traj.duration), traj.twist(0.5 * traj.duration))
    with pytest.raises(pnskit.InputError, match="not found"):
        Trajectory.load(tmp_path / "nothing.npz")


def test_the_trajectory_is_a_consistent_reference(arm, planned):
    _, ref, traj = planned
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId("E")
    for k in np.linspace(0, len(traj) - 1, 25).astype(int):
        t = float(traj.t[k])
        assert np.allclose(traj.joint_position(t), traj.q[k]) and np.allclose(traj.joint_velocity(t), traj.qdot[k])
        J = pin.computeFrameJacobian(model, data, traj.q[k], fid, pin.LOCAL_WORLD_ALIGNED)
        assert np.allclose(traj.twist(t), J @ traj.qdot[k], atol=1e-12)
        p, R = traj.target(t)
        p_ref, R_ref = ref.target(traj.tau[k])
        assert np.allclose(p, p_ref) and np.allclose(R, R_ref)
    # between samples: the Hermite interpolant's velocity is the derivative of its position
    t = 0.5 * (traj.t[100] + traj.t[101])
    h = 1e-7
    fd = (traj.joint_position(t + h) - traj.joint_position(t - h)) / (2 * h)
    assert np.allclose(fd, traj.joint_velocity(t), atol=1e-5)
    # on the joint path: the path's velocity, and no correction back to it
    velocity, correction = traj.joint_preference(t, traj.joint_position(t))
    assert np.allclose(velocity, traj.joint_velocity(t)) and np.allclose(correction, 0.0)
    off = traj.joint_position(t) + 0.01
    assert np.all(traj.joint_preference(t, off)[1] < 0.0)  # off the path: the correction points back


def test_the_planner_tracks_it_with_pns_and_the_joint_preference(arm, planned):
    """PNS follows the plan's redundancy through z_r (q̇_d + k_q (q_d − q)) and stays conditioned where
    the pseudo-inverse on the bare line walks into the map."""
    task, ref, traj = planned
    log = Planner(arm, pnskit.PNS(arm), monitor=None).run(task.q0, traj)
    assert log.completed
    P, R = zip(*(ref.target(traj.tau_at(float(t))) for t in log.reference_time), strict=True)
    ep, _ = pose_errors(arm, log.q, np.array(P), np.array(R))
    assert ep.max() < 1e-4, ep.max()
    deviation = max(np.abs(q - traj.joint_position(float(tau))).max() for q, tau in zip(log.q, log.reference_time, strict=True))
    assert deviation < 1e-3, deviation
    assert sigma_ratios(arm, log.q[::10]).min() >= 5e-3
    summary = log.summary(arm)
    assert summary["envelope_violations"] == 0
    ref.gain = 50.0
    pinv = Planner(arm, pnskit.PseudoInverse(arm), monitor=None, rate=500.0).run(task.q0, ref)
    assert sigma_ratios(arm, pinv.q).min() < 1e-3


def test_mujoco_executes_the_plan(arm, planned):
    pytest.importorskip("mujoco")
    from pnskit.sim import MujocoPlant

    _, _, traj = planned
    run = traj.execute(MujocoPlant(arm))
    assert run["q"].shape == traj.q.shape
    assert run["error"].max() < 0.02, run["error"].max()
    assert not run["saturated"].any()


def test_it_is_drawn_in_meshcat(arm, planned):
    import umsgpack

    from pnskit.viewer import ArmViewer, show_plan

    _, _, traj = planned
    viewer = ArmViewer(arm, serve=False)
    show_plan(viewer, traj, max_frames=20)
    paths = [c.get("path", "") for c in map(umsgpack.unpackb, viewer.vis.window.commands())
             if c.get("type") == "set_object"]
    assert any(p.endswith("obstacles/crate") for p in paths), paths
    assert any("/requested/" in p for p in paths) and any("/path/" in p for p in paths)


def test_timing_passes_the_envelope_by_finite_differences(arm):
    """TOPP-RA's result sampled at 1 kHz, checked on its own: a path with sharp turns."""
    rng = np.random.default_rng(4)
    W = np.clip(arm.neutral() + rng.normal(0.0, 0.6, (6, arm.nq)), arm.lower, arm.upper)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))])
    timed = time_optimal(s, W, arm.velocity_limit, arm.acceleration_limit, 1e-3, arm.lower - 10, arm.upper + 10)
    rv, ra, _ = envelope(arm, timed.t, timed.q)
    assert rv <= 1.0 and ra <= 1.0
    assert rv > 0.9 or ra > 0.9  # time-optimal: some limit is (nearly) reached
    assert np.allclose(timed.q[[0, -1]], W[[0, -1]])


def test_without_the_extra_the_package_names_it(tmp_path):
    code = ("import sys\nsys.modules['ompl'] = None\n"
            "try:\n    import pnskit.plan\nexcept ImportError as exc:\n    print(exc)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    assert 'pip install "pnskit[plan]"' in out.stdout and "ompl" in out.stdout
