"""A control step's huge twist is the same task slowed down (``pnskit.pns.solver.TWIST_CAP``).

The step QP's task column is −ẋ: from ‖ẋ‖ ≈ 10¹⁰ on (the bundled arm, at rest: the box allows
E ≈ 0.5 mm/s) it lost the task — E moved across ẋ (cos 0.03 at 10¹⁰), then not at all
(``SOLVER_LIMIT``, q̇ = 0, 10¹⁴–10⁵⁰), and from 10⁸⁰ the composed path's rescaling by 1/c (box and rows
not homogeneous in q̇) moved E off ẋ while reporting a scale s with s·‖ẋ‖ ≈ 10⁶⁴ m/s. By the time
scaling's invariance (ẋ → fẋ, s → s/f) a twist beyond the cap is solved at the cap and its scale
multiplied back. Oracles: E's twist J q̇ from Pinocchio's Jacobian, its direction against ẋ, the
envelope from the commands, E's path by Pinocchio's FK.
"""

from __future__ import annotations

import numpy as np

import pnskit
from oracles import positions
from pnskit.control import Planner
from pnskit.control.reference import ConstantTwist

ARM = pnskit.load_arm()
RNG = np.random.default_rng(3)
Q = np.clip(ARM.neutral() + RNG.uniform(-0.6, 0.6, 8), ARM.lower, ARM.upper)
Q[1] = 0.3
U = RNG.normal(size=6)
U /= np.abs(U).max()


def test_a_huge_twist_moves_e_along_it_at_the_same_speed():
    solver = pnskit.PNS(ARM, avoid_singularities=True)
    J = ARM.jacobian(Q)
    base = None
    for e in (0, 6, 10, 14, 20, 50, 80, 120, 200, 300):
        x = U * 10.0**e
        r = solver.step(Q, x, qdot_prev=np.zeros(8), dt=1e-3)
        v = J @ r.qdot
        speed = float(np.linalg.norm(v))
        base = speed if base is None else base
        assert speed > 0.0 and np.isfinite(r.qdot).all(), e
        assert float(v @ U) / (speed * float(np.linalg.norm(U))) > 1.0 - 1e-9, e  # along ẋ
        assert abs(speed - base) <= 1e-6 * base, e  # as fast as the box allows, whatever the magnitude
        assert float(np.linalg.norm(J @ r.qdot - r.task_scale * x)) <= 1e-6 * speed, e  # J q̇ = s ẋ
        assert r.status is pnskit.StepStatus.TIME_SCALED, e
    # the composed step (a library backend's path) agrees
    c = pnskit.PNS(ARM, avoid_singularities=True)
    r = c.solve(c.build_problem(Q, U * 1e200, qdot_prev=np.zeros(8), dt=1e-3))
    assert abs(float(np.linalg.norm(J @ r.qdot)) - base) <= 1e-6 * base


def test_a_planner_run_on_a_huge_constant_twist_keeps_the_line_and_the_envelope():
    v = U[:3] / np.linalg.norm(U[:3])
    M0 = ARM.placement(Q)
    ref = ConstantTwist(start=M0, twist_value=np.r_[v * 1e20, 0.0, 0.0, 0.0], duration=1.0)
    log = Planner(ARM, pnskit.PNS(ARM, avoid_singularities=True), monitor=None, max_delay=0.0).run(Q, ref, 0.05)
    assert log.fault is None and np.isfinite(log.task_error).all()
    qd = log.qdot
    assert np.all(np.abs(qd) <= ARM.velocity_limit * (1 + 1e-12))
    qdd = np.diff(np.vstack([np.zeros(8), qd]), axis=0) * 1e3
    assert np.all(np.abs(qdd) <= ARM.acceleration_limit * (1 + 1e-9) + 1e-9)
    P = positions(ARM, log.q + 1e-3 * log.qdot, ARM.end_frame) - M0.translation
    along = P @ v
    assert along[-1] > 1e-4  # E moved (0.05 s from rest)
    assert float(np.max(np.linalg.norm(P - np.outer(along, v), axis=1))) < 1e-6  # on the line


def test_a_huge_tracked_joint_velocity_is_the_same_path_slowed_down():
    """A joint path's velocity (``qdot_ref``) beyond the cap is time-scaled with the twist: with
    ẋ = λ J d and q̇_ref = λ d, the command is the same for every λ ≥ 1e6 (it was q̇ = 0 at
    ``SOLVER_LIMIT`` for a huge q̇_ref), E along ẋ (J q̇ = s ẋ), inside the envelope; the composed step
    agrees. A huge q̇_ref beside a moderate twist: a finite command inside the envelope."""
    J = ARM.jacobian(Q)
    d = RNG.normal(size=8)
    d /= np.abs(d).max()
    prev = np.zeros(8)
    base = None
    for e in (6, 10, 20, 50, 100, 200, 300):
        lam = 10.0**e
        for alone in (False, True):  # alone: the twist stays at λ = 1 (an inconsistent, huge q̇_ref)
            x = J @ d * (1.0 if alone else lam)
            solver = pnskit.PNS(ARM, avoid_singularities=True)
            r = solver.step(Q, x, qdot_prev=prev, dt=1e-3, qdot_ref=d * lam)
            assert np.isfinite(r.qdot).all() and np.isfinite(r.task_scale), (e, alone)
            assert np.all(np.abs(r.qdot) <= ARM.velocity_limit * (1 + 1e-12)), (e, alone)
            assert np.all(np.abs(r.qdot - prev) <= ARM.acceleration_limit * 1e-3 * (1 + 1e-9) + 1e-12), (e, alone)
            assert r.status is not pnskit.StepStatus.SOLVER_LIMIT, (e, alone)
            assert float(np.linalg.norm(r.qdot)) > 0.0, (e, alone)
            if alone:
                continue
            v = J @ r.qdot  # E moves along the path's twist (the box shapes the joints' share)
            big = float(np.abs(x).max())
            u = x / big
            assert float(v @ u) / (np.linalg.norm(v) * np.linalg.norm(u)) > 1.0 - 1e-9, e
            assert float(np.linalg.norm(v - (r.task_scale * big) * u)) <= 1e-6 * float(np.linalg.norm(v)), e
            base = r.qdot if base is None else base
            assert np.abs(r.qdot - base).max() <= 1e-9 * np.abs(base).max(), e
            c = pnskit.PNS(ARM, avoid_singularities=True)
            rc = c.solve(c.build_problem(Q, x, qdot_prev=prev, dt=1e-3, qdot_ref=d * lam))
            assert np.abs(rc.qdot - r.qdot).max() <= 1e-9 * np.abs(r.qdot).max(), e
