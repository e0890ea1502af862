"""A joint whose URDF states no speed (velocity="0") has no speed limit in the envelope (README, *The
envelope*); the previews and the log's summary read it the same way.

Found by probing: with the bundled arm's TR given velocity="0", a JointPath that turns TR never
started (the reference's preview took the speed 0 as a limit: s = 0 throughout, the run LATE), and
every logged sample counted as an envelope violation (|q̇|/0). Oracle: the finite differences of the
logged commands against the limits that are stated.
"""

from __future__ import annotations

import shutil

import numpy as np

import pnskit
from pnskit.arm import default_urdf_path, enforced_limit
from pnskit.control import Planner, StraightLine
from pnskit.control.outcome import RunOutcome
from pnskit.control.preview import PreviewOptions
from pnskit.control.reference import JointPath

Q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])


def _arm_without_turret_speed(tmp_path):
    src = default_urdf_path()
    text = src.read_text()
    assert text.count('velocity="1"') == 1  # TR's
    (tmp_path / "rtr6.urdf").write_text(text.replace('velocity="1"', 'velocity="0"'))
    shutil.copy(src.with_suffix(".srdf"), tmp_path / "rtr6.srdf")
    return pnskit.load_arm(tmp_path / "rtr6.urdf", acceleration_limit=[2, .5, 4, 4, 4, 4, 8, 8])


def _inside_stated_limits(arm, log):
    v, a = enforced_limit(arm.velocity_limit), enforced_limit(arm.acceleration_limit)
    assert np.isinf(v[0]) and np.isfinite(v[1:]).all()
    assert np.all(np.abs(log.qdot) <= v * (1 + 1e-12))
    qdd = np.diff(np.vstack([np.zeros(arm.nq), log.qdot]), axis=0) * log.rate
    assert np.all(np.abs(qdd) <= a * (1 + 1e-9) + 1e-9)
    s = log.summary(arm)
    assert s["envelope_violations"] == 0 and np.isfinite(s["max_qdot_over_limit"])


def test_a_joint_path_through_a_joint_without_a_speed_limit_is_followed(tmp_path):
    arm = _arm_without_turret_speed(tmp_path)
    q1 = Q0 + np.array([0.5, 0.05, 0.2, -0.2, 0.2, 0.1, 0.1, 0.1])
    log = Planner(arm, pnskit.PNS(arm), monitor=None).run(Q0, JointPath(arm=arm, q_start=Q0, q_end=q1, duration=1.5,
                                                                        gain=50.0))
    assert log.outcome is RunOutcome.COMPLETED
    assert np.abs(log.q[-1] - q1).max() < 1e-3  # TR turned its 0.5 rad
    assert np.nanmax(log.tracking_error) < 1e-4
    _inside_stated_limits(arm, log)


def test_the_cartesian_preview_reads_an_unstated_speed_as_no_limit(tmp_path):
    arm = _arm_without_turret_speed(tmp_path)
    line = StraightLine(start=arm.placement(Q0), end=arm.placement(Q0).translation + [0.1, 0.1, 0.0], duration=1.5,
                        gain=50.0)
    log = Planner(arm, pnskit.PNS(arm), monitor=None, preview=PreviewOptions()).run(Q0, line)
    assert log.outcome is RunOutcome.COMPLETED
    _inside_stated_limits(arm, log)


def test_paced_duration_reads_an_unstated_speed_as_no_limit(tmp_path):
    """``paced_duration`` (the timing of the seeded tasks) divided by the speed 0: an infinite duration
    and a RuntimeWarning for any path that turns the joint (found on example-robot-data's Bravo 7,
    three ``continuous`` joints without a velocity). Oracle: the quintic's peaks against the stated
    limits only, and the same duration as with TR given a speed far above what the path needs."""
    import warnings

    from pnskit.control.tasks import paced_duration

    arm = _arm_without_turret_speed(tmp_path)
    q1 = Q0 + np.array([2.0, 0.05, 0.2, -0.2, 0.2, 0.1, 0.1, 0.1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        T = paced_duration(arm, Q0, q1)
    v, a = enforced_limit(arm.velocity_limit), enforced_limit(arm.acceleration_limit)
    travel = np.abs(q1 - Q0)
    assert np.isfinite(T) and T >= 1.0
    assert np.all(1.875 * travel / T <= 0.8 * v) and np.all(5.774 * travel / T**2 <= 0.8 * a)
    fast = pnskit.load_arm(tmp_path / "rtr6.urdf", acceleration_limit=[2, .5, 4, 4, 4, 4, 8, 8])
    fast.velocity_limit = fast.velocity_limit.copy()
    fast.velocity_limit[0] = 1e6
    assert paced_duration(fast, Q0, q1) == T


def test_a_joint_without_any_limit_but_its_range_gets_a_finite_command(tmp_path):
    """TR without a speed and an acceleration limit is bounded by room/dt alone: for a tiny dt, or a q
    far outside its range, beyond 10¹⁵⁰ rad/s — and the step QP, which scales its weights by ‖box‖²,
    returned q̇ = NaN (found on example-robot-data's Bravo 7). The box is clamped at
    ``kernel.envelope.BOX_CAP``; oracle: the stated limits and the range, from the command itself."""
    src = default_urdf_path()
    (tmp_path / "rtr6.urdf").write_text(src.read_text().replace('velocity="1"', 'velocity="0"'))
    shutil.copy(src.with_suffix(".srdf"), tmp_path / "rtr6.srdf")
    arm = pnskit.load_arm(tmp_path / "rtr6.urdf")  # default accelerations: 2/s × speed, none for TR
    assert arm.velocity_limit[0] == 0.0 and np.isinf(arm.acceleration_limit[0])
    x = np.array([0.02, 0.0, 0.01, 0.0, 0.0, 0.1])
    far = Q0.copy()
    far[0] = 1e200  # TR far beyond +170°: only motion back inside is admitted
    v, a = enforced_limit(arm.velocity_limit), enforced_limit(arm.acceleration_limit)
    for solver in (pnskit.PNS(arm), pnskit.PNS(arm, avoid_singularities=True)):
        for q, dt in ((Q0, 1e-300), (Q0, 1e-200), (far, 1e-3)):
            r = solver.step(q, x, qdot_prev=np.zeros(8), dt=dt)
            assert np.isfinite(r.qdot).all(), (dt, r.qdot)
            assert np.all(np.abs(r.qdot) <= v) and np.all(np.abs(r.qdot) <= a * dt * (1 + 1e-12))
            q_next = q + dt * r.qdot
            inside = (q >= arm.lower) & (q <= arm.upper)
            assert np.all((q_next >= arm.lower - 1e-12) & (q_next <= arm.upper + 1e-12) | ~inside)
            assert r.qdot[0] <= 0.0 if q[0] > arm.upper[0] else True  # back inside, not further out
