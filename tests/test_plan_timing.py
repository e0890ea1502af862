"""Timing never discards a path: where TOPP-RA finds no parametrisation, ``time_path`` falls back to
the conservative trapezoid of the same spline.

Oracles: finite differences of the sampled positions (at rest before and after) for the envelope,
scipy's own cubic spline through the samples for the geometry.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("toppra")

from scipy.interpolate import CubicSpline  # noqa: E402

from pnskit.plan.timing import TimingError, conservative, time_optimal, time_path  # noqa: E402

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
    s, Q = _dwelling_path()
    v, a = np.array([1.0, 0.8]), np.array([5.0, 3.0])
    with pytest.raises(TimingError):
        time_optimal(s, Q, v, a, DT)
    out = time_path(s, Q, v, a, DT)
    assert out.method == "conservative"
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
