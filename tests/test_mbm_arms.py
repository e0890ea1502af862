"""The vendored MotionBenchMaker UR5 and Fetch sets (tools/mbm_convert.py) and planning from UR5's singular start.

Oracles: pnskit's MoveIt scene reader (:func:`pnskit.plan.load_scene`, Pinocchio quaternions) for
the converter's own pose composition; numpy's SVD of Pinocchio's Jacobian for singularity; coal at
clearance 0 on every control sample of a plan.
"""

from __future__ import annotations

import gzip
import importlib.util
import io
import json
import tarfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from pnskit import load_arm

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "benchmarks" / "data" / "mbm"
#: [rad] Fetch's spherized URDF bounds its roll joints by ±3.14159; the problems use ±π.
LIMIT_SLACK = 1e-5


def _converter():
    spec = importlib.util.spec_from_file_location("mbm_convert", ROOT / "tools" / "mbm_convert.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _problems(robot: str) -> dict:
    return json.load(gzip.open(DATA / f"mbm_{robot}.json.gz", "rt"))


@pytest.mark.parametrize("robot, nq", [("ur5", 6), ("fetch", 8)])
def test_vendored_set_schema(robot, nq):
    pytest.importorskip("ompl")
    from pnskit.plan import load_scene

    data = _problems(robot)
    arm = load_arm(DATA / f"{robot}_spherized.urdf")
    assert arm.nq == nq and data["robot"] == robot
    problems = data["problems"]
    assert len(problems) == 700
    assert len({p["scene"] for p in problems}) == 7
    assert sorted({p["index"] for p in problems}) == list(range(1, 101))
    for p in problems:
        assert p["joint_names"] == list(arm.joint_names)
        for key in ("q_start", "q_goal"):
            q = np.asarray(p[key], dtype=float)
            assert q.shape == (nq,) and np.isfinite(q).all()
            assert (q >= arm.lower - LIMIT_SLACK).all() and (q <= arm.upper + LIMIT_SLACK).all(), (p["scene"], key)
        obstacles = load_scene(p).obstacles  # every one through pnskit's Obstacle (validated)
        assert len(obstacles) == len(p["obstacles"]) > 0
        for o, raw in zip(obstacles, p["obstacles"]):
            assert o.kind == raw["type"] and o.name == raw["id"]
            np.testing.assert_allclose(o.placement.translation, raw["position"])
            if o.kind == "cylinder":  # MoveIt's [height, radius]; pnskit's (radius, length)
                assert o.size == (raw["dims"][1], raw["dims"][0])


def test_vendored_urdfs_are_spheres_without_visuals():
    for robot in ("ur5", "fetch"):
        text = (DATA / f"{robot}_spherized.urdf").read_text()
        assert "<visual" not in text and "<mesh" not in text
        assert (DATA / f"{robot}_spherized.srdf").exists()


def test_converter_composes_poses_as_moveit_does(tmp_path):
    """An object pose ∘ a primitive pose in a base_link-framed scene: the converter's placement equals
    the one pnskit's scene reader gives (Pinocchio's quaternions), and the request's joints are picked."""
    pytest.importorskip("ompl")
    from pnskit.plan import load_scene

    rng = np.random.default_rng(3)

    def quat():
        q = rng.normal(size=4)
        return (q / np.linalg.norm(q)).tolist()

    scene = {"world": {"collision_objects": [
        {"header": {"frame_id": "base_link"}, "id": "Can", "pose": {"position": rng.normal(size=3).tolist(),
                                                                   "orientation": quat()},
         "primitives": [{"type": "cylinder", "dimensions": [0.3, 0.05]}],
         "primitive_poses": [{"position": rng.normal(size=3).tolist(), "orientation": quat()}]},
        {"id": "Shelf", "primitives": [{"type": 1, "dimensions": [0.1, 0.2, 0.3]}, {"type": "sphere",
                                                                                    "dimensions": [0.04]}],
         "primitive_poses": [{"position": [1, 0, 0], "orientation": [0, 0, 0, 1]},
                             {"position": {"x": 0, "y": 1, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}]},
    ]}}
    req = {"goal_constraints": [{"joint_constraints": [{"joint_name": "b", "position": 0.5},
                                                       {"joint_name": "a", "position": -0.25}]}],
           "start_state": {"joint_state": {"name": ["wheel", "a", "b"], "position": [9.0, 0.1, 0.2]}}}
    archive = tmp_path / "problems.tar.bz2"
    with tarfile.open(archive, "w:bz2") as tar:
        for name, doc in (("scene0001.yaml", scene), ("request0001.yaml", req)):
            raw = yaml.safe_dump(doc).encode()
            info = tarfile.TarInfo(f"problems/box_test/{name}")
            info.size = len(raw)
            tar.addfile(info, io.BytesIO(raw))
    conv = _converter()
    (p,) = conv.convert("test", archive, root_link="base_link")["problems"]
    assert (p["scene"], p["index"], p["joint_names"], p["q_start"], p["q_goal"]) == (
        "box_test", 1, ["b", "a"], [0.2, 0.1], [0.5, -0.25])
    assert [o["id"] for o in p["obstacles"]] == ["Can", "Shelf/0", "Shelf/1"]
    ref = load_scene(scene, frames={"base_link": pin.SE3.Identity()}).obstacles
    assert len(ref) == 3
    for o, r in zip(p["obstacles"], ref):
        x, y, z, w = o["quat_xyzw"]
        assert w >= 0
        np.testing.assert_allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(), r.placement.rotation, atol=1e-12)
        np.testing.assert_allclose(o["position"], r.placement.translation, atol=1e-12)
    with pytest.raises(conv.ConvertError, match="frame 'tool0'"):
        conv.obstacles({"world": {"collision_objects": [{"id": "x", "header": {"frame_id": "tool0"}}]}},
                       {"", "world"}, "s")
    with pytest.raises(conv.ConvertError, match="meshes"):
        conv.obstacles({"world": {"collision_objects": [{"id": "x", "meshes": [{}]}]}}, {""}, "s")


def test_default_end_frame_is_on_the_last_joint():
    """Fetch's spherized URDF lists a torso collision link last; the default end frame is on the chain's
    tip, so σ_min/σ_max at the set's standard start is the SVD's of the gripper's 6×8 Jacobian (> 0)."""
    arm = load_arm(DATA / "fetch_spherized.urdf")
    assert arm.model.frames[arm.frame_id(arm.end_frame)].parentJoint == arm.model.njoints - 1
    assert arm.model.frames[-1].name == "torso_lift_link_collision_2"  # what the default used to take
    q = np.array(_problems("fetch")["problems"][0]["q_start"])
    s = np.linalg.svd(arm.jacobian(q), compute_uv=False)
    assert s.shape == (6,) and s[-1] / s[0] > 0.05
    s_torso = np.linalg.svd(arm.jacobian(q, "torso_lift_link_collision_2"), compute_uv=False)
    assert s_torso[1] < 1e-12  # a frame on the prismatic torso: rank 1


def test_ur5_standard_start_is_singular_and_plans_through_the_escape():
    pytest.importorskip("ompl")
    from pnskit.collision import CollisionModel
    from pnskit.plan import MotionOptions, PlanStatus, ValidityChecker, load_scene, plan_motion

    problems = _problems("ur5")["problems"]
    arm = load_arm(DATA / "ur5_spherized.urdf")
    starts = [tuple(p["q_start"]) for p in problems]
    standard = max(set(starts), key=starts.count)
    assert starts.count(standard) >= 600
    qs = np.array(standard)
    assert qs[2] == 0.0  # elbow straight
    s = np.linalg.svd(arm.jacobian(qs), compute_uv=False)
    assert s[-1] / s[0] < 1e-12
    p = next(p for p in problems if p["scene"] == "bookshelf_small_ur5" and p["index"] == 3)
    assert tuple(p["q_start"]) == standard
    # base_link_0 and upper_arm_link_4 stay 2.49 mm apart in every configuration (benchmarks/bench_mbm_arms.py)
    cm = CollisionModel(arm, load_scene(p).obstacles, allowed_pairs=[("base_link_0", "upper_arm_link_4")])
    checker = ValidityChecker(arm, collision=cm, clearance=0.005)
    traj = plan_motion(arm, qs, p["q_goal"], options=MotionOptions(time_limit=5.0, seed=0), validity=checker)
    assert traj.status == PlanStatus.PLANNED, traj.message
    esc = traj.info["start_escape"]
    assert 0 < esc["length"] <= 0.3 and esc["ratio"][0] < 1e-12 <= 5e-3 <= esc["ratio"][1]
    np.testing.assert_allclose(traj.q[0], qs, atol=1e-12)
    np.testing.assert_allclose(traj.q[-1], p["q_goal"], atol=1e-9)
    assert not any(cm.in_collision(q, 0.0) for q in traj.q[::5])
    # σ ratio by numpy's SVD: rises along the escape, ≥ the floor after it
    ratio = np.array([(lambda v: v[-1] / v[0])(np.linalg.svd(arm.jacobian(q), compute_uv=False)) for q in traj.q[::5]])
    k = int(np.argmax(ratio >= 5e-3))
    assert k > 0 and (ratio[k:] >= 5e-3 * (1 - 1e-9)).all()


def test_an_escaped_start_is_not_reported_separated_while_an_escape_into_the_goals_region_exists():
    """UR5's upright start lies on its elbow and shoulder families at once; the goal of bookshelf_tall #72
    lies in the region where both signs are negative, which no direction of the first escapes reaches (all
    their pairs with the goal separated: "separated by the singular map" was reported, a proof of nothing
    for an end on the map). An escape along e₂ − e₃ does reach it (the ratio rising, σ by numpy's SVD), and
    the plan goes through it: every control sample free by coal, the ratio ≥ the floor after the escape."""
    pytest.importorskip("ompl")
    from pnskit.collision import CollisionModel
    from pnskit.plan import MotionOptions, PlanStatus, ValidityChecker, load_scene, plan_motion

    p = next(p for p in _problems("ur5")["problems"] if p["scene"] == "bookshelf_tall_ur5" and p["index"] == 72)
    arm = load_arm(DATA / "ur5_spherized.urdf")
    cm = CollisionModel(arm, load_scene(p).obstacles, allowed_pairs=[("base_link_0", "upper_arm_link_4")])
    checker = ValidityChecker(arm, collision=cm, clearance=0.005)
    qs, qg = np.array(p["q_start"]), np.array(p["q_goal"])

    def ratio(q):
        s = np.linalg.svd(arm.jacobian(q), compute_uv=False)
        return s[-1] / s[0]

    def signs(q):  # UR5: det J = c · sin q₃ · sin q₅ · shoulder factor
        d = np.linalg.det(arm.jacobian(q))
        return np.sign(np.sin(q[2])), np.sign(np.sin(q[4])), np.sign(d * np.sin(q[2]) * np.sin(q[4]))

    d = np.array([0.0, 1.0, -1.0, 0.0, 0.0, 0.0]) / np.sqrt(2.0)
    line = qs + np.arange(0.0, 0.3, 1e-3)[:, None] * d
    r = np.array([ratio(q) for q in line])
    k = int(np.argmax(r >= 7.5e-3))
    assert k > 0 and (np.diff(r[:k + 1]) >= 0).all() and signs(line[k]) == signs(qg)
    traj = plan_motion(arm, qs, qg, options=MotionOptions(time_limit=5.0, seed=0), validity=checker)
    assert traj.status == PlanStatus.PLANNED, traj.message
    assert np.array_equal(traj.q[0], qs) and np.array_equal(traj.q[-1], qg)
    assert not any(cm.in_collision(q, 0.0) for q in traj.q[::5])
    rq = np.array([ratio(q) for q in traj.q[::5]])
    j = int(np.argmax(rq >= 5e-3))
    assert j > 0 and (rq[j:] >= 5e-3 * (1 - 1e-9)).all()
