"""The MuJoCo model of an arm against Pinocchio: kinematics, Jacobian, mass matrix, servo setup."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco", reason="pnskit.sim needs the optional extra pnskit[sim]")

from pnskit.errors import ModelError  # noqa: E402
from pnskit.sim import ServoGains, SimModel, mujoco_urdf, urdf_path  # noqa: E402

ROBOTS = ["rtr6", "ur5", "panda"]


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    arm = request.getfixturevalue(request.param)
    return arm, SimModel(arm)


def _symmetric_crba(arm, q):
    M = pin.crba(arm.model, arm.model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle


def test_joints_and_ranges_are_the_urdf_ones(robot):
    arm, sim = robot
    m = sim.model
    assert m.nq == m.nv == arm.nq and m.nu == 3 * arm.nq  # position, velocity and damping feed-forward actuators
    assert [m.joint(int(j)).name for j in sim.joint_ids] == list(arm.joint_names)
    assert np.allclose(m.jnt_range[sim.joint_ids], np.c_[arm.lower, arm.upper], atol=1e-12)
    assert np.allclose(sim.effort_limit, arm.model.effortLimit)
    assert m.ngeom == 0  # no geometry: no contacts
    assert np.allclose(m.opt.gravity, [0, 0, -9.81])


def test_forward_kinematics_and_jacobian_match_pinocchio(robot):
    arm, sim = robot
    data = sim.make_data()
    worst_p = worst_R = worst_J = 0.0
    for q in arm.random_configuration(7, n=25):
        sim.evaluate(q, data)
        M_mj, M_pin = sim.frame_placement(data), arm.placement(q)
        worst_p = max(worst_p, np.abs(M_mj.translation - M_pin.translation).max())
        worst_R = max(worst_R, np.abs(M_mj.rotation - M_pin.rotation).max())
        worst_J = max(worst_J, np.abs(sim.frame_jacobian(data) - arm.jacobian(q)).max())
    assert worst_p <= 1e-9 and worst_R <= 1e-9 and worst_J <= 1e-9, (worst_p, worst_R, worst_J)


def test_jacobian_is_the_derivative_of_mujoco_positions(robot):
    """Independent of Pinocchio: finite differences of MuJoCo's own end-frame position."""
    arm, sim = robot
    q = arm.random_configuration(3)
    data = sim.evaluate(q)
    J = sim.frame_jacobian(data)[:3]
    eps = 1e-6
    for i in range(arm.nq):
        dq = np.zeros(arm.nq)
        dq[i] = eps
        p_plus = sim.frame_placement(sim.evaluate(q + dq)).translation
        p_minus = sim.frame_placement(sim.evaluate(q - dq)).translation
        assert np.allclose((p_plus - p_minus) / (2 * eps), J[:, i], atol=1e-7)


def test_mass_matrix_matches_crba(robot):
    arm, sim = robot
    data = sim.make_data()
    worst = 0.0
    for q in arm.random_configuration(11, n=25):
        sim.evaluate(q, data)
        M_pin = _symmetric_crba(arm, q)
        worst = max(worst, np.linalg.norm(sim.mass_matrix(data) - M_pin) / np.linalg.norm(M_pin))
    assert worst <= 1e-6, worst


def test_gravity_torque_matches_pinocchio(robot):
    arm, sim = robot
    q = arm.random_configuration(5)
    data = sim.evaluate(q)
    g_pin = pin.computeGeneralizedGravity(arm.model, arm.model.createData(), q)
    assert np.allclose(data.qfrc_bias[sim.dof_adr], g_pin, atol=1e-9 * max(1.0, np.abs(g_pin).max()))
    assert np.allclose(data.qfrc_gravcomp[sim.dof_adr], g_pin, atol=1e-9 * max(1.0, np.abs(g_pin).max()))


def test_armature_adds_to_the_diagonal(arm):
    sim = SimModel(arm, armature=np.full(arm.nq, 0.25))
    q = arm.random_configuration(2)
    assert np.allclose(sim.mass_matrix(sim.evaluate(q)), _symmetric_crba(arm, q) + 0.25 * np.eye(arm.nq))


def test_servo_gains_from_bandwidth(arm):
    g = ServoGains.from_bandwidth(arm, bandwidth=5.0, damping_ratio=0.7)
    w = 2 * np.pi * 5.0
    m_bar = g.kp / w**2
    assert np.allclose(g.kv, 2 * 0.7 * m_bar * w)
    M0 = _symmetric_crba(arm, arm.neutral())
    assert (m_bar >= np.diag(M0) - 1e-12).all()  # the maximum includes the neutral pose
    v = ServoGains.from_bandwidth(arm, bandwidth=5.0, mode="velocity")
    assert (v.kp == 0).all() and np.allclose(v.kv, m_bar * w)
    text = g.describe(arm.joint_names)
    assert "TL" in text and "bandwidth 5 Hz" in text


def test_actuators_carry_the_stated_gains(arm):
    g = ServoGains(kp=np.arange(1.0, 9.0), kv=np.full(8, 0.5))
    sim = SimModel(arm, gains=g)
    m = sim.model
    assert np.allclose(m.actuator_gainprm[sim.position_actuators, 0], g.kp)
    assert np.allclose(m.actuator_biasprm[sim.position_actuators, 1], -g.kp)
    assert np.allclose(m.actuator_gainprm[sim.velocity_actuators, 0], g.kv)
    assert np.allclose(m.actuator_biasprm[sim.velocity_actuators, 2], -g.kv)
    assert np.allclose(m.jnt_actfrcrange[sim.joint_ids], np.c_[-sim.effort_limit, sim.effort_limit])
    assert m.jnt_actgravcomp[sim.joint_ids].all()


def test_urdf_text_for_mujoco(arm, tmp_path):
    text = mujoco_urdf(urdf_path(arm), arm.joint_names)
    assert "<visual" not in text and "<collision" not in text
    assert 'fusestatic="false"' in text and 'discardvisual="true"' in text
    # the Panda's fingers, which the arm locks, become fixed joints
    pytest.importorskip("example_robot_data")
    import pnskit

    panda = pnskit.load_robot("panda")
    text = mujoco_urdf(urdf_path(panda), panda.joint_names)
    assert 'name="panda_finger_joint1" type="fixed"' in text


def test_bad_input_is_named(arm, tmp_path):
    with pytest.raises(ValueError, match="timestep"):
        SimModel(arm, timestep=0.0)
    with pytest.raises(ValueError, match="effort_limit"):
        SimModel(arm, effort_limit=np.r_[np.ones(7), 0.0])
    with pytest.raises(ValueError, match="damping"):
        SimModel(arm, damping=np.full(8, -1.0))
    with pytest.raises(ValueError, match="kp"):
        ServoGains(kp=np.full(8, np.nan), kv=np.ones(8))
    with pytest.raises(ValueError, match="mode"):
        ServoGains(kp=np.ones(8), kv=np.ones(8), mode="torque")
    with pytest.raises(ValueError, match="gains"):
        SimModel(arm, gains=ServoGains(kp=np.ones(3), kv=np.ones(3)))
    with pytest.raises(ValueError, match="bandwidth"):
        ServoGains.from_bandwidth(arm, bandwidth=-1.0)
    with pytest.raises(FileNotFoundError):
        SimModel(arm, urdf=tmp_path / "missing.urdf")
    bare = type(arm).from_model(arm.model)
    with pytest.raises(ValueError, match="urdf="):
        SimModel(bare)
    # a URDF that is not the arm's: its joints are missing
    other = tmp_path / "other.urdf"
    other.write_text('<robot name="x"><link name="a"/><link name="b"/>'
                     '<joint name="J" type="revolute"><parent link="a"/><child link="b"/>'
                     '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
    with pytest.raises(ModelError, match="not movable joints"):
        SimModel(arm, urdf=other)


def test_a_bad_urdf_gets_the_same_words_as_load_arm(tmp_path):
    """The MuJoCo model reads the URDF through the same checks as load_arm (one reader, one message)."""
    import pnskit
    from pnskit.errors import URDFError, URDFNotFoundError

    for text in ("<robot name='r'><link name='a'></robot>", "<sdf version='1.6'/>"):
        bad = tmp_path / "bad.urdf"
        bad.write_text(text)
        with pytest.raises(URDFError) as sim_error:
            mujoco_urdf(bad, ())
        with pytest.raises(URDFError) as arm_error:
            pnskit.load_arm(bad)
        assert str(sim_error.value) == str(arm_error.value) and str(bad) in str(sim_error.value)
    with pytest.raises(URDFNotFoundError, match="URDF file not found"):
        mujoco_urdf(tmp_path / "missing.urdf", ())
