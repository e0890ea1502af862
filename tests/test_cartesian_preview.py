"""The compiled Cartesian preview (pnskit.kernel.cartesian_preview) against independent evidence: the damped
pseudo-inverse from numpy's SVD, the bounds' formulas in NumPy, and the Python prediction it replaces."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import pnskit
from pnskit.control import StraightLine
from pnskit.control.preview import CartesianPreview, PreviewOptions
from pnskit.control.reference import PoseTarget, Reference
from pnskit.errors import InputError
from pnskit.kernel import ChainKernel
from pnskit.kernel.cartesian_preview import bound_at, bound_table_into, rollout_into


def _rotations(rng, n):
    Q = np.array([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(n)])
    return Q * np.sign(np.linalg.det(Q))[:, None, None]  # proper rotations


@pytest.mark.parametrize("name", ["rtr6", "panda", "ur5"])
def test_rollout_is_the_damped_pseudo_inverse_of_numpys_svd(name):
    arm = pnskit.load_arm() if name == "rtr6" else pnskit.load_robot(name)
    ck = ChainKernel.from_model(arm.model, arm.frame_id(arm.end_frame))
    chain = np.ascontiguousarray(ck.chain)
    rng = np.random.default_rng(5100)
    h, gain, damping = 0.01, 3.0, 5e-3
    for _ in range(40):
        q0 = arm.random_configuration(rng)
        n = 4
        P, R, X = rng.normal(size=(n, 3)), _rotations(rng, n), rng.normal(size=(n, 6))
        q, qd = q0.copy(), np.empty((n, arm.nq))
        P, R, X = np.vstack([P, P[-1]]), np.vstack([R, R[-1:]]), np.vstack([X, X[-1]])  # the row after the last
        rollout_into(q, chain, P, R, X, 0, 0.0, 0, 2, gain, h, damping, arm.lower, arm.upper, qd)
        rollout_into(q, chain, P, R, X, 0, 0.0, 2, 2, gain, h, damping, arm.lower, arm.upper, qd)  # resumed
        qq = q0.copy()
        for j in range(n):
            J = arm.jacobian(qq)
            M = arm.placement(qq)
            xd = X[j] + gain * np.r_[P[j] - M.translation, pin.log3(R[j] @ M.rotation.T)]
            U, s, Vt = np.linalg.svd(J, full_matrices=False)
            lam = damping * s[0]
            ref = Vt.T @ ((U.T @ xd) * s / (s * s + lam * lam))
            np.testing.assert_allclose(qd[j], ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
            qq = np.clip(qq + h * ref, arm.lower, arm.upper)
        np.testing.assert_allclose(q, qq, atol=1e-9)


def test_bounds_are_the_formulas_of_the_module_doc():
    rng = np.random.default_rng(5101)
    v, a = np.array([1.0, 2.0, 0.5]), np.array([4.0, 8.0, 2.0])
    h, kappa = 0.01, 0.5
    for _ in range(50):
        n = int(rng.integers(2, 30))
        qd = rng.normal(size=(n, 3)) * rng.uniform(0.1, 3.0)
        sb2 = np.empty(n)
        a_s = bound_table_into(qd, n, h, v, a, kappa, sb2)
        speed = np.max(np.abs(qd) / v, axis=1)
        accel = np.max(np.abs(np.diff(qd, axis=0)) / h / a, axis=1)
        need2 = np.maximum(speed[:-1] ** 2, accel / (1 - kappa))
        np.testing.assert_allclose(sb2[: n - 1], 1.0 / need2, rtol=1e-12)
        assert a_s == pytest.approx(kappa / np.max(np.abs(qd) / a), rel=1e-12)
        tau0, tau = float(rng.uniform(0, 1)), float(rng.uniform(0, 1.3))
        t = tau0 + h * np.arange(n - 1)
        ahead = t >= tau
        want = 1.0 if not ahead.any() else min(1.0, math.sqrt(
            float(np.min(sb2[: n - 1][ahead] + 2 * a_s * (t[ahead] - tau)))))
        assert bound_at(tau, tau0, h, n - 1, sb2, a_s) == pytest.approx(want, rel=1e-12)
    still = np.zeros((3, 3))
    sb2 = np.empty(3)
    assert bound_table_into(still, 3, h, v, a, kappa, sb2) == math.inf and np.isinf(sb2[:2]).all()
    assert bound_at(0.0, 0.0, h, 2, sb2, math.inf) == 1.0


def _line(arm, q0, duration=1.0):
    M = arm.placement(q0)
    return StraightLine(start=M, end=M.translation + np.array([0.25, 0.1, -0.15]), duration=duration, gain=20.0)


def test_the_first_bound_is_the_python_predictions():
    """At τ = 0 (on the grid) the compiled prediction is the Python one (same samples, same rule): the same
    bound, to rounding; a fast line makes it bind."""
    arm = pnskit.load_arm()
    q0 = np.array([0.0, 0.3, 0.4, 0.5, -0.8, 0.6, 0.7, 0.2])
    ref = _line(arm, q0, duration=0.3)
    fid = arm.frame_id(arm.end_frame)
    compiled = CartesianPreview(arm, ref, fid, PreviewOptions())
    python = CartesianPreview(arm, ref, fid, PreviewOptions())
    python._chain = None  # the Python prediction (the fallback for other chains and commands)
    b_c, b_p = compiled.scale(0.0, q0), python.scale(0.0, q0)
    assert b_p < 0.9  # the line is too fast: the bound binds
    assert b_c == pytest.approx(b_p, rel=1e-8)


def test_a_prediction_between_grid_times_interpolates_the_samples():
    """Sample j at (g0 + j + α) h: positions and twists linear, the rotation R_a exp(α log(R_aᵀ R_b)) (pinocchio's
    exp3/log3) between the grid rows; a reference sampled at those exact times gives the same q̇."""
    arm = pnskit.load_robot("panda")
    ck = ChainKernel.from_model(arm.model, arm.frame_id(arm.end_frame))
    rng = np.random.default_rng(5102)
    for alpha in (0.0, 0.3, 0.999):
        P, R, X = rng.normal(size=(3, 3)), _rotations(rng, 3), rng.normal(size=(3, 6))
        q0 = arm.random_configuration(rng)
        Pi = (1 - alpha) * P[:2] + alpha * P[1:]
        Xi = (1 - alpha) * X[:2] + alpha * X[1:]
        Ri = np.array([R[k] @ pin.exp3(alpha * pin.log3(R[k].T @ R[k + 1])) for k in range(2)])
        for grid, exact, a in (((P, R, X), (Pi, Ri, Xi), alpha), ):
            qa, qb = q0.copy(), q0.copy()
            qd_a, qd_b = np.empty((2, arm.nq)), np.empty((2, arm.nq))
            rollout_into(qa, np.ascontiguousarray(ck.chain), *grid, 0, a, 0, 2, 4.0, 0.01, 5e-3, arm.lower, arm.upper,
                         qd_a)
            ex = tuple(np.vstack([e, e[-1:]]) for e in exact)
            rollout_into(qb, np.ascontiguousarray(ck.chain), *ex, 0, 0.0, 0, 2, 4.0, 0.01, 5e-3, arm.lower, arm.upper,
                         qd_b)
            np.testing.assert_allclose(qd_a, qd_b, rtol=1e-10, atol=1e-10)


def test_predictions_start_at_the_measured_time_and_are_spread_over_the_ticks():
    """Off the grid the compiled bound is the Python prediction's from the same τ and q, to the interpolation of
    the reference's samples; a prediction takes ⌈n / per_tick⌉ ticks and then replaces the bounds."""
    arm = pnskit.load_arm()
    q0 = np.array([0.0, 0.3, 0.4, 0.5, -0.8, 0.6, 0.7, 0.2])
    ref = _line(arm, q0, duration=0.3)
    fid = arm.frame_id(arm.end_frame)
    tau = 0.0137
    compiled = CartesianPreview(arm, ref, fid, PreviewOptions())
    python = CartesianPreview(arm, ref, fid, PreviewOptions())
    python._chain = None
    b_c, b_p = compiled.scale(tau, q0), python.scale(tau, q0)
    # linear interpolation over h = 10 ms of a 0.3 s quintic line (|p̈| up to 19 m/s²): ≈ 0.24 mm of target, ×K
    assert b_p < 0.9 and abs(b_c - b_p) < 1e-2 * b_p  # measured 3.5e-3
    first = compiled._table
    ticks = 0
    while compiled._table is first:
        compiled.scale(tau, q0 + 0.2)
        ticks += 1
    assert ticks == math.ceil(compiled._len / compiled._per_tick) > 1  # to the reference's end: 30 samples, 5 a tick
    assert compiled._table[0] == pytest.approx(tau, abs=1e-15)


def test_other_commands_keep_the_python_prediction_and_bad_samples_are_named():
    arm = pnskit.load_arm()
    q0 = np.array([0.0, 0.3, 0.4, 0.5, -0.8, 0.6, 0.7, 0.2])
    fid = arm.frame_id(arm.end_frame)
    pose = PoseTarget(duration=1.0, goal=arm.placement(q0))
    assert CartesianPreview(arm, pose, fid)._chain is None  # its command_at (saturated) is its own
    assert 0.0 <= CartesianPreview(arm, pose, fid).scale(0.0, q0) <= 1.0

    class Broken(Reference):
        def target(self, t):
            return np.array([np.nan, 0.0, 0.0]), np.eye(3)

        def twist(self, t):
            return np.zeros(6)

    pre = CartesianPreview(arm, Broken(duration=1.0), fid)
    assert pre._chain is not None
    with pytest.raises(InputError, match="not finite"):
        pre.scale(0.0, q0)


def test_a_long_reference_keeps_a_window_of_samples_with_the_same_bounds():
    """The reference's samples are kept in a window of 2(n + 1) grid rows that slides as τ advances, not for the
    whole run: the bounds along a 60 s line are those of a preview that keeps every row, bit for bit."""
    arm = pnskit.load_arm()
    q0 = np.array([0.0, 0.3, 0.4, 0.5, -0.8, 0.6, 0.7, 0.2])
    M = arm.placement(q0)
    ref = StraightLine(start=M, end=M.translation + np.array([0.25, 0.1, -0.15]), duration=60.0, gain=20.0)
    fid = arm.frame_id(arm.end_frame)
    sliding = CartesianPreview(arm, ref, fid)
    whole = CartesianPreview(arm, ref, fid)
    grid = whole._grid
    whole._P, whole._R, whole._X = np.zeros((grid, 3)), np.zeros((grid, 3, 3)), np.zeros((grid, 6))
    whole._sampled = np.zeros(grid, dtype=bool)
    assert len(sliding._sampled) == 2 * (sliding._n + 1) < grid
    rng = np.random.default_rng(5103)
    tau = 0.0
    for _ in range(3000):
        tau += float(rng.uniform(0.0, 0.02))  # faster than 1 kHz at s = 1: the window slides often
        q = q0 + 0.05 * rng.normal(size=arm.nq)
        assert sliding.scale(tau, q) == whole.scale(tau, q)
    assert sliding._base > 0
