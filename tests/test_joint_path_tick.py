"""A joint-path reference's control tick as one compiled call (:meth:`JointPath.sample`).

The fused tick must give the twist, E's desired position and the joint path to track exactly as
:meth:`JointPath.command_at` and :meth:`JointPath.joint_preference` do (bit for bit: the seeded
logs do not change; with the state's kinematics in the same call, those too), those must agree
with Pinocchio's kinematics, and the Planner must make one compiled call per tick for the
reference and E's kinematics — and none where a subclass overrides the two methods.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest

import pnskit
import pnskit.control.reference as reference_module
import pnskit.pns.solver as solver_module
from pnskit.control import JointPath, Planner
from pnskit.state import ArmState


@functools.cache
def _arm(name):
    return pnskit.load_arm() if name == "rtr6" else pnskit.load_robot(name)


def _u(t, T):
    """The quintic u(τ) = 10x³ − 15x⁴ + 6x⁵, x = τ/T clamped to [0, 1]."""
    x = min(max(t / T, 0.0), 1.0)
    return 10 * x**3 - 15 * x**4 + 6 * x**5


def _cases(arm, ref, rng, n):
    """Seeded (t, q): before, along and past the path, q off the path by ~1e-2 rad."""
    ts = np.concatenate([[0.0, ref.duration, 1.3 * ref.duration, -0.1], rng.uniform(0.0, ref.duration, n)])
    for t in ts:
        q = ref.joint_position(float(t)) + rng.normal(0.0, 1e-2, arm.nq)
        yield float(t), np.clip(q, arm.lower, arm.upper)


@pytest.mark.parametrize("name", ["rtr6", "panda"])
@pytest.mark.parametrize("gain", [0.0, 50.0])
def test_sample_is_command_at_and_joint_preference_bit_for_bit_and_pinocchio_to_rounding(name, gain):
    arm = _arm(name)
    rng = np.random.default_rng(21)
    q0 = rng.uniform(arm.lower + 0.3, arm.upper - 0.3)
    ref = JointPath(duration=1.7, gain=gain, arm=arm, q_start=q0, q_end=q0 + rng.uniform(-0.25, 0.25, arm.nq))
    assert ref.fused
    fid = arm.frame_id(arm.end_frame)
    data = arm.model.createData()
    for t, q in _cases(arm, ref, rng, 24):
        st = ArmState(arm, q, fid)
        xdot, p_d, (v, c) = ref.sample(t, q, st.translation, st.rotation)
        x1, p1 = ref.command_at(t, st.translation, st.rotation)
        v1, c1 = ref.joint_preference(t, q)
        fresh = ArmState(arm, q, fid)  # its kinematics computed in the same compiled call
        x2, p2, (v2, c2) = ref.sample_state(t, fresh)
        for a, b in ((xdot, x1), (p_d, p1), (v, v1), (c, c1), (x2, x1), (p2, p1), (v2, v1), (c2, c1),
                     (fresh.jacobian, st.jacobian), (fresh.translation, st.translation), (fresh.rotation, st.rotation)):
            assert a.tobytes() == b.tobytes()
        # independent: Pinocchio's J and placements at q(t), the quintic's rate by central differences
        qt = ref.joint_position(t)
        h = 1e-6
        u_dot = (_u(t + h, ref.duration) - _u(t - h, ref.duration)) / (2 * h)
        J = pin.computeFrameJacobian(arm.model, data, qt, fid, pin.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacements(arm.model, data)
        Md = data.oMf[fid].copy()
        pin.framesForwardKinematics(arm.model, data, q)
        M = data.oMf[fid]
        expect = J @ (u_dot * ref._delta) + gain * np.concatenate(
            [Md.translation - M.translation, pin.log3(Md.rotation @ M.rotation.T)])
        np.testing.assert_allclose(xdot, expect, atol=1e-7)
        np.testing.assert_allclose(p_d, Md.translation, atol=1e-12)
        np.testing.assert_allclose(v, u_dot * ref._delta, atol=1e-7)
        np.testing.assert_allclose(c, gain * (qt - q), atol=1e-12)


def _counting(monkeypatch, owner, name, counts):
    f = getattr(owner, name)

    def counted(*a, **k):
        counts[name] = counts.get(name, 0) + 1
        return f(*a, **k)

    monkeypatch.setattr(owner, name, counted)


def test_the_planner_makes_one_compiled_call_per_tick_for_a_joint_path(arm, monkeypatch):
    q0 = arm.neutral() + 0.3
    ref = JointPath(duration=0.2, gain=10.0, arm=arm, q_start=q0, q_end=q0 + 0.05)
    counts: dict[str, int] = {}
    _counting(monkeypatch, reference_module, "joint_path_state_sample_into", counts)
    _counting(monkeypatch, solver_module, "joint_path_tick_into", counts)
    for name in ("command_at", "joint_preference"):
        _counting(monkeypatch, JointPath, name, counts)
    log = Planner(arm, pnskit.PNS(arm, avoid_singularities=True), monitor=None).run(q0, ref)
    assert log.completed
    assert counts == {"joint_path_tick_into": len(log.t)}  # the path's sample and the step in one call
    counts.clear()
    log = Planner(arm, pnskit.PNS(arm), monitor=None).run(q0, ref)  # no one-call step: the sample's own call
    assert log.completed
    assert counts == {"joint_path_state_sample_into": len(log.t)}


def test_a_subclass_that_overrides_the_reference_is_called_not_fused(arm):
    calls = []

    class Offset(JointPath):
        def command_at(self, t, position, rotation):
            calls.append(t)
            xdot, p_d = super().command_at(t, position, rotation)
            return xdot + np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0]), p_d

    q0 = arm.neutral() + 0.3
    ref = Offset(duration=0.1, gain=10.0, arm=arm, q_start=q0, q_end=q0 + 0.05)
    assert not ref.fused
    st = ArmState(arm, q0, arm.frame_id(arm.end_frame))
    xdot, _, _ = ref.sample(0.05, q0, st.translation, st.rotation)
    assert xdot[2] == JointPath.command_at(ref, 0.05, st.translation, st.rotation)[0][2] + 0.01
    log = Planner(arm, pnskit.PNS(arm), monitor=None).run(q0, ref)
    assert len(calls) == 1 + len(log.t)


def test_the_preview_reader_is_preview_scale_bit_for_bit_and_an_override_is_read(arm):
    """The Planner reads the preview through :meth:`JointPath.preview_reader` (its table as floats):
    the same values as :meth:`JointPath.preview_scale` on and between the grid's points, before and
    past the path; a subclass's own ``preview_scale`` is what the reader and the Planner call."""
    rng = np.random.default_rng(5)
    q0 = arm.neutral() + 0.2
    ref = JointPath(duration=0.9, gain=10.0, arm=arm, q_start=q0, q_end=q0 + rng.uniform(-0.6, 0.6, arm.nq))
    v = np.where(np.isfinite(arm.velocity_limit) & (arm.velocity_limit > 0), arm.velocity_limit, np.inf)
    a = np.asarray(arm.acceleration_limit, dtype=float)
    read = ref.preview_reader(v, a)
    grid = np.linspace(0.0, ref.duration, ref.PREVIEW_SAMPLES + 1)
    ts = np.concatenate([grid, rng.uniform(0.0, ref.duration, 200), [-0.3, 1.5 * ref.duration]])
    values = [read(float(t)) for t in ts]
    assert [ref.preview_scale(float(t), v, a) for t in ts] == values
    assert min(values) < 1.0  # the limits bind somewhere on this path: the table is not all ones

    calls = []

    class Slow(JointPath):
        def preview_scale(self, t, velocity_limit, acceleration_limit):
            calls.append(t)
            return 0.5 * super().preview_scale(t, velocity_limit, acceleration_limit)

    slow = Slow(duration=0.1, gain=10.0, arm=arm, q_start=q0, q_end=q0 + 0.05)
    assert slow.preview_reader(v, a)(0.05) == 0.5 * JointPath.preview_scale(slow, 0.05, v, a)
    calls.clear()
    log = Planner(arm, pnskit.PNS(arm), monitor=None, max_delay=0.2).run(q0, slow)  # late: s ≈ 0.06
    assert len(calls) == 1 + len(log.t)  # the run's start, then every tick
    assert log.task_scale[1:].max() <= 0.5  # the first tick, at rest (ẋ = 0), reports s = 1
