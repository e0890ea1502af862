"""Arms at the edge of what pnskit loads: one joint, a zero axis, crossed limits.

Found by probing with hand-written URDFs: a one-joint arm's Jacobian came back as Pinocchio's 1-D
(6,) array (the compiled chain then raised IndexError, the log's (N, 1) columns a ValueError), and
a joint with lower > upper loaded and failed later inside numpy. Oracles: Pinocchio's own
Jacobian (one column), the envelope by finite differences of the logged commands.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pnskit
from pnskit import ModelError, URDFError
from pnskit.control import Planner

JOINT = ('<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
         '<origin xyz="{origin}"/><axis xyz="{axis}"/>'
         '<limit lower="{lower}" upper="{upper}" velocity="1" effort="1"/></joint>')


def _urdf(tmp_path, joints) -> str:
    links = "".join(f'<link name="l{i}"/>' for i in range(len(joints) + 1))
    body = "".join(JOINT.format(name=f"j{i}", parent=f"l{i}", child=f"l{i + 1}", origin=origin, axis=axis,
                                lower=lower, upper=upper)
                   for i, (origin, axis, lower, upper) in enumerate(joints))
    path = tmp_path / "arm.urdf"
    path.write_text(f'<robot name="probe">{links}{body}</robot>')
    return str(path)


def test_a_one_joint_arm_has_a_6_by_1_jacobian_and_runs_in_the_envelope(tmp_path):
    arm = pnskit.load_arm(_urdf(tmp_path, [("0 0 0", "0 0 1", -1, 1)]))
    q = np.array([0.3])
    J = arm.jacobian(q)
    assert J.shape == (6, 1)
    model = pin.buildModelFromUrdf(str(tmp_path / "arm.urdf"))
    data = model.createData()
    expected = np.asarray(pin.computeFrameJacobian(model, data, q, model.getFrameId(arm.end_frame),
                                                   pin.LOCAL_WORLD_ALIGNED)).reshape(6, 1)
    np.testing.assert_allclose(J, expected, atol=1e-15)
    Jk, _, _ = arm.frame_kinematics(q, arm.frame_id(arm.end_frame))  # the compiled chain
    np.testing.assert_allclose(Jk, expected, atol=1e-12)
    twist = np.array([0, 0, 0, 0, 0, 0.1])  # about the joint's own axis: in J's range
    log = Planner(arm, pnskit.PNS(arm), monitor=None).run(q, lambda t: twist, duration=0.2)
    assert log.q.shape == log.qdot.shape == log.singular_values.shape == (len(log.t), 1)
    v, a = arm.velocity_limit, arm.acceleration_limit
    assert np.all(np.abs(log.qdot) <= v * (1 + 1e-12))
    assert np.all(np.abs(np.diff(np.vstack([[0.0], log.qdot]), axis=0)) * 1e3 <= a * (1 + 1e-9) + 1e-9)
    assert log.qdot[-1, 0] == pytest.approx(0.1, abs=1e-6)  # at the commanded speed once accelerated


def test_crossed_limits_and_a_zero_axis_are_refused_naming_the_joint(tmp_path):
    with pytest.raises(ModelError, match=r"lower > upper: j0 \[1, -1\]"):
        pnskit.load_arm(_urdf(tmp_path, [("0 0 0", "0 0 1", 1, -1), ("0.3 0 0", "0 1 0", -1, 1)]))
    with pytest.raises(URDFError, match="'j0' has a zero axis"):  # at load (it was at the first compiled chain)
        pnskit.load_arm(_urdf(tmp_path, [("0 0 0", "0 0 0", -1, 1), ("0.3 0 0", "0 1 0", -1, 1)]))
