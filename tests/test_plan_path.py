"""plan_path: Cartesian planning with look-ahead over the redundancy.

Oracles (tests/oracles.py): Pinocchio's FK of every control sample against the requested
path at the sample's path time, numpy's SVD at every sample and midpoint, finite differences for
the envelope, coal for collisions, a numpy pseudo-inverse for the premise of the walking tasks and
scipy's random-restart least squares for reachability.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("toppra")

from oracles import (  # noqa: E402
    Collisions,
    envelope,
    pose_errors,
    positions,
    pseudo_inverse_min_ratio,
    reachable,
    sigma_ratios,
    with_midpoints,
)
from pnskit import InputError  # noqa: E402
from pnskit.control import StraightLine  # noqa: E402
from pnskit.plan import Obstacle, PathOptions, PlanStatus, plan_path  # noqa: E402
from pnskit.plan.tasks import load_walking_tasks, outward_lines  # noqa: E402

RATIO_MIN = 5e-3
POSITION_TOL, ORIENTATION_TOL = 1e-4, 1e-3


def _targets(reference, tau):
    P, R = zip(*(reference.target(float(t)) for t in tau), strict=True)
    return np.array(P), np.array(R)


def check_on_path(arm, traj, reference, q0, obstacles=()):
    """Every oracle of the module doc on a planned trajectory; returns its min σ ratio."""
    assert np.allclose(traj.q[0], q0, atol=1e-12)
    assert traj.tau[0] == 0.0 and np.all(np.diff(traj.tau) >= -1e-12)
    ep, er = pose_errors(arm, traj.q, *_targets(reference, traj.tau))
    assert ep.max() <= POSITION_TOL and er.max() <= ORIENTATION_TOL, (ep.max(), er.max())
    r = sigma_ratios(arm, with_midpoints(traj.q))
    assert r.min() >= RATIO_MIN, r.min()
    rv, ra, inside = envelope(arm, traj.t, traj.q)
    assert rv <= 1.0 + 1e-9 and ra <= 1.0 + 1e-9 and inside, (rv, ra)
    assert Collisions(arm, obstacles).first_hit(with_midpoints(traj.q)) == -1
    return float(r.min())


@pytest.fixture(scope="module")
def walking():
    """Five of the stored walking tasks (the benchmark runs all 30)."""
    tasks = load_walking_tasks()
    assert len(tasks) == 30
    return tasks[::6]


def test_walking_tasks_are_what_they_claim(arm, walking):
    """The premise, re-checked: the pseudo-inverse's σ ratio drops below 1e-3 on every task."""
    for task in walking:
        ref = task.reference(arm)
        assert pseudo_inverse_min_ratio(arm, ref, task.q0) < 1e-3, task.index


def test_plan_path_keeps_e_on_the_path_and_the_arm_off_the_map(arm, walking):
    """Lines of E that walk the pseudo-inverse into the map but have a conditioned joint path: fraction 1 on all."""
    for task in walking:
        ref = task.reference(arm)
        traj = plan_path(arm, task.q0, ref, options=PathOptions(seed=task.index))
        assert traj.success, (task.index, traj.reason, traj.message)
        assert traj.tau[-1] == pytest.approx(ref.duration)
        check_on_path(arm, traj, ref, task.q0)


def test_plan_path_stops_where_the_conditioned_workspace_ends(arm):
    """Lines out past the reach: the plan stops at most one station before an independent
    reachability search (random-restart least squares within the limits, σ ratio ≥ floor) stops."""
    rng = np.random.default_rng(0)
    for q0, line in outward_lines(arm, 2, seed=3):
        traj = plan_path(arm, q0, line)
        assert 0.0 < traj.fraction < 1.0
        assert traj.status in (PlanStatus.UNREACHABLE, PlanStatus.UNAVOIDABLE_SINGULARITY,
                               PlanStatus.JOINT_LIMIT), traj.status
        assert traj.message
        check_on_path(arm, traj, line, q0)
        stations = np.array(traj.info["stations"])
        end = traj.tau[-1]
        k = int(np.searchsorted(stations, end + 1e-9))  # the first station not reached
        # the oracle can find the planner's last configurations' pose (it is not too weak) …
        assert reachable(arm, *line.target(end), RATIO_MIN, 16, rng)
        # … and none at most one station after the plan stops
        if reachable(arm, *line.target(stations[k]), RATIO_MIN, 16, rng):
            assert not reachable(arm, *line.target(stations[k + 1]), RATIO_MIN, 16, rng), (k, traj.message)


def _obstacle_in_the_way(arm, tasks):
    """A task, its free plan and a ball where that plan's elbow passes, while the task's conditioned
    witness path keeps its whole arm clear of the ball (so a valid plan around it exists), the ball
    clear of the start and of E's path."""
    from pnskit.plan.tasks import witness_path

    for task in tasks:
        ref = task.reference(arm)
        free = plan_path(arm, task.q0, ref)
        wit = witness_path(arm, task)[::4]
        B_free = np.array([arm.position(free.joint_position(t), "B") for t in np.linspace(0, free.duration, 60)])
        B_wit = np.array([arm.position(q, "B") for q in wit])
        gap = np.array([np.linalg.norm(B_wit - b, axis=1).min() for b in B_free])
        i = int(np.argmax(gap))
        ball = Obstacle.sphere(0.03, B_free[i], name="ball")
        E = np.array([ref.target(t)[0] for t in np.linspace(0.0, ref.duration, 50)])
        col = Collisions(arm, [ball])
        if gap[i] > 0.1 and np.linalg.norm(E - B_free[i], axis=1).min() > 0.15 and col.first_hit(wit) == -1 \
                and col.first_hit(free.q) >= 0:
            return task, ref, free, ball
    raise AssertionError("no walking task has a free plan and a witness far enough apart")


def test_plan_path_goes_around_an_obstacle(arm):
    task, ref, free, ball = _obstacle_in_the_way(arm, load_walking_tasks()[2:6])
    assert free.success
    traj = plan_path(arm, task.q0, ref, [ball])
    assert traj.success, traj.message
    check_on_path(arm, traj, ref, task.q0, [ball])


def test_plan_path_takes_a_list_of_poses(arm, walking):
    q0 = walking[0].q0
    M0 = arm.placement(q0)
    corners = [M0] + [pin.SE3(M0.rotation, M0.translation + d) for d in ([0.05, 0, 0], [0.05, 0.05, 0], [0, 0.05, 0.02])]
    traj = plan_path(arm, q0, corners)
    assert traj.success, traj.message
    knots = np.concatenate([[0.0], np.cumsum([np.linalg.norm(b.translation - a.translation)
                                              for a, b in zip(corners[:-1], corners[1:], strict=True)])])
    for M, tau in zip(corners, knots, strict=True):
        i = int(np.argmin(np.abs(traj.tau - tau)))
        assert abs(traj.tau[i] - tau) < 1e-3 or i in (0, len(traj) - 1)
        p = arm.position(traj.q[i])
        assert np.linalg.norm(p - M.translation) < 0.002  # within the path's motion of one sample
    assert np.linalg.norm(arm.position(traj.q[-1]) - corners[-1].translation) < POSITION_TOL


def test_plan_path_follows_every_kind_of_reference(arm, walking):
    """Circle, PoseTarget (a straight line to its goal), JointPath, and a Trajectory itself."""
    from pnskit.control import Circle, JointPath, PoseTarget

    q0 = walking[0].q0
    M0 = arm.placement(q0)
    goal = pin.SE3(M0.rotation @ pin.exp3(np.array([0.0, 0.0, 0.3])), M0.translation + [0.03, -0.02, 0.02])
    q1 = q0 + 0.05 * np.sign(0.5 * (arm.lower + arm.upper) - q0)
    refs = [Circle(duration=1.0, start=M0, centre=M0.translation + [0.02, 0, 0], normal=[0, 0, 1]),
            PoseTarget(duration=1.0, goal=goal), JointPath(duration=1.0, arm=arm, q_start=q0, q_end=q1)]
    for ref in refs:
        traj = plan_path(arm, q0, ref)
        assert traj.success, (type(ref).__name__, traj.message)
        if isinstance(ref, PoseTarget):
            assert np.linalg.norm(arm.position(traj.q[-1]) - goal.translation) < POSITION_TOL
        else:
            check_on_path(arm, traj, ref, q0)
    again = plan_path(arm, q0, traj)  # a planned trajectory is a path too (its own time)
    assert again.success


def test_plan_path_reports_bad_requests(arm, walking):
    task = walking[0]
    ref = task.reference(arm)
    with pytest.raises(InputError, match="from the path's start"):
        plan_path(arm, task.q0 + 0.05, ref)
    with pytest.raises(InputError, match="Reference or a list of poses"):
        plan_path(arm, task.q0, "a line")
    with pytest.raises(InputError, match="at least 2 poses"):
        plan_path(arm, task.q0, [arm.placement(task.q0)])
    singular = task.q0.copy()
    singular[arm.joint_index("SH")] = 0.0
    singular[arm.joint_index("UA")] = 0.0
    singular[arm.joint_index("EL")] = 0.0  # L2
    M = arm.placement(singular)
    on_map = plan_path(arm, singular, StraightLine(duration=1.0, start=M, end=M.translation + [0.05, 0, 0]),
                       options=PathOptions(escape_radius=0.0))  # no self-motion escape allowed
    assert on_map.fraction == 0.0 and on_map.status is PlanStatus.START_INVALID
    assert on_map.reason == "unavoidable singularity" and "singular map" in on_map.message
    # a pose 10 m away: refused by the reach bound before any search (Pinocchio's FK of random
    # configurations as the oracle that the bound holds)
    from pnskit.plan.cartesian import reach_bound

    origin, reach = reach_bound(arm, arm.end_frame)
    rng = np.random.default_rng(3)
    fk = np.array([arm.placement(q).translation for q in arm.random_configuration(rng, 300)])
    assert np.linalg.norm(fk - origin, axis=1).max() <= reach
    M0 = arm.placement(task.q0)
    far = plan_path(arm, task.q0, [M0, pin.SE3(M0.rotation, M0.translation + [10.0, 0.0, 0.0])])
    assert far.fraction == 0.0 and far.status is PlanStatus.UNREACHABLE and far.reason == "unreachable pose"
    assert "beyond the arm's reach" in far.message and "stations" not in far.info


def _point_to_polyline(p: np.ndarray, P: np.ndarray) -> float:
    """Distance [m] from ``p`` to the polyline through the rows of ``P``."""
    a, b = P[:-1], P[1:]
    ab = b - a
    s = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
    return float(np.linalg.norm(a + s[:, None] * ab - p, axis=1).min())


def test_plan_path_through_a_cluttered_scene_plans_as_in_an_empty_one():
    """A MotionBenchMaker shelf (benchmarks/data/mbm): E's poses along a seeded straight joint segment from
    the problem's goal (a grasp among the shelves) that is valid at every sample, so a conditioned,
    collision-free joint path for it exists. plan_path plans all of it in the scene, as it does with no
    obstacle; every sample on E's polyline by Pinocchio's FK, conditioned by numpy's SVD, inside the
    envelope by finite differences and free of collision by coal (built here from the URDF)."""
    import gzip
    import json
    from pathlib import Path

    from pnskit import load_arm
    from pnskit.plan import ValidityChecker, load_scene

    data = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / "mbm"
    arm = load_arm(str(data / "panda_spherized.urdf"))
    p = json.load(gzip.open(data / "mbm_panda.json.gz", "rt"))["problems"][0]
    assert p["scene"].startswith("bookshelf_small")
    obstacles = load_scene(p).obstacles
    checker = ValidityChecker.from_options(arm, obstacles)
    rng = np.random.default_rng(3)
    s = np.linspace(0.0, 1.0, 40)
    for _ in range(40):
        d = rng.normal(size=arm.nq)
        Q = np.asarray(p["q_goal"])[None, :] + s[:, None] * (0.3 / np.linalg.norm(d) * d)[None, :]
        if all(r is None for r in checker.reasons(Q, floor=2.0)):
            break
    else:
        pytest.fail("no valid segment from the goal in 40 seeded directions")
    poses = [arm.placement(q) for q in Q]
    P = np.array([M.translation for M in poses])
    oracle = Collisions(arm, obstacles, urdf=data / "panda_spherized.urdf")
    assert oracle.first_hit(Q) == -1  # the premise, by coal
    for obs in (obstacles, ()):
        traj = plan_path(arm, Q[0], poses, obs, PathOptions(seed=0))
        assert traj.status is PlanStatus.PLANNED and traj.fraction == 1.0, traj.message
        E = positions(arm, traj.q, arm.end_frame)
        assert max(_point_to_polyline(e, P) for e in E) <= POSITION_TOL
        assert np.linalg.norm(E[-1] - P[-1]) <= POSITION_TOL
        assert sigma_ratios(arm, with_midpoints(traj.q), arm.end_frame).min() >= RATIO_MIN
        rv, ra, inside = envelope(arm, traj.t, traj.q)
        assert rv <= 1.0 + 1e-9 and ra <= 1.0 + 1e-9 and inside, (rv, ra)
        assert oracle.first_hit(with_midpoints(traj.q)) == -1
