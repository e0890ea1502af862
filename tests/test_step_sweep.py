"""A sweep of the control step over constant twists from singular starts (issue 21, defect 1).

The compiled step once raised ``ZeroDivisionError`` leaving the home pose (the dual active-set
QP divided by ``nᵀz = 0`` for a row whose normal lay, to rounding, in the span of the active
ones; :func:`pnskit.kernel.qp._in_active_span`). Here, from the home pose and one member of
every Table 1 family of the bundled arm (all singular: σ_min/σ_max ≈ 0, checked by numpy's SVD of
Pinocchio's J), E is commanded along 64 directions (8 azimuths × 8 elevations, both signs of z) at
5 cm/s through the :class:`~pnskit.control.Planner` with the default controller
``PNS(arm, avoid_singularities=True)``. Every run: no exception, every command finite and inside
the envelope (|q̇| ≤ v, |q̈| ≤ a from rest, q + q̇ dt in the limits: the log and the arm's limits
only), and E — Pinocchio's FK of every logged q and of the last one commanded — within 5 mm of
the straight segment of the constant twist.

Durations (the suite's budget; one tick costs ~0.5 ms of CPU at these starts, where the step QP
relaxes rows): the reproduction crashed at tick 139 (0.139 s at 1 kHz), so the home pose runs for
0.15 s (151 ticks, past it) in every direction; the ten family members run for 0.04 s (41 ticks:
the first ticks off a singular start are where the QP meets the most degenerate active sets).
≈ 64 · 151 + 640 · 41 ≈ 36 000 ticks, ~18 s single core. ``max_delay=0``: a run ends at its
nominal duration even where the task scale (and so the reference's time) lags.
"""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from oracles import positions, sigma_ratios
from pnskit.control import Planner
from pnskit.control.reference import ConstantTwist
from pnskit.singularity import PUBLISHED

ARM = pnskit.load_arm()
HOME = np.r_[0.0, 0.3, np.zeros(6)]
SPEED = 0.05  # [m/s]
PATH_TOL = 5e-3  # [m]
HOME_DURATION = 0.15  # [s]: past tick 139, where the reproduction crashed
MEMBER_DURATION = 0.04  # [s]


def _directions() -> np.ndarray:
    """64 unit vectors: azimuths kπ/4, elevations ±0.25, ±0.5, ±0.9, ±1.3 rad (the reproduction's
    direction, azimuth π/4 and elevation −0.5, among them)."""
    out = []
    for e in (-1.3, -0.9, -0.5, -0.25, 0.25, 0.5, 0.9, 1.3):
        for k in range(8):
            a = k * np.pi / 4
            out.append([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)])
    return np.array(out)


def _member(family, rng) -> np.ndarray:
    """A member of ``family`` inside the joint limits (seeded draws until one is)."""
    for _ in range(200):
        q = family.sample(1, rng)[0]
        if np.all(q >= ARM.lower) and np.all(q <= ARM.upper):
            return q
    raise AssertionError(f"no member of {family.name} inside the limits in 200 draws")


def _check(log, p0: np.ndarray, v: np.ndarray, duration: float, dt: float = 1e-3) -> float:
    """The envelope on every command and E's largest distance [m] from the twist's segment."""
    vmax, amax = ARM.velocity_limit, ARM.acceleration_limit
    assert np.isfinite(log.q).all() and np.isfinite(log.qdot).all()
    assert np.all(np.abs(log.qdot) <= vmax * (1 + 1e-12) + 1e-15)
    qdd = np.diff(np.vstack([np.zeros(ARM.nq), log.qdot]), axis=0) / dt  # from rest, consecutive q̇
    assert np.all(np.abs(qdd) <= amax * (1 + 1e-9) + 1e-9)
    q_next = log.q + dt * log.qdot
    assert np.all(q_next >= ARM.lower - 1e-12) and np.all(q_next <= ARM.upper + 1e-12)
    P = positions(ARM, np.vstack([log.q, q_next[-1:]]), ARM.end_frame) - p0
    length = float(np.linalg.norm(v)) * duration
    u = v / np.linalg.norm(v)
    along = np.clip(P @ u, 0.0, length)
    return float(np.max(np.linalg.norm(P - np.outer(along, u), axis=1)))


def _sweep(q0: np.ndarray, duration: float) -> float:
    """Every direction from q0; returns the largest distance from the path [m]."""
    planner = Planner(ARM, pnskit.PNS(ARM, avoid_singularities=True), monitor=None, max_delay=0.0)
    M0 = ARM.placement(q0)
    worst = 0.0
    for d in _directions():
        v = SPEED * d
        ref = ConstantTwist(start=M0, twist_value=np.r_[v, 0.0, 0.0, 0.0], duration=duration)
        log = planner.run(q0, ref)
        assert len(log) == int(round(duration * 1e3)) + 1
        worst = max(worst, _check(log, M0.translation, v, duration))
    return worst


def test_the_reproduction_of_issue_21_runs_and_keeps_the_path():
    """The issue's own run (1 s, the default delay): it raised ZeroDivisionError at tick 139."""
    a = np.pi / 4
    v = SPEED * np.array([np.cos(a) * np.cos(0.5), np.sin(a) * np.cos(0.5), -np.sin(0.5)])
    M0 = ARM.placement(HOME)
    ref = ConstantTwist(start=M0, twist_value=np.r_[v, 0, 0, 0], duration=1.0)
    log = Planner(ARM, pnskit.PNS(ARM, avoid_singularities=True)).run(HOME, ref, 1.0)
    assert len(log) > 139
    assert _check(log, M0.translation, v, 1.0) <= PATH_TOL


def test_sweep_from_the_home_pose():
    assert sigma_ratios(ARM, HOME[None])[0] < 1e-8  # the home pose is singular
    assert _sweep(HOME, HOME_DURATION) <= PATH_TOL


@pytest.mark.parametrize("family", PUBLISHED, ids=lambda f: f.name)
def test_sweep_from_a_member_of_each_table1_family(family):
    rng = np.random.default_rng(2100 + PUBLISHED.index(family))
    q0 = _member(family, rng)
    assert sigma_ratios(ARM, q0[None])[0] < 1e-8, family.name  # on the family (numpy SVD of Pinocchio's J)
    assert _sweep(q0, MEMBER_DURATION) <= PATH_TOL
