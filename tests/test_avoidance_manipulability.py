"""Analytic ∂J/∂q (Pinocchio's kinematic Hessian) and manipulability gradients vs central differences;
the manipulability preference on the RTR⁶ arm and on Panda (no analytic map)."""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from pnskit import PNS
from pnskit.avoidance import (
    ManipulabilityGradient,
    jacobian_derivatives,
    log_det_gradient,
    manipulability_gradient,
    sigma_min_gradient,
    singularity_avoidance,
)
from pnskit.state import ArmState

PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
#: A Panda configuration close to a singularity (σ_min ≈ 6e-4) where the one-dimensional
#: null space is not orthogonal to the manipulability gradient.
PANDA_NEAR_SINGULAR = np.array([-0.95, -1.3, 2.06, -0.41, 1.54, 2.56, 0.16])



@pytest.fixture(scope="module")
def panda():
    try:
        from pnskit.robots import load_robot  # fingers locked there
    except ImportError:
        load_robot = None
    if load_robot is not None:
        return load_robot("panda")
    from example_robot_data.robots_loader import PandaLoader

    return pnskit.load_arm(PandaLoader().df_path, locked_joints=PANDA_FINGERS, end_frame="panda_hand_tcp")


def _fd_jacobian(arm, q, frame, h=1e-6):
    return np.stack([(arm.jacobian(q + h * e, frame) - arm.jacobian(q - h * e, frame)) / (2 * h) for e in np.eye(arm.nq)])


def _configs(arm, n, seed):
    return arm.random_configuration(seed, n)


@pytest.mark.parametrize("which", ["rtr6", "panda"])
def test_jacobian_derivatives_match_central_differences(which, arm, panda):
    a = arm if which == "rtr6" else panda
    for frame in {a.end_frame, a.frame_names[-1]}:
        for q in _configs(a, 4, 0):
            J, dJ = jacobian_derivatives(a, q, frame)
            np.testing.assert_allclose(J, a.jacobian(q, frame), atol=1e-14)
            fd = _fd_jacobian(a, q, frame)
            assert np.abs(dJ - fd).max() <= 1e-6 * max(1.0, np.abs(fd).max())


@pytest.mark.parametrize("which", ["rtr6", "panda"])
@pytest.mark.parametrize("measure", ["logdet", "sigma_min"])
def test_gradients_match_central_differences(which, measure, arm, panda):
    a = arm if which == "rtr6" else panda
    h = 1e-6
    for q in _configs(a, 5, 1):
        val, g = manipulability_gradient(a, q, measure)
        fd = np.array(
            [
                (manipulability_gradient(a, q + h * e, measure)[0] - manipulability_gradient(a, q - h * e, measure)[0]) / (2 * h)
                for e in np.eye(a.nq)
            ]
        )
        assert np.abs(g - fd).max() <= 1e-6 * np.abs(fd).max()
        s = a.singular_values(q)
        if measure == "logdet":
            assert val == pytest.approx(2 * np.sum(np.log(s)), rel=1e-12)
        else:
            assert val == pytest.approx(s[-1], rel=1e-12)


def test_log_det_undefined_at_rank_loss_sigma_min_still_works(arm):
    q = np.array([0.2, 0.3, 0.0, 0.0, 0.0, 0.4, 1.0, 0.2])  # on L2
    J, dJ = jacobian_derivatives(arm, q)
    with pytest.raises(ValueError, match="rank deficient"):
        log_det_gradient(J, dJ)
    s, g = sigma_min_gradient(J, dJ)
    assert s < 1e-12 and np.isfinite(g).all()
    # the preference falls back to the σ_min direction there: finite, nonzero
    v = ManipulabilityGradient(arm, sigma_safe=0.2)(q)
    assert np.isfinite(v).all() and np.linalg.norm(v) > 0


def test_preference_raises_sigma_min_on_rtr6_near_L2(arm):
    pref = ManipulabilityGradient(arm, sigma_safe=0.2, gain=0.5)
    q = np.array([0.2, 0.3, 0.05, 0.04, 0.03, 0.4, 1.0, 0.2])
    s0 = arm.singular_values(q)[-1]
    v = pref(q)
    st = ArmState.of(arm, q)
    np.testing.assert_array_equal(pref.velocity(st), v)
    smin = st.diagnostics["manipulability_gradient.sigma_min"]  # reported per step, not kept on the object
    assert smin == pytest.approx(s0, rel=1e-12)
    assert np.linalg.norm(v) == pytest.approx(0.5 * (1 - smin / 0.2) ** 2, rel=1e-12)
    h = 1e-4 / np.linalg.norm(v)
    assert arm.singular_values(q + h * v)[-1] > s0
    # outside the activation band: zero
    assert np.all(ManipulabilityGradient(arm, sigma_safe=1e-6)(q) == 0)


def test_panda_self_motion_moves_away_from_the_singularity(panda, monkeypatch):
    """Zero twist of the hand: the PNS null-space motion along the preference raises σ_min
    monotonically while the hand stays put (the fallback when an arm has no map)."""
    import pnskit.avoidance.defaults as defaults

    monkeypatch.setattr(defaults, "map_for_arm", lambda arm, **kw: None)
    prefs, cons = singularity_avoidance(panda)
    assert isinstance(prefs[0], ManipulabilityGradient)
    assert [type(c).__name__ for c in cons] == ["ConditioningGuard"]  # the σ-guard works on any arm
    pref = ManipulabilityGradient(panda, sigma_safe=0.1, gain=0.5)
    solver = PNS(panda, preferences=[pref], frame=panda.end_frame)
    q = PANDA_NEAR_SINGULAR.copy()
    M0 = panda.placement(q)
    sig = [panda.singular_values(q)[-1]]
    for _ in range(10):
        for _ in range(100):
            q = q + 1e-3 * solver.step(q, np.zeros(6)).qdot
        sig.append(panda.singular_values(q)[-1])
    assert np.all(np.diff(sig) > 0)
    assert sig[-1] > 2 * sig[0]
    M = panda.placement(q)
    assert np.linalg.norm(M.translation - M0.translation) < 1e-5
    assert np.linalg.norm(pinlog(M.rotation @ M0.rotation.T)) < 1e-5


def pinlog(R):
    import pinocchio as pin

    return pin.log3(R)


def test_bad_parameters(arm):
    with pytest.raises(ValueError):
        ManipulabilityGradient(arm, measure="trace")
    with pytest.raises(ValueError):
        ManipulabilityGradient(arm, gain=0)
    with pytest.raises(ValueError):
        manipulability_gradient(arm, np.full(8, np.nan))
    with pytest.raises(ValueError):
        manipulability_gradient(arm, np.zeros(8), measure="x")
