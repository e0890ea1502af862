"""Separation proofs of the planners: joint walls (:mod:`pnskit.plan.joint_walls`) and det J.

Oracles, independent of the proofs: UR5's det J = c · sin q₃ · sin q₅ · s(q) (elbow, wrist, shoulder) with
det J from numpy on Pinocchio's Jacobian; the sign pattern (or, on limits wider than 2π, the interval
between multiples of π) of those factors is constant along any joint path that avoids σ_min = 0.
"""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pnskit import load_arm
from pnskit.plan import MotionOptions, PlanStatus, ValidityChecker, plan_motion
from pnskit.plan.joint_walls import joint_walls

DATA = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / "mbm"
ELBOW, WRIST = 2, 4


@pytest.fixture(scope="module")
def mbm_ur5():
    return load_arm(DATA / "ur5_spherized.urdf")


def _det(arm, q) -> float:
    return float(np.linalg.det(arm.jacobian(q)))  # Pinocchio's Jacobian, numpy's determinant


def _pattern(arm, q) -> tuple:
    """(⌊q₃/π⌋, ⌊q₅/π⌋, sign det J/(sin q₃ sin q₅)): on limits within ±π the first two are the signs of
    sin q₃ and sin q₅; constant along a path that avoids σ_min = 0 (module doc)."""
    s = math.sin(q[ELBOW]) * math.sin(q[WRIST])
    return math.floor(q[ELBOW] / math.pi), math.floor(q[WRIST] / math.pi), int(np.sign(_det(arm, q) / s))


def _ratio(arm, q) -> float:
    s = np.linalg.svd(arm.jacobian(q), compute_uv=False)
    return s[-1] / s[0]


def test_ur5_walls_are_elbow_and_wrist_and_divide_det_j(mbm_ur5):
    """The scan finds exactly q₃ ≡ 0 and q₅ ≡ 0 (mod π); det J / (sin q₃ sin q₅) stays bounded and converges
    as q₃ → 0 or q₅ → 0 (the factors divide det J: the quotient is continuous), by finite evaluation."""
    arm = mbm_ur5
    walls = joint_walls(arm, arm.chain_kernel(arm.frame_id(arm.end_frame)).chain)
    assert [(w.joint, w.values) for w in walls] == [(ELBOW, (-math.pi, 0.0)), (WRIST, (-math.pi, 0.0))]
    assert walls[0].family() == "elbow_joint ≡ 0 (mod π)" and walls[0].factor() == "sin(elbow_joint)"
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, 6)
        for j in (ELBOW, WRIST):
            for v in (0.0, math.pi):
                quot = []
                for eps in (1e-3, 1e-4, 1e-5):
                    p = q.copy()
                    p[j] = v + eps
                    quot.append(_det(arm, p) / (math.sin(p[ELBOW]) * math.sin(p[WRIST])))
                assert max(map(abs, quot)) < 1.0  # |det J| ≤ Π σ of a UR5 ≲ 0.1
                # Cauchy: the steps shrink with ε (a pole would make them grow 10× per step)
                assert abs(quot[1] - quot[2]) <= 0.2 * abs(quot[0] - quot[1]) + 1e-9  # + rounding / ε


def test_mbm_ur5_problems_end_separated_in_the_proof(mbm_ur5):
    """Vendored MBM UR5 problems the benchmark proves separated (a factor not zero at the singular standard
    start has the other sign at the goal) end SEPARATED_BY_MAP before any escape or search."""
    arm = mbm_ur5
    problems = json.load(gzip.open(DATA / "mbm_ur5.json.gz", "rt"))["problems"]
    picked = {("bookshelf_small_ur5", 1), ("table_pick_ur5", 2), ("table_under_pick_ur5", 1)}
    checker = ValidityChecker(arm, collision=False, clearance=0.005)
    seen = 0
    for p in problems:
        if (p["scene"], p["index"]) not in picked:
            continue
        qs, qg = np.clip(p["q_start"], arm.lower, arm.upper), np.clip(p["q_goal"], arm.lower, arm.upper)
        fixed = [j for j in (ELBOW, WRIST) if abs(math.sin(qs[j])) > 1e-9]
        assert any(math.sin(qs[j]) * math.sin(qg[j]) < 0 for j in fixed)  # the oracle: separated
        traj = plan_motion(arm, qs, qg, options=MotionOptions(time_limit=10.0), validity=checker)
        assert traj.status is PlanStatus.SEPARATED_BY_MAP, traj.message
        name = arm.joint_names[next(j for j in fixed if math.sin(qs[j]) * math.sin(qg[j]) < 0)]
        assert f"{name} ≡ 0 (mod π)" in traj.message and f"sin({name})" in traj.message
        assert "search_time" not in traj.info  # refused by the proof, not by the search
        seen += 1
    assert seen == 3


@pytest.mark.parametrize("robot", ["mbm", "erd"])
def test_separation_agrees_with_the_factor_oracle(robot, mbm_ur5):
    """Seeded random regular pairs: ``separation`` says separated exactly where the pattern of
    (sin q₃, sin q₅, det J / (sin q₃ sin q₅)) — intervals between multiples of π on ±2π limits — differs.
    Example-robot-data's UR5 has limits ±2π (two ends with sin q₃ of one sign can lie across q₃ = π)."""
    if robot == "erd":
        pytest.importorskip("example_robot_data")
        import pnskit

        arm = pnskit.load_robot("ur5")
    else:
        arm = mbm_ur5
    checker = ValidityChecker(arm, collision=False)
    rng = np.random.default_rng(1)
    said = {True: 0, False: 0}
    for _ in range(400):
        qs, qg = (rng.uniform(arm.lower, arm.upper) for _ in range(2))
        if min(_ratio(arm, qs), _ratio(arm, qg)) < 1e-4:
            continue
        apart = bool(checker.separation(qs, qg))
        assert apart == (_pattern(arm, qs) != _pattern(arm, qg)), (qs, qg)
        said[apart] += 1
    assert min(said.values()) >= 10


def test_planned_pairs_were_never_separated(mbm_ur5):
    """Pairs plan_motion plans: the proof said nothing, and the pattern is the same at every sample."""
    pytest.importorskip("ompl")
    arm = mbm_ur5
    checker = ValidityChecker(arm, collision=False)
    rng = np.random.default_rng(2)
    planned = 0
    while planned < 2:
        qs = rng.uniform(-2.5, 2.5, 6)
        qg = qs + rng.uniform(-0.5, 0.5, 6)
        if checker.describe(qs) or checker.describe(np.clip(qg, arm.lower, arm.upper)):
            continue
        traj = plan_motion(arm, qs, qg, options=MotionOptions(time_limit=1.0, seed=0), validity=checker)
        if traj.status is not PlanStatus.PLANNED:
            continue
        planned += 1
        assert checker.separation(qs, qg) == ""
        assert {_pattern(arm, q) for q in traj.q[::10]} == {_pattern(arm, qs)}


def test_no_claim_from_an_end_on_a_wall(mbm_ur5):
    """The MBM standard start (elbow straight, q₃ = 0, det J ≈ 0 of either sign by rounding): goals on
    either side of q₃ = 0 with the wrist's sign are never separated (escapes lead to both sides)."""
    arm = mbm_ur5
    checker = ValidityChecker(arm, collision=False)
    qs = np.array([0.0, -1.5707, 0.0, -1.5707, -1.5707, 0.0])
    assert _ratio(arm, qs) < 1e-12
    for q3 in (-1.0, 1.0):
        qg = qs.copy()
        qg[ELBOW], qg[1] = q3, -1.0
        assert _ratio(arm, qg) > 1e-3
        assert checker.separation(qs, qg) == "" and checker.separation(qg, qs) == ""
    qg[WRIST] = 1.2  # the wrist's factor changes sign: every path crosses q₅ ≡ 0
    assert "wrist_2_joint ≡ 0 (mod π)" in checker.separation(qs, qg)


@pytest.mark.parametrize("robot", ["bundled", "panda"])
def test_redundant_arms_have_no_walls_and_no_det_proof(robot):
    """n > 6: no joint wall (singular sets of codimension ≥ 2) and no det J proof, on seeded random pairs."""
    import pnskit

    if robot == "panda":
        pytest.importorskip("example_robot_data")
        arm = pnskit.load_robot("panda")
    else:
        arm = pnskit.load_arm()
    checker = ValidityChecker(arm, collision=False)
    assert arm.nq > 6 and joint_walls(arm, checker.kernel.chain) == ()
    rng = np.random.default_rng(3)
    for _ in range(50):
        qs, qg = (rng.uniform(arm.lower, arm.upper) for _ in range(2))
        assert checker.separation(qs, qg) == ""


def test_no_proof_where_sigma_min_zero_is_allowed_or_everywhere(mbm_ur5):
    """``singular="none"`` forbids no singular set: nothing is separated; a frame on the upper arm (J of rank
    ≤ 2 everywhere, numpy's SVD) has no walls (every value of every joint is singular there)."""
    arm = mbm_ur5
    qs = np.array([0.3, -1.0, 1.0, -1.2, 1.0, 0.2])
    qg = qs.copy()
    qg[ELBOW] = qg[WRIST] = -1.0  # two factors change sign: det J does not
    assert _det(arm, qs) * _det(arm, qg) > 0
    assert "elbow_joint ≡ 0 (mod π)" in ValidityChecker(arm, collision=False).separation(qs, qg)
    assert ValidityChecker(arm, collision=False, singular="none").separation(qs, qg) == ""
    frame = "upper_arm_link"
    assert np.linalg.svd(arm.jacobian(qs, frame), compute_uv=False)[2] < 1e-12
    checker = ValidityChecker(arm, collision=False, frame=frame)
    assert joint_walls(arm, checker.kernel.chain) == () and checker.separation(qs, qg) == ""
