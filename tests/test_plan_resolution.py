"""A coarse ``MotionOptions.resolution`` does not let a colliding path through as PLANNED.

Found by probing: between two configurations of the bundled arm with a ball and a bar between
them, ``resolution=0.5`` (and 10) returned PLANNED trajectories that coal finds 28 mm (50 mm) deep
in the ball: the search's motion checks, the shortening and the spline's verification all stepped by
the option. Now the found path is checked every MOTION_RESOLUTION / 2 wherever the search's own
step was coarser, and a path invalid between its motion checks ends PlanStatus.COLLISION.
Oracle: coal distances (``CollisionModel``) at every control sample of what is PLANNED.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("ompl")

import pnskit  # noqa: E402
from pnskit.collision import CollisionModel  # noqa: E402
from pnskit.plan import MotionOptions, Obstacle, PlanStatus, plan_motion  # noqa: E402


def test_a_coarse_motion_check_never_returns_a_colliding_plan():
    arm = pnskit.load_arm()
    qs = np.array([0.8, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    qg = np.array([-0.8, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    mid = 0.35 * (arm.position(qs) + arm.position(qg))
    mid[2] = arm.position(qs)[2]
    obstacles = [Obstacle.sphere(0.12, mid), Obstacle.box([0.05, 0.6, 0.05], mid + [0, 0, 0.25])]
    plan = plan_motion(arm, qs, qg, obstacles, MotionOptions(seed=1, time_limit=4.0, resolution=0.5))
    if plan.status is PlanStatus.PLANNED:  # then it must hold at every control sample
        model = CollisionModel(arm, obstacles)
        assert min(model.min_distance(q)[0] for q in plan.q) > 0.0
    else:
        assert plan.status is PlanStatus.COLLISION and "resolution 0.5 rad" in plan.message
