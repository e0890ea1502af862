"""The L2 scenario (Fig. 7) through the planner (explicit Euler, dt = 1e-3) with the PNS solver.

Closed-loop tracking of the straight line: ẋ_cmd = ẋ(t) + K·e with the pose
error e = [p_des − p; log(R_des Rᵀ)] and K = 200 /s; the task error reported
is max ‖e‖ over the run [m and rad mixed, Euclidean].
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pnskit import PNS
from pnskit.avoidance import (
    RepulsiveForce,
    SafetySphere,
    virtual_joint_limits,
)
from pnskit.scenarios import straight_line_through_L2
from pnskit.singularity import PUBLISHED

DT = 1e-3
K = 200.0
D_SAFE, D_CIRC = 0.3, 0.1



@pytest.fixture(scope="module")
def scenario(arm):
    return straight_line_through_L2(arm)



def _run(arm, solver, scenario, sd):
    """The scenario through :class:`pnskit.control.Planner` (1 kHz, closed loop K), with the metrics of the tests."""
    from pnskit.control import Planner

    q0, line, duration = scenario
    line.gain = K
    log = Planner(arm, solver, rate=1.0 / DT, monitor=sd).run(q0, line, duration=duration - DT)
    errors = []
    # pose error e = [p_des − p; log(R_des Rᵀ)] at every sample, against the reference's own
    # time τ (the planner follows the path, not the clock: τ lags t while the envelope scales the task)
    for tau, q in zip(log.reference_time, log.q):
        M, Md = arm.placement(q), line.pose(tau)
        errors.append(np.linalg.norm(np.concatenate([Md.translation - M.translation,
                                                     pin.log3(Md.rotation @ M.rotation.T)])))
    d_all = sd.all_distances(log.q)[0]
    # q̈ after the launch: the constant-speed line starts at full speed from rest, which the
    # envelope turns into a ramp at the acceleration limit (task, then the null-space preference:
    # 120 ms measured), so the row's own smoothness is measured from t = 0.2 s on. Likewise the
    # dead stop at its end (τ past the duration) is left out.
    up = int(np.searchsorted(log.t, 0.2))
    end = int(np.searchsorted(log.reference_time, duration - DT - 1e-9))
    qdd = log.qddot[up + 1:end]
    return dict(
        d_min=float(log.distance[1:].min()),
        d_l2_min=float(d_all[1:, sd.names.index("L2")].min()),
        err_max=float(max(errors)),
        qdd_max=float(np.abs(qdd).max()),
        qdd_jump=float(np.abs(np.diff(qdd, axis=0)).max()),
        active={a for row in log.active_constraints for a in row.split(",") if a},
        ratio_min=float(log.sigma_ratio.min()),
        q=log.q,
    )


def test_scenario_construction(arm, scenario, sd):
    q0, twist, duration = scenario
    assert duration == 4.0
    assert np.all(q0 >= arm.lower) and np.all(q0 <= arm.upper)
    name, d0, _ = sd(q0)
    assert name == "L2" and d0 > D_SAFE  # starts outside the safety sphere
    np.testing.assert_allclose(twist(1.0), [0, 0.1, 0, 0, 0, 0])
    p = twist.pose(2.0).translation - twist.pose(0.0).translation
    np.testing.assert_allclose(p, [0, 0.2, 0], atol=1e-15)
    np.testing.assert_allclose(twist.pose(0.0).translation, arm.position(q0, "E"), atol=1e-15)
    with pytest.raises(ValueError):
        straight_line_through_L2(arm, speed=float("nan"))
    with pytest.raises(ValueError):
        straight_line_through_L2(arm, q_sing=np.array([0, 0.3, 0.2, 0, 0, 0.4, 1.0, 0.2]))


def test_minimum_norm_pns_runs_through_L2(arm, scenario, sd):
    r = _run(arm, PNS.paper(arm), scenario, sd)  # the paper's method, without the envelope
    assert r["d_l2_min"] < 1e-3
    assert r["ratio_min"] < 1e-3


def test_radial_sphere_keeps_d_above_d_circ_and_tracks(arm, scenario, sd):
    sphere = SafetySphere(sd, d_safe=D_SAFE, d_circ=D_CIRC)
    r = _run(arm, PNS(arm, constraints=[sphere]), scenario, sd)
    assert "sphere:L2" in r["active"]
    assert r["d_min"] >= D_CIRC
    assert r["err_max"] <= 1e-6
    assert r["qdd_max"] < 2.0  # rad/s²
    # the row switches on (s = 1) and off (C¹ blend in the radial speed) without a jump of q̈:
    # the largest change of q̈ in one step stays far below max |q̈| (literal row: ≈ 0.5 rad/s²)
    assert r["qdd_jump"] < 0.1


def test_literal_row_jumps_qdd_at_switch_off(arm, scenario, sd):
    """Evidence for the blend: with smooth_speed = 0 (the paper's row verbatim) q̈ jumps."""
    sphere = SafetySphere(sd, d_safe=D_SAFE, d_circ=D_CIRC, smooth_speed=0.0)
    r = _run(arm, PNS(arm, constraints=[sphere]), scenario, sd)
    assert r["d_min"] >= D_CIRC and r["err_max"] <= 1e-6
    assert r["qdd_jump"] > 0.3


def test_repulsive_force_alone_keeps_d_above_d_circ(arm, scenario, sd):
    force = RepulsiveForce(sd, d_safe=D_SAFE, gain=0.5)
    r = _run(arm, PNS(arm, preferences=[force]), scenario, sd)
    assert r["d_min"] >= D_CIRC
    assert r["err_max"] <= 1e-6
    assert r["qdd_max"] < 2.0


def test_default_layer_both(arm, scenario, sd):
    r = _run(arm, PNS(arm, avoid_singularities=True), scenario, sd)
    assert r["d_min"] >= D_CIRC + 0.02  # force and sphere together keep a margin
    assert r["err_max"] <= 1e-6
    assert r["qdd_jump"] < 0.1


def test_virtual_joint_limits_keep_L2_out(arm, scenario, sd):
    q0 = scenario[0]
    vl = virtual_joint_limits(arm, q0, ["L2"], margin=0.1)
    (joint, (lo, hi)), = vl.cuts.values()
    r = _run(arm, PNS(arm, constraints=[vl.constraint(arm, zone=0.1)]), scenario, sd)
    i = arm.joint_index(joint)
    assert r["q"][:, i].min() >= lo and r["q"][:, i].max() <= hi
    assert r["d_l2_min"] >= 0.1
    assert r["err_max"] <= 1e-6


def _random_approaches(arm, sd, solver, seed=1, steps=1500):
    """One approach per Table 1 manifold: start 0.32 rad from a random member, constant twist
    J(q0)·(p − q0) (scaled to 0.1 m/s) that leads the minimum-norm solution toward the member."""
    rng = np.random.default_rng(seed)
    out = []
    for m in PUBLISHED:
        for _ in range(100):
            p = m.sample(1, rng)[0]
            p[1] = 0.3
            dirn = np.zeros(8)
            dirn[m.subspace_indices] = rng.normal(size=len(m.subspace_indices))
            q = p + 0.32 * dirn / np.linalg.norm(dirn)
            if np.all(q > arm.lower + 0.2) and np.all(q < arm.upper - 0.2) and sd(q)[1] > D_SAFE:
                break
        xd = arm.jacobian(q) @ (p - q)
        xd *= 0.1 / np.linalg.norm(xd[:3])
        d_min = np.inf
        for _ in range(steps):
            q = q + DT * solver.step(q, xd).qdot
            d_min = min(d_min, sd(q)[1])
        out.append(d_min)
    return np.array(out)


def test_sphere_stops_random_approaches_to_every_manifold(arm, sd):
    without = _random_approaches(arm, sd, PNS(arm))
    assert np.sum(without < D_CIRC) >= 4  # the approaches are real: most cross d_circ
    with_sphere = _random_approaches(arm, sd, PNS(arm, constraints=[SafetySphere(sd)]))
    # the radial stop, up to the documented creep of the C¹ blend (4/27·ε/k_out = 1.5e-3 rad)
    assert with_sphere.min() >= D_CIRC - 4 / 27 * 0.05 / 5.0
