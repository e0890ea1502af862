"""Timing never discards a path: where TOPP-RA finds no parametrisation, ``time_path`` falls back to
the conservative trapezoid of the same spline. TOPP-RA's grid holds the knots (a path of uneven knot
intervals keeps the first safety factor), and the duration estimate that ranks detours.

Oracles: finite differences of the sampled positions (at rest before and after) for the envelope,
scipy's own cubic spline through the samples for the geometry, a simulated bang-bang profile for the
rest-to-rest times (and, over each joint's total variation, a lower bound of any timing of a path).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("toppra")

from scipy.interpolate import CubicSpline  # noqa: E402

from pnskit import InputError  # noqa: E402
from pnskit.plan.timing import (  # noqa: E402
    DEFAULT_SAFETY,
    MIN_PER_KNOT,
    TimingError,
    ToppSolver,
    conservative,
    envelope_ratios,
    estimate_duration,
    knot_grid,
    rest_to_rest_bound,
    rest_to_rest_times,
    time_optimal,
    time_path,
)

DT = 1e-3


def _dwelling_path():
    """A path that rests on a stretch of its parameter (E and the arm still while s advances): TOPP-RA
    finds no parametrisation of it."""
    s = np.linspace(0.0, 3.0, 31)
    Q = np.vstack([np.linspace([0.0, 0.0], [1.0, 0.5], 10), np.tile([1.0, 0.5], (11, 1)),
                   np.linspace([1.0, 0.5], [2.0, -0.5], 10)])
    return s, Q


def _envelope(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    padded = np.vstack([q[:1], q, q[-1:]])
    vel = np.abs(np.diff(padded, axis=0)) / DT
    acc = np.abs(np.diff(padded, 2, axis=0)) / DT ** 2
    return float((vel / v).max()), float((acc / a).max())


def test_a_path_toppra_rejects_is_timed_conservatively():
    """toppra's TOPPRA finds no parametrisation of the dwelling path (its q' ~10⁻⁵ there): time_path falls
    back to the conservative timing. The compiled passes time it within the limits."""
    s, Q = _dwelling_path()
    v, a = np.array([1.0, 0.8]), np.array([5.0, 3.0])
    with pytest.raises(TimingError):
        time_optimal(s, Q, v, a, DT, solver=ToppSolver.TOPPRA)
    compiled = time_optimal(s, Q, v, a, DT)
    assert max(_envelope(compiled.q, v, a)) <= 1.0 and compiled.method == "toppra"
    out = time_path(s, Q, v, a, DT, solver="toppra")
    assert out.method == "conservative"
    assert out.duration >= compiled.duration  # never faster than time-optimal
    rv, ra = _envelope(out.q, v, a)
    assert rv <= 1.0 and ra <= 1.0, (rv, ra)
    assert np.all(np.diff(out.s) >= 0.0) and out.s[0] == s[0] and out.s[-1] == pytest.approx(s[-1], abs=1e-12)
    assert np.allclose(out.q, CubicSpline(s, Q, bc_type="not-a-knot")(out.s), atol=1e-12)  # the same geometry
    assert np.allclose(out.q[[0, -1]], Q[[0, -1]], atol=1e-12) and np.allclose(out.qdot[[0, -1]], 0.0)
    # the analytic derivatives agree with finite differences of the samples
    fd = np.gradient(out.q, DT, axis=0)
    assert np.abs(fd[1:-1] - out.qdot[1:-1]).max() < 1e-2 * v.max()


def test_the_conservative_timing_holds_the_limits_on_random_paths():
    rng = np.random.default_rng(7)
    for _ in range(3):
        K = int(rng.integers(4, 12))
        s = np.cumsum(np.concatenate([[0.0], rng.uniform(0.05, 0.5, K - 1)]))
        Q = np.cumsum(rng.normal(0.0, 0.3, (K, 3)), axis=0)
        v, a = rng.uniform(0.5, 2.0, 3), rng.uniform(2.0, 10.0, 3)
        out = conservative(s, Q, v, a, DT)
        rv, ra = _envelope(out.q, v, a)
        assert rv <= 1.0 and ra <= 1.0, (rv, ra)
        assert out.duration >= time_optimal(s, Q, v, a, DT).duration * 0.97  # never faster than time-optimal


def test_the_rest_to_rest_bound_is_toppras_time_of_one_joint_and_bad_limits_are_named():
    v, a = np.array([1.0, 0.25, 2.0]), np.array([2.0, 0.5, 8.0])
    d = np.array([0.1, 0.9, 0.3])  # a triangle, a trapezoid, a triangle
    T = rest_to_rest_times(-d, v, a)
    for i in range(3):  # TOPP-RA on joint i's straight segment alone: the fastest rest-to-rest time
        out = time_optimal(np.array([0.0, d[i]]), np.array([[0.0], [d[i]]]), v[i:i + 1], a[i:i + 1], DT)
        assert T[i] <= out.duration <= T[i] / DEFAULT_SAFETY + DT, (i, T[i], out.duration)
    assert rest_to_rest_bound(d, v, a) == T.max()
    with pytest.raises(InputError, match="limits"):
        rest_to_rest_bound(d, np.array([1.0, 0.0, 1.0]), a)
    with pytest.raises(InputError, match="limits"):
        estimate_duration(np.array([0.0, 1.0]), np.zeros((2, 3)), v, np.array([1.0, np.inf, 1.0]))


def test_the_grid_holds_every_knot_and_refines_short_knot_intervals():
    s = np.array([0.0, 0.6, 0.615, 1.2, 1.8])
    g = knot_grid(s, 200)
    assert np.all(np.diff(g) > 0) and g[0] == s[0] and g[-1] == s[-1]
    assert np.isin(s, g).all()
    per = np.histogram(g[:-1], bins=s)[0]  # steps starting in each knot interval
    assert per.min() >= MIN_PER_KNOT and abs(per.sum() - 200) <= len(s) * MIN_PER_KNOT


def _uneven_path(rng, K: int = 14, n: int = 8):
    """A path with short and long knot intervals (as the polyline refinement leaves them)."""
    steps = np.where(rng.random(K - 1) < 0.3, rng.uniform(0.01, 0.03, K - 1), rng.uniform(0.2, 0.6, K - 1))
    s = np.concatenate([[0.0], np.cumsum(steps)])
    Q = np.cumsum(np.vstack([np.zeros(n), rng.normal(0.0, 1.0, (K - 1, n)) * steps[:, None]]), axis=0)
    return s, Q


def test_toppra_on_a_path_of_uneven_knots_holds_the_limits_at_the_first_safety_factor():
    rng = np.random.default_rng(3)
    v = np.array([1.0, 0.25, 1.5, 1.5, 1.5, 1.5, 2.0, 2.0])
    a = 2.0 * v * np.array([1.0, 1.0, 4 / 3, 4 / 3, 4 / 3, 4 / 3, 2.0, 2.0])
    for _ in range(2):
        s, Q = _uneven_path(rng)
        out = time_optimal(s, Q, v, a, DT)
        rv, ra = _envelope(out.q, v, a)  # finite differences at 1 ms, at rest before and after
        assert rv <= 1.0 and ra <= 1.0, (rv, ra)
        assert out.factor == DEFAULT_SAFETY  # the knot grid, not a lowered factor, holds the envelope
        assert np.allclose(out.q, CubicSpline(s, Q, bc_type="not-a-knot")(out.s), atol=1e-12)  # the same path
        # no timing of the path is faster than each joint's bang-bang time over its total variation
        fine = CubicSpline(s, Q, bc_type="not-a-knot")(np.linspace(s[0], s[-1], 20001))
        tv = np.abs(np.diff(fine, axis=0)).sum(axis=0)
        assert out.duration >= rest_to_rest_bound(tv, v, a) - 1e-9
        # the estimate converges to TOPP-RA's time as its grid is refined (this path turns within a
        # few steps of the default grid, where the estimate is slower)
        fine_estimate = estimate_duration(s, Q, v, a, n=1024)
        assert fine_estimate == pytest.approx(out.duration, rel=0.02)
        assert estimate_duration(s, Q, v, a) >= 0.99 * fine_estimate


def test_the_estimate_of_a_straight_segment_is_the_rest_to_rest_bound():
    v, a = np.array([1.0, 0.25, 2.0]), np.array([2.0, 0.5, 8.0])
    for dq in (np.array([0.4, -0.05, 0.9]), np.array([0.05, 0.6, -0.2])):
        Q = np.vstack([np.zeros(3), 0.3 * dq, dq])  # three knots on one line
        s = np.array([0.0, 0.3, 1.0]) * np.linalg.norm(dq)
        assert estimate_duration(s, Q, v, a) == pytest.approx(rest_to_rest_bound(dq, v, a), rel=0.01)


def test_the_compiled_speed_passes_equal_the_numpy_loops_bit_for_bit():
    """speed_passes_into (estimate_duration's two passes) against the numpy expressions it replaced, on
    random bounds with a finite and an infinite maximum velocity curve: the same x, bit for bit."""
    from pnskit.kernel.speed_passes import speed_passes_into

    rng = np.random.default_rng(9)
    for K, n in ((2, 1), (65, 7), (300, 3)):
        half = rng.uniform(0.1, 5.0, (K, n))
        beta = rng.normal(0.0, 3.0, (K, n))
        ds = rng.uniform(1e-3, 0.05, K - 1)
        for mvc in (rng.uniform(0.0, 4.0, K), np.full(K, np.inf)):
            ref = np.zeros(K)
            for k in range(K - 1):
                ref[k + 1] = min(mvc[k + 1], max(0.0, ref[k] + 2.0 * ds[k] * float((half[k] + beta[k] * ref[k]).min())))
            ref[-1] = 0.0
            for k in range(K - 2, -1, -1):
                ref[k] = min(ref[k], max(0.0, ref[k + 1] - 2.0 * ds[k]
                                         * float((beta[k + 1] * ref[k + 1] - half[k + 1]).max())))
            x = np.zeros(K)
            speed_passes_into(mvc, half, beta, ds, x)
            assert np.array_equal(x, ref) and x[0] == x[-1] == 0.0 and (K == 2 or x[1:-1].max() > 0)


def test_a_timing_longer_than_the_sample_cap_is_refused_before_its_arrays_are_built():
    """Speed scales of 1e-6 made a 0.2 rad motion last 8·10⁵ s: 8·10⁸ samples, which took every byte of
    the machine before anything was returned. Both timings refuse it (a SolverError naming the cap),
    and plan_motion reports it as its TIMING outcome."""
    from pnskit import SolverError, load_arm
    from pnskit.plan import MotionOptions, PlanStatus, plan_motion
    from pnskit.plan.timing import MAX_SAMPLES

    s, Q = np.array([0.0, 1.0]), np.array([[0.0, 0.0], [0.2, -0.1]])
    v, a = np.array([1e-6, 1e-6]), np.array([1e-6, 1e-6])
    for timing in (time_optimal, conservative, time_path):
        with pytest.raises(SolverError, match=f"more than {MAX_SAMPLES}"):
            timing(s, Q, v, a, DT)
    assert issubclass(TimingError, RuntimeError)
    arm = load_arm()
    q = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    plan = plan_motion(arm, q, q + 0.2, [], MotionOptions(seed=0, time_limit=2.0, velocity_scale=1e-6,
                                                          acceleration_scale=1e-6))
    assert plan.status is PlanStatus.TIMING and f"more than {MAX_SAMPLES}" in plan.message
    assert len(plan.q) == 1


def test_the_compiled_toppra_passes_equal_toppras():
    """The compiled controllable sets and forward pass (ToppSolver.COMPILED) against the toppra package's
    TOPPRA on the same grid, seeded paths of uneven knots and of 7 joints: the same ṡ at every grid point
    (to 1e-6 of its largest), the same duration and samples; an unknown solver is named."""
    from pnskit.plan.timing import _constraints, _reachability, import_toppra

    import_toppra()
    import toppra as ta
    import toppra.algorithm as algo

    rng = np.random.default_rng(12)
    v = np.array([1.0, 0.25, 1.5, 1.5, 1.5, 1.5, 2.0, 2.0])
    a = 2.0 * v
    for k in range(4):
        s, Q = _uneven_path(rng, K=int(rng.integers(3, 15)), n=8 if k % 2 else 7)
        vv, aa = v[:Q.shape[1]], a[:Q.shape[1]]
        g = knot_grid(s, 200)
        inst = algo.TOPPRA(_constraints(vv, aa), ta.SplineInterpolator(s, Q), gridpoints=g,
                           parametrizer="ParametrizeConstAccel")
        _, ref, _, _ = inst.compute_parameterization(0.0, 0.0, return_data=True)
        spline = CubicSpline(s, Q, bc_type="not-a-knot")
        got = _reachability(spline(g, 1), spline(g, 2), vv, aa, g)
        assert got is not None and np.abs(got - ref).max() <= 1e-6 * ref.max(), np.abs(got - ref).max()
        fast, slow = time_optimal(s, Q, vv, aa, DT), time_optimal(s, Q, vv, aa, DT, solver="toppra")
        assert fast.duration == pytest.approx(slow.duration, rel=1e-6) and len(fast.t) == len(slow.t)
        assert np.abs(fast.q - slow.q).max() < 1e-6
    with pytest.raises(InputError, match="solver"):
        time_optimal(s, Q, vv, aa, DT, solver="seidel")


@pytest.mark.parametrize("timing", [time_optimal, conservative])
def test_the_timed_samples_meet_the_path_ends_and_the_limits_exactly(timing):
    """The first and last samples are the path's end knots bit for bit, and no sample leaves the limits
    by rounding: the spline evaluated at its end parameter differs from its knot by a few ulp (the goal
    missed by 2e-16; a goal on its upper limit overshot it by 9e-16, UR5 in plan_motion)."""
    rng = np.random.default_rng(4)
    lower, upper = np.full(3, -1.0), np.full(3, 1.0)
    v, a = np.array([1.0, 1.5, 2.0]), np.array([2.0, 3.0, 4.0])
    for k in range(8):
        Q = rng.uniform(-0.3, 0.3, size=(4 + k % 3, 3))
        if k % 2:  # a straight segment from one corner of the box to the other
            Q = np.vstack([lower, upper]) * (0.7 + 0.3 * rng.random())
            Q[-1, 1] = upper[1]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])
        out = timing(s, Q, v, a, DT, lower, upper)
        assert np.array_equal(out.q[0], Q[0]) and np.array_equal(out.q[-1], Q[-1])
        assert (out.q >= lower).all() and (out.q <= upper).all()
    # UR5's escape onto its elbow-straight goal (q₃ = 0): the last sample fell a rounding short of the path's
    # end and ended at q₃ = 1.4e-17
    Q = np.array([[0.3, -1.2, 0.09, -1.7, -1.5, 0.2], [0.3, -1.2, 0.0, -1.7, -1.5, 0.2]])
    out = timing(np.array([0.0, 1.0]), Q, np.array([3.15] * 3 + [3.2] * 3), np.array([6.3] * 3 + [6.4] * 3), DT)
    assert np.array_equal(out.q[-1], Q[-1]) and out.s[-1] == 1.0


def test_envelope_ratios_count_the_differences_of_the_reported_velocities():
    """A controller commanding a trajectory's q̇ samples accelerates by their differences: a sample pair whose q̇
    jumps by 1.001 a·dt is over the limit although q's second differences and the reported q̈ are not (a Panda
    plan_path line reached 1.00063 × a that way)."""
    dt, a = 1e-3, np.array([10.0])
    qdot = np.zeros((5, 1))
    qdot[3] = 1.001 * a * dt  # one jump
    q = np.zeros((5, 1))  # positions at rest: their differences say nothing
    qddot = np.zeros((5, 1))
    v = np.array([1.0])
    assert envelope_ratios(q, dt, v, a)[1] == 0.0
    assert envelope_ratios(q, dt, v, a, qdot, qddot)[1] == pytest.approx(1.001)
