"""plan_motion: joint-space planning around the singular map and obstacles, timed by TOPP-RA.

Oracles (tests/oracles.py, none of them pnskit.plan): numpy's SVD of Pinocchio's Jacobian at
every control sample and every midpoint, finite differences of the sampled positions for the
envelope, coal (a geometry model built here from the URDF/SRDF) at every sample and midpoint —
finer than the planner's 0.01 rad motion checks (a sample is ≤ v·dt ≈ 2 mrad from the next).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("ompl")
pytest.importorskip("toppra")

from oracles import Collisions, envelope, sigma_ratios, with_midpoints  # noqa: E402
from pnskit import InputError  # noqa: E402
from pnskit.plan import MotionOptions, Obstacle, PlanStatus, ValidityChecker, plan_motion  # noqa: E402
from pnskit.plan.tasks import crossing_pairs  # noqa: E402

RATIO_MIN = 5e-3


@pytest.fixture(scope="module")
def pairs(arm):
    return crossing_pairs(arm, 10, seed=17)


def _check_trajectory(arm, traj, q_start, q_goal, obstacles=()):
    assert traj.success, (traj.reason, traj.message)
    assert np.allclose(traj.q[0], q_start, atol=1e-9) and np.allclose(traj.q[-1], q_goal, atol=1e-9)
    assert np.allclose(traj.qdot[[0, -1]], 0.0, atol=1e-9)
    rv, ra, inside = envelope(arm, traj.t, traj.q)
    assert rv <= 1.0 + 1e-9 and ra <= 1.0 + 1e-9 and inside, (rv, ra, inside)
    r = sigma_ratios(arm, with_midpoints(traj.q))
    assert r.min() >= RATIO_MIN, r.min()
    hit = Collisions(arm, obstacles).first_hit(with_midpoints(traj.q))
    assert hit == -1, f"sample {hit} collides"
    return r.min()


def test_plan_motion_goes_around_the_map(arm, pairs):
    """Seeded start/goal pairs whose straight joint line passes through a manifold of Table 1:
    planned on ≥ 95 %, conditioned all along."""
    assert len(pairs) == 10
    done, slow = 0, []
    v, a = arm.velocity_limit, arm.acceleration_limit
    for i, (qa, qb) in enumerate(pairs):
        line = qa + np.linspace(0.0, 1.0, 801)[:, None] * (qb - qa)
        assert sigma_ratios(arm, line).min() < RATIO_MIN  # the direct motion does cross the map
        traj = plan_motion(arm, qa, qb, options=MotionOptions(seed=i))
        if traj.success:
            _check_trajectory(arm, traj, qa, qb)
            done += 1
            d = np.abs(qb - qa)  # no motion is faster than the slowest joint's bang-bang over its |Δq|
            bound = np.where(d < v * v / a, 2.0 * np.sqrt(d / a), d / v + v / a).max()
            assert traj.duration >= bound - 1e-3
            slow.append(traj.duration / bound)
    assert done >= math.ceil(0.95 * len(pairs)), f"{done}/{len(pairs)}"
    # the path is pulled taut toward the straight line before it is timed (plan.shorten)
    assert np.median(slow) <= 1.5, np.round(slow, 2)


def test_plan_motion_goes_around_an_obstacle(arm, pairs):
    qa, qb = pairs[0]
    line = qa + np.linspace(0.0, 1.0, 201)[:, None] * (qb - qa)
    # a sphere where E passes halfway along the direct motion
    ball = Obstacle.sphere(0.06, arm.position(line[100]), name="ball")
    assert Collisions(arm, [ball]).first_hit(line) >= 0
    traj = plan_motion(arm, qa, qb, [ball], options=MotionOptions(seed=3))
    _check_trajectory(arm, traj, qa, qb, [ball])
    assert traj.obstacles == (ball,)


def test_plan_motion_is_reproducible_and_the_planner_selectable(arm, pairs):
    qa, qb = pairs[1]
    a = plan_motion(arm, qa, qb, options=MotionOptions(seed=5))
    b = plan_motion(arm, qa, qb, options=MotionOptions(seed=5))
    assert np.array_equal(a.q, b.q) and np.array_equal(a.t, b.t)
    other = plan_motion(arm, qa, qb, options=MotionOptions(seed=5, planner="KPIECE1"))
    _check_trajectory(arm, other, qa, qb)
    assert other.info["planner"] == "KPIECE1"


def test_degenerate_requests_are_reported(arm, pairs):
    qa, qb = pairs[2]
    folded = None
    rng = np.random.default_rng(0)
    col = Collisions(arm)
    for q in arm.random_configuration(rng, 500):
        if col.first_hit(q[None]) == 0:
            folded = q
            break
    assert folded is not None
    bad_start = plan_motion(arm, folded, qb)
    assert bad_start.fraction == 0.0 and bad_start.status is PlanStatus.START_INVALID, bad_start.status
    assert bad_start.reason == "start in collision"
    assert "in collision" in bad_start.message
    singular = qa.copy()
    singular[arm.joint_index("SH")] = 0.0
    singular[arm.joint_index("UA")] = 0.0
    singular[arm.joint_index("EL")] = 0.0  # L2 of Table 1
    if col.first_hit(singular[None]) == -1:
        on_map = plan_motion(arm, qa, singular, options=MotionOptions(escape_radius=0.0))  # no escape allowed
        assert on_map.fraction == 0.0 and on_map.status is PlanStatus.GOAL_INVALID
        assert on_map.reason == "goal on the singular map"
    # the map distance as the criterion names it (d = 0 on L2)
    assert "map distance 0.000 rad" in ValidityChecker(arm, singular="map").describe(singular)
    nowhere = plan_motion(arm, qa, qb, options=MotionOptions(time_limit=1e-7))
    assert nowhere.fraction == 0.0 and nowhere.status is PlanStatus.NO_PATH_IN_TIME
    same = plan_motion(arm, qa, qa)
    assert same.success and len(same) == 1 and same.status is PlanStatus.PLANNED
    outside = qa.copy()
    outside[0] = 4.0
    with pytest.raises(InputError, match="outside the joint limits"):
        plan_motion(arm, outside, qb)
    with pytest.raises(InputError, match="unknown planner"):
        plan_motion(arm, qa, qb, options=MotionOptions(planner="Dijkstra"))
    with pytest.raises(InputError, match="q_start has non-finite"):
        plan_motion(arm, qa * np.nan, qb)
    with pytest.raises(InputError, match=r"q_goal must have shape"):
        plan_motion(arm, qa, qb[:-1])


def _pinocchio_det(arm, q) -> float:
    model, data = arm.model, arm.model.createData()
    import pinocchio as pin

    return float(np.linalg.det(pin.computeFrameJacobian(model, data, q, model.getFrameId(arm.end_frame),
                                                        pin.LOCAL_WORLD_ALIGNED)))


def test_start_and_goal_that_no_conditioned_path_joins_are_reported_before_any_search(singular_map):
    """UR5 (6 DOF): its elbow and wrist families are walls of the joint space. Pairs on opposite
    sides are refused at once, by det J's sign (Pinocchio's J, numpy's det as the oracle) or, with
    the map, by the wall; and on a straight line and on random detours between them σ really
    reaches 0 (the oracle: numpy's SVD along the paths). A pair on one side still plans."""
    pytest.importorskip("example_robot_data")
    arm, ur5_map = singular_map("ur5")  # the session's map of UR5 (shared with the map tests)
    rng = np.random.default_rng(5)
    elbow, wrist = arm.joint_names.index("elbow_joint"), arm.joint_names.index("wrist_2_joint")
    found = {"det": None, "wall": None}
    valid = ValidityChecker(arm, singular="both", clearance=0.005, manifolds=ur5_map)  # as plan_motion checks
    while any(v is None for v in found.values()):
        qs = rng.uniform(-2.5, 2.5, arm.nq)
        qs[elbow], qs[wrist] = rng.uniform(0.5, 2.5), rng.uniform(0.5, 2.5)
        qg = rng.uniform(-2.5, 2.5, arm.nq)
        qg[elbow], qg[wrist] = -rng.uniform(0.5, 2.5), -rng.uniform(0.5, 2.5)  # both walls crossed
        if valid.describe(qs) or valid.describe(qg):
            continue
        key = "det" if _pinocchio_det(arm, qs) * _pinocchio_det(arm, qg) < 0 else "wall"
        found[key] = found[key] or (qs, qg)
    for key, (qs, qg) in found.items():
        # the oracle's side of it: every tried path between them meets σ ≈ 0
        for _ in range(5):
            detour = rng.uniform(-1.0, 1.0, arm.nq)
            s = np.linspace(0.0, 1.0, 2001)[:, None]
            Q = qs + s * (qg - qs) + np.sin(np.pi * s) * detour
            assert sigma_ratios(arm, Q, arm.end_frame).min() < 1e-2
        checker = (ValidityChecker(arm, clearance=0.005) if key == "det" else
                   ValidityChecker(arm, singular="map", clearance=0.005, manifolds=ur5_map))
        traj = plan_motion(arm, qs, qg, options=MotionOptions(time_limit=30.0), validity=checker)
        assert traj.fraction == 0.0 and traj.status is PlanStatus.SEPARATED_BY_MAP, (key, traj.status)
        assert ("det J" in traj.message) == (key == "det"), traj.message
        if key == "wall":
            assert "elbow_joint" in traj.message or "wrist_2_joint" in traj.message
            assert traj.info["planning_time"] < 5.0  # refused by the test, not by the search's time limit
    qs, qg = found["det"][0], found["det"][0].copy()
    qg[0] += 0.5  # the base joint alone: the same side of every wall
    assert plan_motion(arm, qs, qg).success
