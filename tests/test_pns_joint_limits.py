"""Joint-limit handling: condition (8), the scaling of Fig. 12, and the Fig. 13 scenario."""

from __future__ import annotations

import numpy as np
import pytest

from pnskit import PNS, JointLimits, load_arm
from pnskit.pns import quadratic_scaling

ARM = load_arm()
TL = ARM.joint_index("TL")


def test_scaling_is_one_at_zone_start_zero_at_limit_with_flat_entry():
    x = np.linspace(0, 1, 101)
    s = quadratic_scaling(x)
    assert s[0] == 0.0 and s[-1] == 1.0
    assert np.all(np.diff(s) > 0)  # monotone in the distance to the limit
    h = 1e-6
    assert abs((quadratic_scaling(1.0) - quadratic_scaling(1 - h)) / h) < 1e-5  # zero slope at entry
    assert abs((quadratic_scaling(h) - quadratic_scaling(0.0)) / h - 2.0) < 1e-5
    assert quadratic_scaling(-0.5) == 0.0 and quadratic_scaling(1.5) == 1.0


def test_scaling_on_joint_matches_fig12_geometry():
    """Fig. 12: zone start q_l = 0.1 for a limit at 0 (here TL, lower limit 0 m)."""
    jl = JointLimits(ARM, zone=0.1, joints=["TL"])
    assert jl.zone_lower[0] == pytest.approx(ARM.lower[TL] + 0.1)
    q = ARM.neutral() + 0.0
    for val, expected in [(0.1, 1.0), (0.05, 0.75), (0.0, 0.0), (0.2, 1.0)]:
        q[TL] = val
        s_lo, _ = jl.scaling(q)
        assert s_lo[0] == pytest.approx(expected)


@pytest.mark.parametrize(
    "q_tl, v, active",
    [(0.05, -1.0, True), (0.05, +1.0, False), (0.3, -1.0, False), (0.55, +1.0, True), (0.55, -1.0, False),
     (0.05, 0.0, False)],
)
def test_condition_8_truth_table(q_tl, v, active):
    jl = JointLimits(ARM, zone=0.1, joints=["TL"])
    q = ARM.neutral() + 0.2
    q[TL] = q_tl
    qd = np.zeros(ARM.nq)
    qd[TL] = v
    rows = jl.rows(q, qd)
    assert (rows is not None) == active
    if active:
        lo, hi = jl.condition(q, qd)
        assert lo[0] or hi[0]
        assert rows.A.shape == (1, ARM.nq) and rows.A[0, TL] == 1.0 and rows.A.sum() == 1.0
        x = (q_tl - 0.0) / 0.1 if v < 0 else (0.6 - q_tl) / 0.1
        bound = rows.lower[0] if v < 0 else rows.upper[0]  # q̇ no faster toward the limit than s·q̇_unc
        assert bound == pytest.approx(x * (2 - x) * v)
        assert (rows.upper[0] if v < 0 else rows.lower[0]) == (np.inf if v < 0 else -np.inf)
        assert rows.level == "hard"
        assert rows.urgency[0] == pytest.approx(1 - x)
        assert rows.labels == (f"limit:TL:{'lower' if v < 0 else 'upper'}",)


def test_joint_limits_rejects_bad_zone():
    with pytest.raises(ValueError, match="zone"):
        JointLimits(ARM, zone=-1)
    with pytest.raises(ValueError, match="unknown joint"):
        JointLimits(ARM, joints=["XX"])


def test_more_joints_in_zone_than_budget_keeps_the_deepest():
    jl = JointLimits(ARM, zone=0.3)
    q = ARM.neutral() + 0.0
    q[:] = 0.2
    depth = {"TR": 0.25, "SH": 0.05, "UA": 0.15, "EL": 0.2}  # distance to the lower limit
    for j, d in depth.items():
        q[ARM.joint_index(j)] = ARM.lower[ARM.joint_index(j)] + d
    qd_unc = np.zeros(ARM.nq)
    for j in depth:
        qd_unc[ARM.joint_index(j)] = -0.5
    rows = jl.rows(q, qd_unc)
    assert len(rows) == 4
    solver = PNS(ARM, constraints=[jl])
    # find an ẋ whose unconstrained solution moves all four towards the limits
    rng = np.random.default_rng(0)
    for _ in range(2000):
        r = solver.step(q, rng.normal(size=6))
        lo, _ = jl.condition(q, r.qdot_unconstrained)
        if lo.sum() >= 3:
            break
    else:  # pragma: no cover
        pytest.skip("no such ẋ found")
    assert len(r.active_constraints) == 2
    moving = [j for j in jl.joint_names if lo[jl.joint_names.index(j)]]
    dist = {j: q[ARM.joint_index(j)] - ARM.lower[ARM.joint_index(j)] for j in moving}
    deepest = sorted(moving, key=dist.get)[:2]
    assert {lab.split(":")[1] for lab in r.active_constraints} == set(deepest)
    assert len(r.dropped_constraints) == len(moving) - 2
    assert set(r.drop_reasons) == {"budget"}


# ---------------------------------------------------------------- Fig. 13
Q0 = np.array([0.2, 0.2, 0.5, 0.3, 0.8, 0.2, 0.6, 0.1])
XDOT = np.array([0.0, 0.0, -0.05, 0.0, 0.0, 0.0])  # E moves down: the tower lift TL is driven to 0


def simulate(dt: float, T: float = 8.0):
    """Fig. 13 scenario with explicit Euler: returns times, q and q̇ histories."""
    solver = PNS(ARM, constraints=[JointLimits(ARM, zone=0.1)])
    q = Q0.copy()
    qs, qds, errs = [], [], []
    for _ in range(int(round(T / dt))):
        r = solver.step(q, XDOT)
        qs.append(q.copy())
        qds.append(r.qdot)
        errs.append(r.task_error)
        q = q + dt * r.qdot
    return np.arange(len(qs)) * dt, np.array(qs), np.array(qds), np.array(errs)


def test_fig13_joint_stops_before_limit_with_smooth_acceleration():
    t1, q1, qd1, e1 = simulate(0.01)
    t2, q2, qd2, e2 = simulate(0.005)
    for q, qd, e in ((q1, qd1, e1), (q2, qd2, e2)):
        # the unconstrained motion would cross the limit (TL velocity ≈ −0.05 m/s for 8 s from 0.2 m) ...
        assert qd[0, TL] < -0.04
        # ... but the joint never crosses it and comes to rest
        assert np.all(q[:, TL] > ARM.lower[TL])
        assert q[-1, TL] < 0.01 and abs(qd[-1, TL]) < 0.02 * abs(qd[0, TL])
        assert np.all(np.diff(q[:, TL]) <= 1e-15)  # monotone approach, no overshoot / bounce
        # and the task is kept throughout (the other joints take over)
        assert e.max() < 1e-9
    # q̈ bounded and without jumps: the largest step-to-step change of q̈
    # halves with the step size (a jump would not shrink), the largest |q̈| does not grow
    acc1 = np.diff(qd1[:, TL]) / 0.01
    acc2 = np.diff(qd2[:, TL]) / 0.005
    assert np.abs(acc2).max() < 1.1 * np.abs(acc1).max() < 0.5  # m/s², bounded
    jump1, jump2 = np.abs(np.diff(acc1)).max(), np.abs(np.diff(acc2)).max()
    assert jump2 < 0.7 * jump1
