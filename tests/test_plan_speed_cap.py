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


# A Cartesian path (plan_path) on the UR10 from a start 0.41 rad from its map (a seeded probe's case): timed at
# the limits alone, E leaves it by 1.5 mm where the cap binds; timed within the cap, the same controller keeps it.
Q0_PATH = np.array([4.50104840739303, -2.82685854675813, -0.4589862715014652, 1.5748422584397037,
                    -0.40970922138304466, -0.3072543659031508])
DP_PATH = np.array([0.021143521861575653, -0.06422445133135003, -0.18639356472241375])
DW_PATH = np.array([0.32388359519240434, -0.2093910180330105, -0.07045246207879531])


def test_a_cartesian_path_timed_within_the_cap_is_kept(ur10):
    import pinocchio as pin

    from pnskit.plan import PathOptions, plan_path

    M = ur10.placement(Q0_PATH)
    poses = [M, pin.SE3(M.rotation @ pin.exp3(DW_PATH), M.translation + DP_PATH)]
    fast = plan_path(ur10, Q0_PATH, poses, options=PathOptions(seed=137))
    capped = plan_path(ur10, Q0_PATH, poses, options=PathOptions(seed=137, speed_cap=True))
    assert fast.success and capped.success
    assert not fast.info["speed_cap"] and capped.info["speed_cap"]
    assert capped.duration > fast.duration
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        runs = [Planner(ur10, pnskit.PNS(ur10, avoid_singularities=True), monitor=None).run(Q0_PATH, t)
                for t in (fast, capped)]
    assert np.nanmax(runs[0].tracking_error) > 1e-3  # the cap binds: E leaves the path timed without it
    assert np.nanmax(runs[1].tracking_error) <= 1e-3
    assert runs[1].completed and runs[1].t[-1] <= capped.duration + 0.05
    sphere = next(c for c in terms(ur10).constraints if isinstance(c, SafetySphere))
    caps = sphere.joint_speed_caps(capped.q[::5], ur10.velocity_limit, 1e-3)
    assert np.isfinite(caps).any()
    assert np.max(np.abs(capped.qdot[::5]) / caps) <= 1.02
    with pytest.warns(RuntimeWarning, match="speed_cap=True"):  # the default plan, run by the capped solver
        Planner(ur10, pnskit.PNS(ur10, avoid_singularities=True), monitor=None).run(Q0_PATH, fast, 0.01)


def test_path_options_check_speed_cap():
    from pnskit.plan import PathOptions

    with pytest.raises(InputError, match="speed_cap must be True or False"):
        PathOptions(speed_cap="yes")


def test_time_path_keeps_the_cap_in_its_conservative_fallback(ur10, monkeypatch):
    from pnskit.plan import timing
    from pnskit.plan.timing import TimingError, time_path

    s = np.array([0.0, 1.0])
    Q = np.vstack([QA, QA + 1.5])
    v, a = ur10.velocity_limit, ur10.acceleration_limit
    cap = np.linspace(0.3, 0.6, len(v)) * v

    def half(X):
        return np.tile(cap, (len(X), 1))

    with pytest.raises(InputError, match="compiled solver"):
        time_path(s, Q, v, a, 1e-3, solver="toppra", velocity_cap=half)
    free = time_path(s, Q, v, a, 1e-3)
    assert np.max(np.abs(free.qdot) / cap) > 1.2  # the cap matters on this motion

    def fails(*args, **kwargs):
        raise TimingError("forced")

    monkeypatch.setattr(timing, "time_optimal", fails)  # TOPP-RA fails: the conservative trapezoid times it
    slow = time_path(s, Q, v, a, 1e-3, velocity_cap=half)
    assert slow.method.startswith("conservative")
    assert np.max(np.abs(slow.qdot) / cap) <= 1.0 + 1e-9
