"""IK inside the joint limits (``BatchIK.solve_within``): each Newton step a box-constrained QP on proxsuite.

Checked against independent evidence: every returned row inside the limits; converged rows meet
the pose by Pinocchio's FK (not the IK's own kinematics); one step equals scipy's bounded-variable
least squares (BVLS) of the same problem; and from the same random starts it finds more
configurations inside the limits than the unconstrained iteration does (which it is for).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import lsq_linear

import pnskit
from pnskit.errors import InputError
from pnskit.plan.ik import BatchIK, _BoxStepQP

ARMS = {"rtr6": pnskit.load_arm(), "panda": pnskit.load_robot("panda")}


def _targets(arm, ik, n, seed):
    rng = np.random.default_rng(seed)
    _, P, R = ik.kinematics(arm.random_configuration(rng, n))
    return P, R, arm.random_configuration(rng, n)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_rows_stay_inside_and_meet_the_pose(name):
    arm = ARMS[name]
    ik = BatchIK(arm)
    P, R, seeds = _targets(arm, ik, 40, seed=3)
    res = ik.solve_within(seeds, P, R, arm.lower, arm.upper, iterations=30)
    assert ((res.q >= arm.lower) & (res.q <= arm.upper)).all()
    free = ik.solve(seeds, P, R, iterations=60)
    free_inside = free.converged & ((free.q >= arm.lower) & (free.q <= arm.upper)).all(axis=1)
    assert res.converged.sum() > free_inside.sum()  # what it is for: more solutions within the limits
    fid = arm.frame_id(arm.end_frame)
    data = arm.model.createData()
    for i in np.flatnonzero(res.converged):
        pin.framesForwardKinematics(arm.model, data, res.q[i])
        M = data.oMf[fid]
        assert np.linalg.norm(M.translation - P[i]) <= 1e-9
        assert np.linalg.norm(pin.log3(M.rotation.T @ R[i])) <= 1e-9


@pytest.mark.parametrize("name", sorted(ARMS))
def test_step_is_the_bounded_least_squares_solution(name):
    arm = ARMS[name]
    ik = BatchIK(arm)
    P, R, seeds = _targets(arm, ik, 8, seed=5)
    e, J, _, _ = ik.errors(seeds, P, R)
    qp = _BoxStepQP(arm.nq)
    for i in range(len(seeds)):
        lo = np.maximum(arm.lower - seeds[i], -0.3)
        hi = np.minimum(arm.upper - seeds[i], 0.3)
        x = qp.step(J[i], e[i], lo, hi)
        assert ((x >= lo) & (x <= hi)).all()
        rho = 1e-12 * np.trace(J[i].T @ J[i])
        A = np.vstack([J[i], np.sqrt(rho) * np.eye(arm.nq)])
        b = np.r_[e[i], np.zeros(arm.nq)]
        ref = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-14).x

        def cost(z):
            return 0.5 * float(np.sum((A @ z - b) ** 2))

        assert cost(x) <= cost(ref) + 1e-9 * max(1.0, cost(ref))
        assert np.abs(x - ref).max() <= 1e-6


def test_bad_limits_are_named():
    arm = ARMS["rtr6"]
    ik = BatchIK(arm)
    P, R, seeds = _targets(arm, ik, 2, seed=0)
    with pytest.raises(InputError, match="lower ≤ upper"):
        ik.solve_within(seeds, P, R, arm.upper, arm.lower)
    with pytest.raises(InputError, match="lower ≤ upper"):
        ik.solve_within(seeds, P, R, arm.lower[:3], arm.upper)


def test_plan_path_start_found_inside_the_limits():
    """``plan_path(q0=None)`` chooses its start by IK from ``restarts`` random starts: on this seeded
    Panda line the unconstrained IK from the 4 starts gives no valid start — two rows leave the
    limits, the two inside are rejected by the validity checker (the plan failed: "no valid
    configuration at the path's start") — and the IK inside the limits from the same starts finds one."""
    from pnskit.plan import PathOptions, ValidityChecker, plan_path

    arm = ARMS["panda"]
    seed = 10
    rng = np.random.default_rng(seed)
    q = arm.random_configuration(rng)
    q2 = np.clip(q + rng.normal(size=arm.nq) * 0.05, arm.lower, arm.upper)
    poses = [arm.placement(q + (q2 - q) * s) for s in np.linspace(0.0, 1.0, 5)]
    ik = BatchIK(arm)
    starts = arm.random_configuration(np.random.default_rng(seed), 4)  # the planner's first draw
    free = ik.solve(starts, poses[0].translation, poses[0].rotation, iterations=60)
    inside = ((free.q >= arm.lower) & (free.q <= arm.upper)).all(axis=1)
    assert not inside.all()
    checker = ValidityChecker.from_options(arm, [], PathOptions().validity)
    assert all(checker.describe(q) for q in free.q[free.converged & inside])
    traj = plan_path(arm, None, poses, options=PathOptions(seed=seed, restarts=4))
    assert traj.fraction == 1.0
    assert np.abs(free.q - traj.q[0]).max(axis=1).min() > 1e-6 and not checker.describe(traj.q[0])
    assert ((traj.q >= arm.lower - 1e-12) & (traj.q <= arm.upper + 1e-12)).all()
    end = arm.placement(traj.q[-1])
    assert np.linalg.norm(end.translation - poses[-1].translation) <= 1e-3
