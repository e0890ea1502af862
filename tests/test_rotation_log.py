"""The compiled log: SO(3) → so(3) of a reference's orientation feedback (``pnskit.kernel.rotation``).

Against the exact axis–angle a rotation was made from (Pinocchio's ``exp3``) and against Pinocchio's own
``log3``, on seeded rotations of every branch: generic angles, θ below the series' 10⁻⁵ rad, θ within 10⁻⁷
of π and the exact identity and half-turns (no division by zero, no NaN).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from pnskit.kernel.rotation import log3_row_major


def _log(R: np.ndarray) -> np.ndarray:
    return np.array(log3_row_major(np.ascontiguousarray(R).reshape(9)))


@pytest.mark.parametrize("low, high", [(0.0, 1e-5), (1e-5, 2.6), (2.6, math.pi - 1e-7), (math.pi - 1e-7, math.pi)])
def test_log_is_the_axis_angle_the_rotation_was_made_from(low, high):
    rng = np.random.default_rng(7)
    worst_exact = worst_pin = 0.0
    for _ in range(2000):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        theta = rng.uniform(low, high)
        R = pin.exp3(theta * axis)
        w = _log(R)
        # near π the axis' sign is the rotation's own (θ a and −θ a are one rotation there)
        exact = min(np.linalg.norm(w - theta * axis), np.linalg.norm(w + theta * axis)) if theta > 3.0 else \
            np.linalg.norm(w - theta * axis)
        worst_exact = max(worst_exact, exact / max(theta, 1e-300))
        if theta > 1e-12:
            worst_pin = max(worst_pin, np.linalg.norm(pin.exp3(w) - R))
    # relative to θ; near π the axis is conditioned as 1/(π − θ): R's rounding alone moves it by ~1e-9
    assert worst_exact < (1e-13 if high < 3.0 else 1e-6)
    assert worst_pin < 1e-14  # exp(log R) = R


def test_log_agrees_with_pinocchio_and_meets_no_zero_division():
    rng = np.random.default_rng(8)
    for _ in range(2000):
        R = pin.exp3(rng.normal(size=3) * rng.uniform(0.0, 1.0))
        assert np.allclose(_log(R), pin.log3(R), rtol=0.0, atol=1e-12)
    assert np.array_equal(_log(np.eye(3)), np.zeros(3))
    for axis in np.eye(3):
        half_turn = pin.exp3(math.pi * axis)
        w = _log(half_turn)
        assert np.all(np.isfinite(w)) and abs(np.linalg.norm(w) - math.pi) < 1e-12
        assert np.allclose(np.abs(w), math.pi * axis, atol=1e-7)


def test_a_matrix_that_is_not_a_rotation_gives_zero_not_a_division_by_zero():
    """θ ≥ 10⁻⁵ with sin θ = 0 (the zero matrix: c = −1/2), and no positive diagonal near π (−I): numba would
    raise ZeroDivisionError or a domain error where numpy would not."""
    for E in (np.zeros((3, 3)), -np.eye(3), np.diag([-1.0, -1.0, -1.5])):
        assert np.array_equal(_log(E), np.zeros(3))
