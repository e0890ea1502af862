"""Planner cases a probe found outside the listed ones: a start that is its goal on the map, a seed OMPL
cannot take, and a timed path whose reported q̈ passed the limit where the differences of q did not."""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from pnskit.control import StraightLine
from pnskit.errors import InputError
from pnskit.plan import MotionOptions, Obstacle, PathOptions, PlanStatus, plan_motion, plan_path


@pytest.mark.parametrize(("robot", "q"), [("rtr6", [0.0, 0.3, 0, 0, 0, 0, 0, 0]),
                                          ("ur5", [0.0, -1.5708, 0.0, -1.5708, 0.0, 0.0]),
                                          ("xarm7", [0.0] * 7)])
def test_a_start_that_is_its_goal_on_the_map_stays_as_a_declared_escape(robot, q):
    arm = pnskit.load_arm() if robot == "rtr6" else pnskit.load_robot(robot)
    q = np.array(q, dtype=float)
    traj = plan_motion(arm, q, q, [], MotionOptions(seed=1, time_limit=1.0))
    assert traj.status is PlanStatus.PLANNED and len(traj) == 1
    assert np.array_equal(traj.q[0], q) and not np.any(traj.qdot) and not np.any(traj.qddot)
    ratio = np.linalg.svd(arm.jacobian(q), compute_uv=False)
    assert ratio[-1] / ratio[0] < 5e-3  # on the map: the floor does not hold at the one sample ...
    for end in ("start_escape", "goal_escape"):  # ... which is declared an escape, as every endpoint on the map is
        esc = traj.info[end]
        assert esc["length"] == 0.0 and esc["q"] == q.tolist() and esc["ratio"][0] < 5e-3
    assert "stays there" in traj.message


def test_a_conditioned_start_that_is_its_goal_has_no_escape(arm):
    q = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    traj = plan_motion(arm, q, q, [], MotionOptions(seed=1, time_limit=1.0))
    assert traj.status is PlanStatus.PLANNED and len(traj) == 1
    assert "start_escape" not in traj.info and traj.info["min_ratio"] >= 5e-3 and traj.message == ""


def test_a_seed_ompl_cannot_take_is_refused_by_name(arm):
    with pytest.raises(InputError, match="seed must be an integer in"):
        MotionOptions(seed=2**64 - 1)  # OMPL is seeded with seed + 1, an unsigned 64-bit integer
    q = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    assert plan_motion(arm, q, q + 0.05, [], MotionOptions(seed=2**64 - 2, time_limit=1.0)).success


def test_the_reported_velocities_and_accelerations_are_inside_the_limits(arm):
    """A plan_path line whose q̈ (the timing's own, between TOPP-RA's grid points) reached 1.0012 × the limit
    on the first joint while the differences of the samples stayed at 0.9963 ×."""
    q0 = np.array([-1.1170934396360095, 0.38039379288500785, 2.1514512036597733, 1.8674526544759464,
                   2.0234709792879912, -2.0919510717481904, -1.9913742429767323, -2.75478803109699])
    line = StraightLine(start=arm.placement(q0), end=[-0.26547059685884417, -0.26851763883257257, 1.0831536075120287],
                        duration=1.151634689810946)
    ball = Obstacle.sphere(0.1, [-0.3640055931367602, -0.3688748942349386, 0.9597671930197635])
    traj = plan_path(arm, q0, line, [ball], PathOptions(seed=1))
    assert traj.success
    assert np.abs(traj.qddot / arm.acceleration_limit).max() <= 1.0
    assert np.abs(traj.qdot / arm.velocity_limit).max() <= 1.0
    dt = traj.dt  # and the samples' own differences, at rest before and after
    q = np.vstack([traj.q[:1], traj.q, traj.q[-1:]])
    assert (np.abs(np.diff(q, 2, axis=0)) / dt**2 / arm.acceleration_limit).max() <= 1.0
