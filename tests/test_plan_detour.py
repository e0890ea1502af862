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
