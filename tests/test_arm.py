"""The bundled arm against robot-spec.md, yourdfpy, and finite differences."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import pnskit
from pnskit.arm import RTR6_JOINTS

ROOT = Path(__file__).resolve().parents[1]
DEG = math.pi / 180



def random_q(arm, n, seed):
    return arm.random_configuration(np.random.default_rng(seed), n)


# ------------------------------------------------------------------ the URDF
def test_urdf_is_the_generated_one(tmp_path):
    """robot/rtr6.urdf is exactly what tools/make_urdf.py writes (no hand edits drift)."""
    out = tmp_path / "rtr6.urdf"
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_urdf.py"), str(out)], check=True, capture_output=True)
    assert out.read_text() == (ROOT / "robot" / "rtr6.urdf").read_text()


def test_default_path_is_bundled_robot():
    assert pnskit.default_urdf_path().read_text() == (ROOT / "robot" / "rtr6.urdf").read_text()


def test_spec_joints_limits_and_speeds(arm):
    assert arm.joint_names == RTR6_JOINTS
    assert arm.nq == 8
    assert arm.joint_types == ("revolute", "prismatic") + ("revolute",) * 6
    lim = np.array([170, 0, 170, 170, 150, 170, 120, 170]) * DEG
    lim[1] = 0.6
    np.testing.assert_allclose(arm.upper, lim, atol=1e-10)
    low = -lim
    low[1] = 0.0
    np.testing.assert_allclose(arm.lower, low, atol=1e-10)
    np.testing.assert_allclose(arm.velocity_limit, [1.0, 0.25, 1.5, 1.5, 1.5, 1.5, 2.0, 2.0])


def test_spec_zero_pose_points(arm):
    h0, d3, d4, d5, d8 = 0.80, 0.30, 0.40, 0.25, 0.12
    q = np.zeros(8)
    expected = {
        "O": (0, 0, h0),
        "A": (d3, 0, h0),
        "B": (d3, 0, h0 + d4),
        "C": (d3, 0, h0 + d4 + d5),
        "E": (d3, 0, h0 + d4 + d5 + d8),
    }
    for frame, p in expected.items():
        np.testing.assert_allclose(arm.position(q, frame), p, atol=1e-12)
    # TL lifts O
    q[1] = 0.35
    np.testing.assert_allclose(arm.position(q, "O"), (0, 0, h0 + 0.35), atol=1e-12)


def test_spec_axes_at_zero_pose(arm):
    """Axis directions and points on them (robot-spec.md), from the Jacobian columns of E."""
    q = np.zeros(8)
    J = arm.jacobian(q, "E")
    e = arm.position(q, "E")
    axes = {"TR": (0, 0, 1), "SH": (1, 0, 0), "UA": (0, 0, 1), "EL": (-1, 0, 0), "LA": (0, 0, 1),
            "WT": (1, 0, 0), "WP": (0, 0, 1)}
    through = {"TR": "O", "SH": "O", "UA": "A", "EL": "B", "LA": "B", "WT": "C", "WP": "C"}
    for name, axis in axes.items():
        i = arm.joint_index(name)
        np.testing.assert_allclose(J[3:, i], axis, atol=1e-12, err_msg=name)
        # linear velocity of E for a revolute joint: axis × (E − point on axis)
        p = arm.position(q, through[name])
        np.testing.assert_allclose(J[:3, i], np.cross(axis, e - p), atol=1e-12, err_msg=name)
    np.testing.assert_allclose(J[:, 1], [0, 0, 1, 0, 0, 0], atol=1e-12)  # TL: +z prismatic


def test_pinocchio_and_yourdfpy_agree(arm):
    robot = yourdfpy.URDF.load(str(pnskit.default_urdf_path()), load_meshes=False, build_scene_graph=True)
    names = tuple(robot.actuated_joint_names)
    assert names == arm.joint_names
    for i, name in enumerate(names):
        j = robot.joint_map[name]
        assert j.type == arm.joint_types[i]
        assert j.limit.lower == pytest.approx(arm.lower[i], abs=1e-12)
        assert j.limit.upper == pytest.approx(arm.upper[i], abs=1e-12)
        assert j.limit.velocity == pytest.approx(arm.velocity_limit[i], abs=1e-12)
    for q in random_q(arm, 50, 1):
        robot.update_cfg(q)
        for frame in "OABCE":
            T = robot.get_transform(frame, robot.base_link)
            np.testing.assert_allclose(T[:3, 3], arm.position(q, frame), atol=1e-10, err_msg=frame)


# -------------------------------------------------------------- kinematics
@pytest.mark.parametrize("frame", ["C", "E"])
def test_jacobian_matches_central_differences(arm, frame):
    h = 1e-6
    fid = arm.frame_id(frame)
    worst = 0.0
    for q in random_q(arm, 120, 2):
        J = arm.jacobian(q, frame)
        Jfd = np.empty_like(J)
        for i in range(arm.nq):
            dq = np.zeros(arm.nq)
            dq[i] = h
            Mp, Mm = arm.placement(q + dq, frame), arm.placement(q - dq, frame)
            Jfd[:3, i] = (Mp.translation - Mm.translation) / (2 * h)
            # world-frame angular velocity: log of the relative rotation R(q+h) R(q−h)ᵀ
            Jfd[3:, i] = pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * h)
        worst = max(worst, np.abs(J - Jfd).max())
    assert fid >= 0
    assert worst <= 1e-6


def test_jacobian_E_from_C(arm):
    """J_E = [[I, −[E−C]×], [0, I]] J_C (spherical wrist, robot-spec.md)."""
    for q in random_q(arm, 100, 3):
        r = arm.position(q, "E") - arm.position(q, "C")
        T = np.eye(6)
        T[:3, 3:] = -pin.skew(r)
        np.testing.assert_allclose(arm.jacobian(q, "E"), T @ arm.jacobian(q, "C"), atol=1e-12)
        # and hence the same rank structure
        sE, sC = arm.singular_values(q, "E"), arm.singular_values(q, "C")
        assert (sE[-1] / sE[0] > 1e-9) == (sC[-1] / sC[0] > 1e-9)


def test_tr_tl_wp_change_no_singular_value(arm):
    rng = np.random.default_rng(4)
    for q in random_q(arm, 100, 4):
        s = arm.singular_values(q)
        for name in ("TR", "TL", "WP"):
            q2 = q.copy()
            i = arm.joint_index(name)
            q2[i] = rng.uniform(arm.lower[i], arm.upper[i])
            np.testing.assert_allclose(arm.singular_values(q2), s, atol=1e-12, err_msg=name)


def test_manipulability_is_sqrt_det_JJt(arm):
    for q in random_q(arm, 50, 5):
        J = arm.jacobian(q)
        assert arm.manipulability(q) == pytest.approx(math.sqrt(np.linalg.det(J @ J.T)), rel=1e-9)


def test_decomposition_blocks_by_name(arm):
    q = random_q(arm, 1, 6)[0]
    D = arm.decomposition(q)
    Jc = arm.jacobian(q, "C")
    np.testing.assert_array_equal(D["d0…d4"], Jc[:3, :5])
    np.testing.assert_array_equal(D["t5…t7"], Jc[3:, 5:])
    assert D.positioning_joints == ("TR", "TL", "SH", "UA", "EL")
    assert D.wrist_joints == ("LA", "WT", "WP")
    np.testing.assert_allclose(Jc[:3, 5:], 0, atol=1e-12)  # wrist joints do not move C
    with pytest.raises(KeyError, match="unknown block"):
        D["d9"]


# --------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "q, match",
    [
        (np.zeros(7), r"shape \(8,\)"),
        (np.zeros((2, 8)), r"shape \(8,\)"),
        (np.r_[np.nan, np.zeros(7)], r"non-finite.*TR=nan"),
        (np.r_[np.zeros(4), np.inf, np.zeros(3)], r"non-finite.*EL=inf"),
        ("abc", r"numeric"),
    ],
)
def test_bad_configuration(arm, q, match):
    for call in (arm.jacobian, arm.position, arm.singular_values, arm.manipulability, arm.decomposition):
        with pytest.raises(ValueError, match=match):
            call(q)


def test_unknown_frame_lists_valid(arm):
    with pytest.raises(pnskit.UnknownFrameError, match=r"unknown frame 'F'.*valid frames:.*\bE\b"):
        arm.jacobian(np.zeros(8), "F")
    with pytest.raises(ValueError):
        arm.position(np.zeros(8), "nope")


def test_missing_and_malformed_urdf(tmp_path):
    with pytest.raises(FileNotFoundError, match="no_such.urdf"):
        pnskit.load_arm(tmp_path / "no_such.urdf")
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot name='x'><link name='a'><joint></robot")
    with pytest.raises(pnskit.URDFError, match="broken.urdf"):
        pnskit.load_arm(bad)
    empty = tmp_path / "empty.urdf"
    empty.write_text("")
    with pytest.raises(pnskit.URDFError, match="empty.urdf"):
        pnskit.load_arm(empty)


def test_non_serial_model_rejected(tmp_path):
    tree = tmp_path / "tree.urdf"
    tree.write_text(
        """<robot name="tree"><link name="base"/><link name="l1"/><link name="l2"/>
        <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
        <joint name="j2" type="revolute"><parent link="base"/><child link="l2"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" velocity="1" effort="1"/></joint></robot>"""
    )
    with pytest.raises(pnskit.ModelError, match="not a serial chain"):
        pnskit.load_arm(tree)
    arm = pnskit.load_arm(tree, locked_joints=["j2"])
    assert arm.joint_names == ("j1",)
    with pytest.raises(ValueError, match="unknown joint 'j9'"):
        pnskit.load_arm(tree, locked_joints=["j9"])


def test_other_urdf_any_frame():
    """A URDF from example-robot-data loads and every frame can be asked for."""
    erd = pytest.importorskip("example_robot_data")
    path = Path(erd.getModelPath("ur_description/urdf/ur5_robot.urdf")) / "ur_description/urdf/ur5_robot.urdf"
    arm = pnskit.load_arm(path)
    assert arm.nq == 6
    q = arm.random_configuration(0)
    for frame in ("tool0", "wrist_3_link", arm.end_frame):
        assert arm.jacobian(q, frame).shape == (6, 6)


CONTINUOUS_URDF = """<robot name="wheel_arm"><link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
<joint name="j1" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
<origin xyz="0 0 0.3"/><limit velocity="2.0" effort="5"/></joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/>
<origin xyz="0.1 0 0.2"/><limit lower="-2" upper="2" velocity="1.5" effort="5"/></joint>
<joint name="j3" type="continuous"><parent link="l2"/><child link="tip"/><axis xyz="1 0 0"/>
<origin xyz="0.25 0.05 0"/></joint></robot>"""


def test_continuous_joints_load_as_revolute_on_a_full_turn(tmp_path):
    """A continuous joint (Pinocchio: (cos θ, sin θ), nq = 2) is an angle on ±continuous_range; the
    placement of every link equals Pinocchio's on the unmodified model at (cos θ, sin θ)."""
    path = tmp_path / "wheel_arm.urdf"
    path.write_text(CONTINUOUS_URDF)
    arm = pnskit.load_arm(path)
    assert arm.nq == 3 and arm.joint_types == ("revolute",) * 3
    np.testing.assert_allclose(arm.lower, [-2 * math.pi, -2, -2 * math.pi])
    np.testing.assert_allclose(arm.upper, [2 * math.pi, 2, 2 * math.pi])
    np.testing.assert_allclose(arm.velocity_limit[:2], [2.0, 1.5])  # the URDF's speeds are kept
    assert np.isinf(arm.acceleration_limit[2])  # j3 states no speed: no limit derived from it
    original = pin.buildModelFromUrdf(str(path))
    assert original.nq == 5  # the oracle really is the unbounded (cos, sin) model
    data = original.createData()
    tip = original.getFrameId("tip")
    for q in np.random.default_rng(3).uniform(-6.0, 6.0, (20, 3)):
        q[1] = np.clip(q[1], -2.0, 2.0)
        q_rub = np.array([math.cos(q[0]), math.sin(q[0]), q[1], math.cos(q[2]), math.sin(q[2])])
        pin.framesForwardKinematics(original, data, q_rub)
        np.testing.assert_allclose(arm.placement(q, "tip").homogeneous, data.oMf[tip].homogeneous, atol=1e-12)
    narrow = pnskit.load_arm(path, continuous_range=math.pi)
    np.testing.assert_allclose(narrow.upper, [math.pi, 2, math.pi])
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(pnskit.InputError, match="continuous_range"):
            pnskit.load_arm(path, continuous_range=bad)
    with pytest.raises(pnskit.ModelError, match="continuous joint"):
        pnskit.Arm(original)


def test_kinova_with_continuous_joints_loads_and_runs_inside_the_envelope():
    """example-robot-data's Kinova (three continuous joints): loads, and a PNS run stays in its envelope."""
    erd = pytest.importorskip("example_robot_data")
    path = Path(erd.getModelPath("kinova_description/robots/kinova.urdf")) / "kinova_description/robots/kinova.urdf"
    arm = pnskit.load_arm(path)
    assert arm.nq == 6 and arm.joint_types == ("revolute",) * 6
    from pnskit.control import ConstantTwist, Planner

    q0 = 0.5 * (arm.lower + arm.upper)
    ref = ConstantTwist(duration=0.3, start=arm.placement(q0), twist_value=[0.05, 0, 0, 0, 0, 0.2])
    log = Planner(arm, pnskit.PNS(arm), rate=500.0, monitor=None).run(q0, ref)
    assert np.isfinite(log.q).all()
    assert np.all(np.abs(log.qdot) <= arm.velocity_limit * (1 + 1e-9))
    qdd = np.diff(np.vstack([np.zeros(arm.nq), log.qdot]), axis=0) * 500.0
    assert np.all(np.abs(qdd) <= arm.acceleration_limit * (1 + 1e-6))


def test_check_within_limits_is_the_one_start_check():
    """One check for every planner's start (Planner.run, plan_motion, plan_path): each joint outside its
    limits named with its value and range; rounding within the tolerance clipped back inside."""

    from pnskit.control import Planner
    from pnskit.errors import InputError
    from pnskit.plan import plan_motion

    arm = pnskit.load_arm()
    q = arm.neutral()
    q[0] = arm.upper[0] + 1e-12
    inside = arm.check_within_limits(q)
    assert inside[0] == arm.upper[0] and np.array_equal(inside[1:], q[1:])
    q[0], q[3] = arm.upper[0] + 0.1, arm.lower[3] - 0.2
    with pytest.raises(InputError) as info:
        arm.check_within_limits(q, "q_goal")
    msg = str(info.value)
    assert msg.startswith("q_goal is outside the joint limits: TR=") and "UA=" in msg and "SH" not in msg
    assert f"[{arm.lower[0]:.6g}, {arm.upper[0]:.6g}]" in msg
    words = "is outside the joint limits: TR="
    with pytest.raises(InputError, match="q0 " + words):
        Planner(arm, pnskit.PNS(arm)).check_start(q)
    with pytest.raises(InputError, match="q_start " + words):
        plan_motion(arm, q, arm.neutral())
