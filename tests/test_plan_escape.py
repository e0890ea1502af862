"""Starts and goals on the singular map: left (reached) along a short straight escape on which
σ_min/σ_max rises (falls) monotonically, the floor held everywhere else.

Oracles (tests/oracles.py, not pnskit.plan): numpy's SVD of Pinocchio's Jacobian at every
control sample (monotone along the escape, ≥ r_min after it), finite differences for the
envelope, coal at every sample and midpoint.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ompl")
pytest.importorskip("toppra")

from oracles import Collisions, envelope, pose_errors, sigma_ratios, with_midpoints  # noqa: E402
from pnskit import load_arm  # noqa: E402
from pnskit.plan import (  # noqa: E402
    DEFAULT_ESCAPE_RADIUS,
    MotionOptions,
    Obstacle,
    PlanStatus,
    ValidityChecker,
    plan_motion,
    plan_path,
)
from pnskit.plan.escape import BENT_CHORDS, ESCAPE_FLOOR, ESCAPE_STEP, bent_escapes, escapes  # noqa: E402
from pnskit.plan.tasks import crossing_pairs  # noqa: E402
from pnskit.singularity import PUBLISHED  # noqa: E402

RATIO_MIN = 5e-3
ROOT = Path(__file__).resolve().parents[1]
HOME = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def _escape_end(traj, q_end: np.ndarray, from_start: bool) -> int:
    """Index of the sample where the escape segment meets the planned motion (at rest there)."""
    hit = np.flatnonzero(np.abs(traj.q - q_end).max(axis=1) < 1e-9)
    assert hit.size, "the escaped configuration is not on the trajectory"
    return int(hit[0] if from_start else hit[-1])


def _check(arm, traj, q_start, q_goal, frame="E", collisions=None):
    assert traj.status is PlanStatus.PLANNED, (traj.status, traj.message)
    assert np.allclose(traj.q[0], q_start, atol=1e-12) and np.allclose(traj.q[-1], q_goal, atol=1e-12)
    rv, ra, inside = envelope(arm, traj.t, traj.q)
    assert rv <= 1.0 + 1e-9 and ra <= 1.0 + 1e-9 and inside, (rv, ra, inside)
    r = sigma_ratios(arm, traj.q, frame)
    lo, hi = 0, len(traj.q)  # the samples that must hold the floor: [lo, hi)
    if "start_escape" in traj.info:
        esc = traj.info["start_escape"]
        end = _escape_end(traj, np.array(esc["q"]), True)
        assert esc["length"] <= DEFAULT_ESCAPE_RADIUS
        assert np.linalg.norm(traj.q[end] - q_start) <= DEFAULT_ESCAPE_RADIUS + 1e-9
        if r[0] < RATIO_MIN:  # a singular start: σ rises all along its escape (else the floor holds on it)
            assert np.all(np.diff(r[:end + 1]) >= -1e-12), "σ ratio falls along the start's escape"
            lo = end
    if "goal_escape" in traj.info:
        esc = traj.info["goal_escape"]
        end = _escape_end(traj, np.array(esc["q"]), False)
        assert np.linalg.norm(traj.q[end] - q_goal) <= DEFAULT_ESCAPE_RADIUS + 1e-9
        if r[-1] < RATIO_MIN:
            assert np.all(np.diff(r[end:]) <= 1e-12), "σ ratio rises along the goal's escape"
            hi = end + 1
    assert r[lo:hi].min() >= RATIO_MIN, r[lo:hi].min()  # the floor everywhere else
    if collisions is not None:
        assert collisions.first_hit(with_midpoints(traj.q)) == -1
    return r


def test_the_home_pose_is_left_and_reached(arm):
    """The bundled arm's home pose (five families of Table 1 meet there, σ_min = 0) as start and as goal."""
    assert sigma_ratios(arm, HOME[None])[0] < 1e-12
    qa, qb = crossing_pairs(arm, 2, seed=17)[1]
    col = Collisions(arm)
    out = plan_motion(arm, HOME, qa, options=MotionOptions(seed=1, time_limit=5.0))
    r = _check(arm, out, HOME, qa, collisions=col)
    assert r[0] < 1e-12 and "start_escape" in out.info
    back = plan_motion(arm, qb, HOME, options=MotionOptions(seed=1, time_limit=5.0))
    r = _check(arm, back, qb, HOME, collisions=col)
    assert r[-1] < 1e-12 and "goal_escape" in back.info


def test_every_table1_family_has_a_monotone_escape(arm):
    """Seeded members of each of the ten families (inside the limits, not in contact): an escape of
    ≤ escape_radius exists, σ rises along it at finer samples than the planner's (numpy SVD at the
    samples and midpoints) and coal finds no pair closer than the clearance on it."""
    checker = ValidityChecker(arm, clearance=0.005)
    col = Collisions(arm)
    index = [arm.joint_names.index(j) for j in PUBLISHED[0].joint_names]
    for m in PUBLISHED:
        members = np.zeros((40, arm.nq))
        members[:, index] = m.sample(40, rng=11)
        members[:, arm.joint_index("TL")] = 0.3
        ok = [q for q in members if ((q >= arm.lower) & (q <= arm.upper)).all() and col.first_hit(q[None]) == -1]
        assert ok, m.name
        for q in ok[:1]:
            assert sigma_ratios(arm, q[None])[0] < 1e-9, m.name  # on the family indeed
            found = escapes(checker, q)
            assert found, m.name
            e = found[0]
            assert e.length <= DEFAULT_ESCAPE_RADIUS and np.allclose(e.q[0], q)
            fine = np.vstack([e.q, 0.5 * (e.q[1:] + e.q[:-1])])
            fine = fine[np.argsort(np.linalg.norm(fine - q, axis=1))]
            assert np.all(np.diff(sigma_ratios(arm, fine)) >= -1e-12), m.name
            assert sigma_ratios(arm, e.q[-1:])[0] >= RATIO_MIN
            assert col.first_hit(fine) == -1


def test_ur5_elbow_straight_start_plans():
    """UR5 (example-robot-data) from its elbow-straight pose (elbow_joint = 0: σ_min = 0)."""
    pytest.importorskip("example_robot_data")
    import pnskit

    ur5 = pnskit.load_robot("ur5")
    q0 = np.array([0.0, -1.57, 0.0, -1.57, 1.57, 0.0])
    q1 = np.array([0.8, -1.2, 1.2, -1.4, 1.2, 0.3])
    assert sigma_ratios(ur5, q0[None], ur5.end_frame)[0] < 1e-12
    checker = ValidityChecker(ur5, clearance=0.005)  # plan_motion's defaults, built once
    refused = plan_motion(ur5, q0, q1, options=MotionOptions(escape_radius=0.0), validity=checker)
    assert refused.status is PlanStatus.START_INVALID
    # a goal with det J of the other sign: the separation proof applies to the escaped ends, so the
    # planner takes an escape on the goal's side, not the shortest one (Pinocchio's det as the oracle)
    import pinocchio as pin

    data, fid = ur5.model.createData(), ur5.model.getFrameId(ur5.end_frame)

    def det(q):
        return float(np.linalg.det(pin.computeFrameJacobian(ur5.model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)))

    found = escapes(checker, q0)
    shortest = found[0]
    first_other = next(e for e in found if det(e.end) * det(shortest.end) < 0)  # the first on det's other side
    q2 = first_other.end + 0.3 * first_other.direction  # a goal beyond it, on its side
    assert checker.describe(q2) == ""
    assert det(shortest.end) * det(q2) < 0 < det(first_other.end) * det(q2)
    traj = plan_motion(ur5, q0, q2, options=MotionOptions(seed=0, time_limit=5.0), validity=checker)
    _check(ur5, traj, q0, q2, ur5.end_frame)
    assert det(np.array(traj.info["start_escape"]["q"])) * det(q2) > 0
    # q = 0 (elbow straight, the arm stretched out level): escapes exist, σ rising along each (numpy SVD)
    zero = np.zeros(6)
    found = escapes(checker, zero)
    assert found and sigma_ratios(ur5, zero[None], ur5.end_frame)[0] < 1e-12
    for e in found:
        assert np.all(np.diff(sigma_ratios(ur5, e.q, ur5.end_frame)) >= -1e-12)
        assert sigma_ratios(ur5, e.q[-1:], ur5.end_frame)[0] >= RATIO_MIN


def test_a_start_inside_the_clearance_margin_is_left_with_the_distance_rising(arm):
    """A sphere 2 mm from the arm at a conditioned start (5 mm clearance): the trajectory leaves it
    along an escape on which coal's smallest distance (the oracle's model) never decreases."""
    qa, qb = crossing_pairs(arm, 3, seed=17)[2]
    centre = arm.position(qa) + np.array([0.0, 0.0, 0.12])
    probe = Collisions(arm, [Obstacle.sphere(0.05, centre)])
    d0 = probe.min_distance(qa)
    ball = Obstacle.sphere(0.05 + d0 - 0.002, centre, name="ball")  # a sphere's distance is linear in its radius
    col = Collisions(arm, [ball])
    assert 0.0015 < col.min_distance(qa) < 0.0025
    traj = plan_motion(arm, qa, qb, [ball], options=MotionOptions(seed=2, time_limit=5.0))
    _check(arm, traj, qa, qb, collisions=col)
    assert "start_escape" in traj.info
    end = _escape_end(traj, np.array(traj.info["start_escape"]["q"]), True)
    d = np.array([col.min_distance(q) for q in traj.q[:end + 1:5]] + [col.min_distance(traj.q[end])])
    assert np.all(np.diff(d) >= -1e-9) and d[-1] >= 0.005, d


def test_plan_path_leaves_the_home_pose_by_a_self_motion(arm):
    """plan_path from the home pose: E stays at the path's start (Pinocchio FK) while the arm leaves
    the map (σ rising monotonically, numpy SVD), then follows the line with the floor held."""
    from pnskit.control import StraightLine

    M = arm.placement(HOME)
    line = StraightLine(duration=1.0, start=M, end=M.translation + [0.0, 0.05, -0.05])
    traj = plan_path(arm, HOME, line)
    assert traj.status is PlanStatus.PLANNED, (traj.status, traj.message)
    esc = traj.info["start_escape"]
    assert esc["length"] <= DEFAULT_ESCAPE_RADIUS
    end = _escape_end(traj, np.array(esc["q"]), True)
    assert np.all(traj.tau[:end + 1] == 0.0)
    P, R = zip(*(line.target(float(t)) for t in traj.tau), strict=True)
    ep, er = pose_errors(arm, traj.q, np.array(P), np.array(R))
    assert ep.max() <= 1e-4 and er.max() <= 1e-3, (ep.max(), er.max())
    r = sigma_ratios(arm, traj.q)
    assert r[0] < 1e-12 and np.all(np.diff(r[:end + 1]) >= -1e-12)
    assert r[end:].min() >= RATIO_MIN
    rv, ra, inside = envelope(arm, traj.t, traj.q)
    assert rv <= 1.0 + 1e-9 and ra <= 1.0 + 1e-9 and inside
    assert Collisions(arm).first_hit(with_midpoints(traj.q)) == -1


def test_every_escape_region_of_a_multiply_singular_start_is_reached():
    """UR5 stretched out (q = 0: elbow and wrist singular) and upright ([0, −π/2, 0, −π/2, 0, 0]: shoulder,
    elbow and wrist): their escapes lead into regions the singular set cuts apart, and det J (the only
    proof for n = 6) does not tell them apart. A goal beyond any escape is planned to — the search gets
    every unseparated escape as a start state — where taking the shortest unseparated one failed
    (3 of these 3 goals: 'no path found' in 3 s). Checked by numpy's SVD, the envelope and the ends."""
    pytest.importorskip("example_robot_data")
    import pnskit

    ur5 = pnskit.load_robot("ur5")
    checker = ValidityChecker(ur5, clearance=0.005)
    cases = [(np.zeros(6), (3, 4)), (np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0]), (1,))]
    for q0, which in cases:
        assert sigma_ratios(ur5, q0[None], ur5.end_frame)[0] < 1e-12
        found = escapes(checker, q0)
        for k in which:
            goal = found[k].end + 0.4 * found[k].direction  # beyond escape k, on its side
            assert checker.describe(goal) == ""
            traj = plan_motion(ur5, q0, goal, options=MotionOptions(seed=0, time_limit=3.0), validity=checker)
            _check(ur5, traj, q0, goal, ur5.end_frame)


MBM = ROOT / "benchmarks" / "data" / "mbm"


def _mbm_problem(scene: str, index: int) -> dict:
    import gzip
    import json

    found = [p for p in json.load(gzip.open(MBM / "mbm_panda.json.gz", "rt"))["problems"]
             if p["scene"] == scene and p["index"] == index]
    assert len(found) == 1
    return found[0]


def test_a_goal_whose_straight_escapes_all_collide_is_reached_by_a_bent_one():
    """MotionBenchMaker's table_pick #80: the goal (σ ratio 2.1e-3, 15 mm from the arm's own links) has no
    straight escape — every direction along which σ rises meets the 5 mm clearance first. The bent escape:
    σ rises monotonically along its fine samples (numpy SVD), coal's smallest distance (the oracle's model,
    built from the spherized URDF and SRDF) stays ≥ the clearance, the samples are ≤ ESCAPE_STEP apart
    along ≤ BENT_CHORDS chords; and plan_motion reaches the goal along it, σ falling monotonically there
    and the floor held everywhere else, collision-free at every sample and midpoint."""
    from pnskit.plan import load_scene

    arm = load_arm(MBM / "panda_spherized.urdf")
    p = _mbm_problem("table_pick_panda", 80)
    obstacles = load_scene(p).obstacles
    checker = ValidityChecker.from_options(arm, obstacles)
    qs, qg = np.array(p["q_start"]), np.array(p["q_goal"])
    r_goal = sigma_ratios(arm, qg[None], arm.end_frame)[0]
    assert r_goal < RATIO_MIN and escapes(checker, qg) == []
    (bent,) = bent_escapes(checker, qg)
    r = sigma_ratios(arm, bent.q, arm.end_frame)
    assert np.all(np.diff(r) >= -1e-12) and r[-1] >= ESCAPE_FLOOR * RATIO_MIN * (1 - 1e-9), r[-1]
    assert np.allclose(bent.q[0], qg) and np.allclose(bent.q[-1], bent.vertices[-1])
    assert 2 <= len(bent.vertices) <= BENT_CHORDS + 1 and bent.length <= DEFAULT_ESCAPE_RADIUS
    assert np.linalg.norm(np.diff(bent.q, axis=0), axis=1).max() <= ESCAPE_STEP * (1 + 1e-9)
    col = Collisions(arm, obstacles, urdf=MBM / "panda_spherized.urdf")
    assert min(col.min_distance(q) for q in bent.q[::4]) >= checker.clearance
    traj = plan_motion(arm, qs, qg, options=MotionOptions(seed=0, time_limit=10.0), validity=checker)
    _check(arm, traj, qs, qg, frame=arm.end_frame, collisions=col)
    assert "goal_escape" in traj.info and np.allclose(traj.info["goal_escape"]["q"], bent.end)
