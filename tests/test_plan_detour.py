"""plan.detour: a slow detour of the search replaced by a valid via point in the joints with time to spare.

Oracles (tests/oracles.py): numpy's SVD of Pinocchio's Jacobian and coal (a geometry model built from
the URDF/SRDF) on the returned polyline at 2.5 mrad, finite differences of the sampled positions for
the envelope; the rest-to-rest bound in closed form here.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("ompl")
pytest.importorskip("toppra")

from oracles import Collisions, envelope, sigma_ratios  # noqa: E402
from pnskit import InputError  # noqa: E402
from pnskit.plan import MotionOptions, ValidityChecker, plan_motion  # noqa: E402
from pnskit.plan.detour import faster_detour  # noqa: E402
from pnskit.plan.tasks import crossing_pairs  # noqa: E402
from pnskit.plan.validity import MOTION_RESOLUTION  # noqa: E402

RATIO_MIN = 5e-3


def _bound(dq, v, a) -> float:
    d = np.abs(dq)
    return float(np.where(d < v * v / a, 2.0 * np.sqrt(d / a), d / v + v / a).max())


def test_a_crossing_pair_whose_search_detour_was_slow_is_timed_near_the_bound(arm):
    """Pair 7 of the timing-quality benchmark: the searched path went around the map through the
    joint that sets the time (1.86 × the rest-to-rest bound before plan.detour)."""
    qa, qb = crossing_pairs(arm, 8, seed=101)[7]
    traj = plan_motion(arm, qa, qb, options=MotionOptions(seed=7))
    assert traj.success, traj.message
    assert traj.info["detour"]["replaced"]
    v, a = arm.velocity_limit, arm.acceleration_limit
    bound = _bound(qb - qa, v, a)
    assert bound - 1e-3 <= traj.duration <= 1.5 * bound, traj.duration / bound
    rv, ra, inside = envelope(arm, traj.t, traj.q)
    assert rv <= 1.0 + 1e-9 and ra <= 1.0 + 1e-9 and inside
    W = np.array(traj.info["waypoint_q"])
    assert np.array_equal(W[0], qa) and np.array_equal(W[-1], qb) and len(W) == 3
    # the polyline handed to the spline is valid between its vertices, by the oracles, finer than checked
    Q = np.vstack([W[i] + np.linspace(0.0, 1.0, int(np.linalg.norm(W[i + 1] - W[i]) / 2.5e-3) + 2)[:, None]
                   * (W[i + 1] - W[i]) for i in range(len(W) - 1)])
    assert sigma_ratios(arm, Q).min() >= RATIO_MIN
    coal = Collisions(arm)
    assert coal.first_hit(Q) == -1 and coal.first_hit(traj.q) == -1


def test_a_path_near_the_bound_is_left_alone_and_bad_limits_are_named(arm):
    checker = ValidityChecker(arm)
    qa = 0.5 * (arm.lower + arm.upper)
    qb = qa + 0.2
    W = np.array([qa, 0.5 * (qa + qb), qb])  # one straight line: its time is the bound
    out, what = faster_detour(W, checker, MOTION_RESOLUTION, arm.velocity_limit, arm.acceleration_limit)
    assert out is W and not what.replaced and what.tried == 0
    assert what.before == pytest.approx(_bound(qb - qa, arm.velocity_limit, arm.acceleration_limit), rel=0.01)
    with pytest.raises(InputError, match="limits"):
        faster_detour(W, checker, MOTION_RESOLUTION, 0.0 * arm.velocity_limit, arm.acceleration_limit)


def test_the_shortening_skips_only_pulls_that_do_not_move_and_gives_the_same_polyline(arm):
    """plan.shorten.shortened (a pull whose vertex would not move checks nothing) against the loop without
    that shortcut, on seeded polylines around the σ floor (the checks of the bundled arm: σ and limits):
    the same polyline bit for bit, with fewer segment checks."""
    from pnskit.plan import shorten

    checker = ValidityChecker(arm, collision=False, ratio_min=0.05)
    calls = {"n": 0}
    segment_valid = shorten.segment_valid

    def counted(*args):
        calls["n"] += 1
        return segment_valid(*args)

    def reference(W, rounds=shorten.SHORTEN_ROUNDS, max_points=shorten.SHORTEN_POINTS):
        P = [np.array(w, dtype=float) for w in W]
        seen: dict = {}

        def valid(a, b):
            key = (a.tobytes(), b.tobytes())
            if key not in seen:
                seen[key] = counted(checker, a, b, MOTION_RESOLUTION)
            return seen[key]

        for _ in range(rounds):
            if len(P) < max_points:
                out = [P[0]]
                for i in range(1, len(P)):
                    out += [0.5 * (P[i - 1] + P[i]), P[i]]
                P = out
            for _sweep in range(shorten.SHORTEN_SWEEPS):
                for k in range(1, len(P) - 1):
                    target = 0.5 * (P[k - 1] + P[k + 1])
                    for lam in (1.0, 0.5, 0.25):
                        w = P[k] + lam * (target - P[k])
                        if valid(P[k - 1], w) and valid(w, P[k + 1]):
                            P[k] = w
                            break
            k = 1
            while k < len(P) - 1:
                if valid(P[k - 1], P[k + 1]):
                    del P[k]
                else:
                    k += 1
        return np.array(P)

    rng = np.random.default_rng(4)
    saved = 0
    for _ in range(3):
        W = np.clip(rng.normal(0.0, 0.8, (4, arm.nq)), arm.lower, arm.upper)
        calls["n"] = 0
        ref = reference(W)
        n_ref = calls["n"]
        calls["n"] = 0
        shorten.segment_valid = counted
        try:
            got = shorten.shortened(W, checker, MOTION_RESOLUTION, gain=0.0)  # every sweep, as the reference
        finally:
            shorten.segment_valid = segment_valid
        assert np.array_equal(got, ref)
        assert calls["n"] <= n_ref
        saved += n_ref - calls["n"]
    assert saved > 0


def test_the_shortening_sweeps_again_only_while_a_sweep_gains(arm):
    """shortened's gain: 0 makes every sweep, ∞ one sweep a round (the same polylines as sweeps=1); the default
    gives, from a valid polyline, one with the same ends, no longer, and valid on every segment (the checker's
    sampled test: σ and the limits, collision=False)."""
    from pnskit.plan import shorten

    checker = ValidityChecker(arm, collision=False, ratio_min=0.05)
    rng = np.random.default_rng(5)

    def length(P):
        return float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum())

    for _ in range(3):
        W = [np.zeros(arm.nq)]
        while not checker.is_valid(W[0], floor=1.2):
            W[0] = np.clip(rng.normal(0.0, 0.8, arm.nq), arm.lower, arm.upper)
        while len(W) < 4:  # a valid polyline (shortened's input), segment by segment
            w = np.clip(rng.normal(0.0, 0.8, arm.nq), arm.lower, arm.upper)
            if shorten.segment_valid(checker, W[-1], w, MOTION_RESOLUTION):
                W.append(w)
        W = np.array(W)
        one = shorten.shortened(W, checker, MOTION_RESOLUTION, sweeps=1)
        assert np.array_equal(shorten.shortened(W, checker, MOTION_RESOLUTION, gain=np.inf), one)
        got = shorten.shortened(W, checker, MOTION_RESOLUTION)
        assert np.array_equal(got[0], W[0]) and np.array_equal(got[-1], W[-1])
        assert length(got) <= length(W) + 1e-12
        assert all(shorten.segment_valid(checker, a, b, MOTION_RESOLUTION) for a, b in zip(got[:-1], got[1:]))
