"""Seeded random-task fuzz of the safety envelope (issue: commands a real arm can execute).

≥ 500 short runs through the Planner at 1 kHz: starts uniform in the limits, exact members of
every COMPLETE family and Table 1 branch, the home pose, starts inside joint-limit zones; tasks
constant twists up to 0.1 m/s and 0.5 rad/s, lines, circles and pose targets (closed loop);
solvers with and without avoidance, joint limits, configuration control, weights. Every step
of every run: |q̇| ≤ v, |q̈| ≤ a (consecutive logged q̇, the first from rest), q in the limits,
all finite. The oracle is independent of the solver: the log and the arm's limits only. With the
avoidance layer also the safety floors: σ_min/σ_max ≥ 1e-3 on every step of a run that starts
above the guard's bound and d ≥ 0.9 d_circ on every step of a run that starts outside d_safe
(numpy's SVD of Pinocchio's J, the map's distance evaluated cold) — here and on Panda and xArm7.
"""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from oracles import sigma_ratios
from pnskit import PNS, ConfigurationControl, JointLimits, load_arm
from pnskit.avoidance import DEFAULT_D_CIRC, DEFAULT_D_SAFE, DEFAULT_RATIO_MIN, SingularityDistance
from pnskit.control import Circle, Planner, PoseTarget, StraightLine
from pnskit.singularity import COMPLETE, PUBLISHED

ARM = load_arm()
RUNS = 520
STEPS = 60  # 0.06 s at 1 kHz per run: 520 runs stay within the suite's time budget


def _starts(rng, n):
    home = np.zeros(8)
    home[1] = 0.3
    members = [m.sample(1, rng)[0] for m in (*COMPLETE, *PUBLISHED) for _ in range(2)]
    out = []
    for i in range(n):
        kind = i % 4
        if kind == 0:
            q = ARM.random_configuration(rng)
        elif kind == 1:
            q = members[i % len(members)].copy()
        elif kind == 2:
            q = home.copy()
        else:  # inside a joint-limit zone
            q = ARM.random_configuration(rng)
            j = rng.integers(8)
            q[j] = (ARM.lower[j] if rng.random() < 0.5 else ARM.upper[j]) + rng.uniform(-0.05, 0.05) * (
                1 if q[j] < 0 else -1)
        out.append(np.clip(q, ARM.lower, ARM.upper))
    return out


def _task(rng, q0, i):
    M = ARM.placement(q0)
    kind = i % 4
    if kind == 0:
        v = rng.normal(size=3)
        v *= rng.uniform(0.0, 0.1) / np.linalg.norm(v)
        w = rng.normal(size=3)
        w *= rng.uniform(0.0, 0.5) / np.linalg.norm(w)
        xd = np.r_[v, w]
        return (lambda t, xd=xd: xd), STEPS / 1000.0
    if kind == 1:
        return StraightLine(duration=0.06, start=M, end=M.translation + rng.normal(size=3) * 0.01, gain=20.0,
                            profile="constant"), None
    if kind == 2:
        return Circle(duration=0.06, start=M, centre=M.translation + rng.normal(size=3) * 0.02, gain=20.0), None
    goal = ARM.placement(np.clip(q0 + rng.normal(size=8) * 0.1, ARM.lower, ARM.upper))
    return PoseTarget(duration=0.06, goal=goal, gain=5.0), None


def _solver(rng, i, q0):
    kind = i % 5
    if kind == 0:
        return PNS(ARM)
    if kind == 1:
        return PNS(ARM, avoid_singularities=True)
    if kind == 2:
        return PNS(ARM, constraints=[JointLimits(ARM, zone=0.1)], avoid_singularities=True)
    if kind == 3:
        return PNS(ARM, preferences=[ConfigurationControl(ARM, q_pref=ARM.neutral(), gain=0.5)],
                   constraints=[JointLimits(ARM, zone=0.2)], weights=rng.uniform(0.3, 3.0, 8))
    return PNS(ARM, avoid_singularities=True, weights=rng.uniform(0.3, 3.0, 8),
               preferences=[ConfigurationControl(ARM, q_pref=q0, gain=1.0)])


def _check_arm(arm, log, dt=1e-3):
    v, a = arm.velocity_limit, arm.acceleration_limit
    assert np.isfinite(log.q).all() and np.isfinite(log.qdot).all()
    assert np.all(np.abs(log.qdot) <= v * (1 + 1e-12) + 1e-15)
    qdd = np.diff(np.vstack([np.zeros(arm.nq), log.qdot]), axis=0) / dt  # from rest, consecutive q̇
    assert np.all(np.abs(qdd) <= a * (1 + 1e-9) + 1e-9)
    q_next = log.q + dt * log.qdot
    assert np.all(q_next >= arm.lower - 1e-12) and np.all(q_next <= arm.upper + 1e-12)


def _check(log, dt=1e-3):
    _check_arm(ARM, log, dt)


def _check_safety(arm, log, distance, avoid: bool, counts: dict) -> None:
    """With the avoidance layer: σ_min/σ_max ≥ 1e-3 on every step of a run that starts above the
    guard's bound, d ≥ 0.9 d_circ on every step of a run that starts outside d_safe (oracles: numpy's
    SVD, the map's distance evaluated cold on the logged q)."""
    if not avoid:
        return
    r = sigma_ratios(arm, log.q, arm.end_frame)
    if r[0] >= DEFAULT_RATIO_MIN:
        assert r.min() >= 1e-3, r.min()
        counts["ratio"] += 1
    d = distance(log.q)
    if d[0] > DEFAULT_D_SAFE:
        assert d.min() >= 0.9 * DEFAULT_D_CIRC, d.min()
        counts["distance"] += 1


@pytest.mark.parametrize("chunk", range(4))
def test_envelope_holds_on_random_tasks(chunk):
    rng = np.random.default_rng(1000 + chunk)
    n = RUNS // 4
    exact = total = 0
    sd = SingularityDistance()
    counts = {"ratio": 0, "distance": 0}
    for i, q0 in enumerate(_starts(rng, n)):
        twist, duration = _task(rng, q0, i)
        solver = _solver(rng, i, q0)
        log = Planner(ARM, solver, monitor=None, max_delay=0.0).run(q0, twist, duration=duration)
        _check(log)
        _check_safety(ARM, log, lambda Q: sd.nearest_batch(Q)[1], i % 5 in (1, 2, 4), counts)
        if i % 4 in (0, 3):  # regular starts; on the singular ones (kinds 1, 2) eq. 13 trades accuracy by design
            exact += int(np.sum(log.task_error <= 1e-6))
            total += len(log)
    # The path is kept (at the reported scale) on almost every step from a regular start. (This was
    # "> 0.5 of all steps", which only restated that half the starts are singular: 0.50 with LAPACK's
    # SVD, 0.496 with the compiled one, whose null-space basis at σ = 0 is another valid choice.)
    assert exact / total > 0.9
    assert counts["ratio"] >= 25 and counts["distance"] >= 10, counts  # the safety checks did run


@pytest.mark.parametrize("name", ["panda", "xarm7"])
def test_envelope_and_safety_hold_on_random_tasks_of_other_arms(name, singular_map):
    """The same fuzz on Panda and xArm7 with their maps (the default avoidance layer): starts
    uniform in the limits and just off the map, constant twists up to 0.1 m/s and 0.5 rad/s, 0.2 s
    at 1 kHz; the envelope on every step, and the safety floors of :func:`_check_safety`."""
    arm, m = singular_map(name)
    rng = np.random.default_rng(5)
    counts = {"ratio": 0, "distance": 0}
    for i in range(60):
        q0 = arm.random_configuration(rng)
        if i % 3 == 0:  # near the map: a member moved out along its normal
            _, d, dS = m.distance(q0)
            if np.isfinite(d):
                q0 = np.clip(q0 + (d - rng.uniform(0.05, 0.5)) * dS, arm.lower, arm.upper)
        v, w = rng.normal(size=3), rng.normal(size=3)
        xd = np.r_[v * rng.uniform(0.0, 0.1) / np.linalg.norm(v), w * rng.uniform(0.0, 0.5) / np.linalg.norm(w)]
        solver = pnskit.PNS(arm, avoid_singularities=True, avoidance_options={"manifolds": m})
        log = Planner(arm, solver, monitor=None).run(q0, lambda t, xd=xd: xd, duration=0.2)
        _check_arm(arm, log)
        _check_safety(arm, log, lambda Q: m.distance_batch(Q)[1], True, counts)
    assert counts["ratio"] >= 30 and counts["distance"] >= 5, counts


def test_a_start_outside_the_limits_is_a_clear_error():
    q = ARM.neutral()
    q[4] = 3.0  # EL beyond +150°
    with pytest.raises(ValueError, match="EL=3"):
        Planner(ARM, PNS(ARM)).run(q, lambda t: np.zeros(6), duration=0.01)


def test_log_load_of_a_non_log_names_the_file(tmp_path):
    from pnskit.control import Log

    bad = tmp_path / "notes.npz"
    bad.write_text("not a log")
    with pytest.raises(ValueError, match="notes.npz"):
        Log.load(bad)


def test_avoidance_with_the_envelope_keeps_d_and_the_ratio_on_random_approaches():
    """Lines of E built by integrating the pseudo-inverse backwards from a random member of each
    COMPLETE family (so the paper's method provably walks into it at T/2): with the default
    avoidance, runs that start outside d_safe keep min d ≥ 0.9 d_circ and σ_min/σ_max ≥ r_min
    (to 1e-3), inside the envelope."""
    from pnskit.avoidance import DEFAULT_D_CIRC, DEFAULT_D_SAFE, DEFAULT_RATIO_MIN, SingularityDistance
    from pnskit.scenarios import straight_line_through

    sd = SingularityDistance()
    rng = np.random.default_rng(7)
    runs = approached = 0
    for fam in COMPLETE:
        for _ in range(15):
            p = fam.sample(1, rng)[0]
            free = [i for i in range(8) if i not in set(getattr(fam, "subspace_indices", range(8)))]
            p[free] = rng.uniform(ARM.lower[free] + 0.3, ARM.upper[free] - 0.3)
            p[1] = 0.3
            sv = ARM.singular_values(p)
            if not (sv[-1] < 1e-9 * sv[0] and np.all(p > ARM.lower + 0.1) and np.all(p < ARM.upper - 0.1)):
                continue  # still a member (numerically singular) and inside the limits
            U, sv, _ = np.linalg.svd(ARM.jacobian(p))
            L = U[:3, sv < 1e-9 * sv[0]]  # linear parts of the lost directions
            d = rng.normal(size=3)
            d -= L @ np.linalg.lstsq(L, d, rcond=None)[0] if L.size else 0.0
            try:
                q0, line = straight_line_through(ARM, p, d, speed=0.1, duration=4.0)
            except ValueError:
                continue  # the start leaves the limits
            if sd(q0)[1] > DEFAULT_D_SAFE:
                break
        else:
            continue
        line.gain = 20.0
        # The reference run of the paper's method at 250 Hz (it only has to show the approach);
        # the checked run at the control rate of the issue, 1 kHz (at 4 ms the sphere overshoots
        # d_circ near the relation families: 0.082 rad measured on W90).
        plain = Planner(ARM, PNS.paper(ARM), monitor=sd, rate=250.0).run(q0, line)
        approached += int(plain.distance.min() < DEFAULT_D_CIRC)
        log = Planner(ARM, PNS(ARM, avoid_singularities=True), monitor=sd,
                      max_delay=2.0).run(q0, line)
        _check(log)
        assert log.distance.min() >= 0.9 * DEFAULT_D_CIRC, fam.name
        assert log.sigma_ratio.min() >= DEFAULT_RATIO_MIN * (1 - 1e-3), fam.name
        runs += 1
    assert runs >= len(COMPLETE) // 2
    assert approached >= 0.7 * runs  # the approaches are real: the paper's method crosses d_circ
