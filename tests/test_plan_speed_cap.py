"""Plans timed inside the avoiding controller's speed cap (``MotionOptions(speed_cap=True)``).

A probe's plan on the UR10 (no null space): timed at the limits alone it passes where the safety sphere's speed
cap binds, the controller slows there without the acceleration to stay on the path, and E leaves it by
8.6 mm; timed within the cap the same controller tracks it. Checked against independent evidence: E's error
from the Planner's log, the cap at the trajectory's samples from the sphere's own cap (``joint_cap`` of the
distance query there).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import pnskit
from pnskit.avoidance.defaults import terms
from pnskit.avoidance.sphere import SafetySphere
from pnskit.control import Planner
from pnskit.errors import InputError
from pnskit.plan import MotionOptions, Obstacle, time_optimal
from pnskit.plan.motion import plan_motion

QA = np.array([-3.8255827619005984, -2.3915724114937382, -0.6611180593561654, 3.9111516747215855,
               -4.475410066409838, 0.7659178033587599])
QB = np.array([-3.6770731170354605, -1.3738167762798825, -0.7092505020838258, 4.164005199491678,
               -4.96768555713163, 2.816437398580816])
BALL = Obstacle.sphere(0.08127214130870726, [0.2751232163474898, -0.4940137361274692, 1.3729317203080438])


@pytest.fixture(scope="module")
def ur10():
    return pnskit.load_robot("ur10")


def _run(arm, traj):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return Planner(arm, pnskit.PNS(arm, avoid_singularities=True), monitor=None).run(QA, traj)


def test_a_plan_timed_within_the_cap_is_kept_and_one_timed_without_is_not(ur10):
    fast = plan_motion(ur10, QA, QB, [BALL], MotionOptions(seed=7084, time_limit=5.0))
    capped = plan_motion(ur10, QA, QB, [BALL], MotionOptions(seed=7084, time_limit=5.0, speed_cap=True))
    assert fast.success and capped.success
    assert not fast.info["speed_cap"] and capped.info["speed_cap"]
    assert capped.duration > fast.duration  # slower where it passes near the map
    log_fast, log_capped = _run(ur10, fast), _run(ur10, capped)
    assert np.nanmax(log_fast.tracking_error) > 1e-3  # the mechanism: the cap binds, E leaves the plan
    assert np.nanmax(log_capped.tracking_error) <= 1e-3
    assert log_capped.completed and log_capped.t[-1] <= capped.duration + 0.05  # on time: the cap never slowed it
    # the capped timing respects the cap at its samples (the sphere's cap from the distance query there)
    sphere = next(c for c in terms(ur10).constraints if isinstance(c, SafetySphere))
    Q = capped.q[::5]
    caps = sphere.joint_speed_caps(Q, ur10.velocity_limit, 1e-3)
    assert np.isfinite(caps).any()  # it passes within the cap's zone
    assert np.max(np.abs(capped.qdot[::5]) / caps) <= 1.02  # TOPP-RA holds it at its grid points


def test_the_planner_warns_when_an_uncapped_plan_meets_a_capped_solver(ur10):
    traj = plan_motion(ur10, QA, QB, [BALL], MotionOptions(seed=7084, time_limit=5.0))
    with pytest.warns(RuntimeWarning, match="speed_cap=True"):
        Planner(ur10, pnskit.PNS(ur10, avoid_singularities=True), monitor=None).run(QA, traj, 0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # the bare controller has no cap: no warning
        Planner(ur10, pnskit.PNS(ur10), monitor=None).run(QA, traj, 0.01)


def test_a_velocity_cap_is_checked(ur10):
    s = np.array([0.0, 1.0])
    Q = np.vstack([QA, QA + 0.1])
    v, a = ur10.velocity_limit, ur10.acceleration_limit
    with pytest.raises(InputError, match="velocity_cap must return"):
        time_optimal(s, Q, v, a, 1e-3, velocity_cap=lambda X: np.ones((len(X), 2)))
    with pytest.raises(InputError, match="velocity_cap must return"):
        time_optimal(s, Q, v, a, 1e-3, velocity_cap=lambda X: np.zeros(X.shape))
    with pytest.raises(InputError, match="compiled solver"):
        time_optimal(s, Q, v, a, 1e-3, solver="toppra", velocity_cap=lambda X: np.ones(X.shape))
    # a cap of half the speed limit on every joint, on a motion long enough to reach the speed limit: the same
    # path slower, and within the cap
    Q = np.vstack([QA, QA + 1.5])
    full = time_optimal(s, Q, v, a, 1e-3)
    assert np.max(np.abs(full.qdot) / v) > 0.9
    half = time_optimal(s, Q, v, a, 1e-3, velocity_cap=lambda X: np.tile(0.5 * v, (len(X), 1)))
    assert np.max(np.abs(half.qdot) / (0.5 * v)) <= 1.0 + 1e-6
    assert half.duration > full.duration
