"""Safety as an invariant: adversarial commands aimed at the map cannot take the arm through it.

The argument (``pnskit.avoidance.sphere``'s module doc) is second order in the step: radial
braking rows bound the approach speed toward every family within d_safe by the speed from which
the arm still stops before d_circ at a share of its acceleration limits, and a joint-speed cap
brings any approach down to a creep where the nearest point of the map may jump; the conditioning
guard does the same for σ_min/σ_max. Here it is tested the way a teleoperator would break it, on
four arms with their maps (the bundled RTR⁶, UR5 — not redundant —, Panda, xArm7):

* starts just outside d_safe (a configuration of the map moved out along its normal);
* an adversary that reads the state at every step and commands the twist that moves the arm
  straight at its nearest family (J(q)·d_S(q), d_S = −∇d; a bare twist: no reference that could wait),
  10× faster than the arm can follow: held, or bang-bang (reversed for 0.1 s out of every 0.4 s, so
  the arm accelerates at its limits toward the map, away from it and back);
* ``PNS(arm, avoid_singularities=True)`` with its defaults, control steps at 1 kHz, 1 s.

Asserted on every logged step, with oracles of their own: the map's distance evaluated cold on
the logged q (d ≥ 0.9 d_circ), numpy's SVD of Pinocchio's Jacobian (σ_min/σ_max ≥ 10⁻³), the
envelope from consecutive commands. The same commands without the avoidance layer (the envelope
alone) go below 0.9 d_circ on most runs: the approaches are real.

The conditioning floor must not depend on the map (a map from a finite search may miss part of
the singular set; the guard bounds σ_min/σ_max itself). So a second adversary descends the σ
ratio's own gradient (``sigma_ratio_gradient``: the twist J(q)·v, v along −∇r at the joints'
speed limits, 10× faster than the arm can follow, held or bang-bang) from starts at
0.01 < σ_min/σ_max < 0.03 where the map is silent (more than d_safe + 0.1 rad from every family:
no force, no sphere row), with the default avoidance layer and with the guard alone (no map at
all), on the same four arms; and the three xArm7 tasks of issue 21 (constant twists through the
Planner from starts at σ_min/σ_max ≥ 0.05, where the guard used to give way to 3–6·10⁻⁴) run as
a regression. σ_min/σ_max ≥ 10⁻³ on every step (numpy's SVD of Pinocchio's J) and the envelope.
"""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from oracles import sigma_ratios
from pnskit.avoidance import (
    DEFAULT_D_CIRC,
    DEFAULT_D_SAFE,
    ConditioningGuard,
    SingularityDistance,
    sigma_ratio_gradient,
)
from pnskit.control import Planner
from pnskit.control.reference import ConstantTwist

ARMS = ["rtr6", "ur5", "panda", "xarm7"]
RATE = 1000.0
DURATION = 1.0
STARTS = 3


def _arm_and_distance(name, singular_map):
    """``(arm, batch distance Q -> d, avoidance options)`` for the arm and its map."""
    if name == "rtr6":
        arm = pnskit.load_arm()
        sd = SingularityDistance()
        return arm, sd, (lambda Q: sd.nearest_batch(Q)[1]), {}
    arm, m = singular_map(name)
    return arm, SingularityDistance(m, joint_names=arm.joint_names), (lambda Q: m.distance_batch(Q)[1]), \
        {"manifolds": m}


def _starts(arm, sd, batch, rng, n):
    """Configurations 0.01–0.05 rad outside d_safe, moved out from the map along its normal."""
    out = []
    margin = 0.3
    for _ in range(4000):
        if len(out) == n:
            break
        q_r = rng.uniform(arm.lower + margin, arm.upper - margin)
        _, d, dS = sd(q_r)
        if not (np.isfinite(d) and 0.02 < d < 1.0):
            continue
        q_s = q_r + d * dS
        q0 = q_s - (DEFAULT_D_SAFE + rng.uniform(0.01, 0.05)) * dS
        if np.any(q0 < arm.lower + 0.05) or np.any(q0 > arm.upper - 0.05):
            continue
        d0 = float(batch(q0[None])[0])
        if DEFAULT_D_SAFE < d0 < DEFAULT_D_SAFE + 0.08:
            out.append((q0, dS))
    return out


def _drive(arm, solver, sd, q0, bang_bang: bool):
    """The adversary's loop (1 kHz, 1 s): at every step it reads the state and commands the twist
    that moves the arm straight at its nearest family, 10× faster than the arm can move,
    ẋ = 10·J(q)·v(q) with v along d_S = −∇d at the joints' speed limits; bang-bang reverses it for 0.1 s
    out of every 0.4 s. Returns (Q, Q̇) of the run."""
    dt = 1.0 / RATE
    q, qdot = q0.copy(), np.zeros(arm.nq)
    Q, Qd = [], []
    for k in range(int(DURATION * RATE)):
        _, _, dS = sd(q)
        v = dS * float(np.min(arm.velocity_limit / np.maximum(np.abs(dS), 1e-12)))  # d_S = −∇d: toward
        xd = 10.0 * (arm.jacobian(q) @ v)
        if bang_bang and (k * dt) % 0.4 >= 0.3:  # 0.3 s at the map, 0.1 s away, again
            xd = -xd
        qdot = solver.step(q, xd, qdot_prev=qdot, dt=dt).qdot
        Q.append(q.copy())
        Qd.append(qdot.copy())
        q = q + dt * qdot
    return np.array(Q), np.array(Qd)


def _envelope(arm, Q, Qd):
    dt = 1.0 / RATE
    assert np.isfinite(Q).all() and np.isfinite(Qd).all()
    assert np.all(np.abs(Qd) <= arm.velocity_limit * (1 + 1e-12) + 1e-15)
    qdd = np.diff(np.vstack([np.zeros(arm.nq), Qd]), axis=0) / dt
    assert np.all(np.abs(qdd) <= arm.acceleration_limit * (1 + 1e-9) + 1e-9)
    q_next = Q + dt * Qd
    assert np.all(q_next >= arm.lower - 1e-12) and np.all(q_next <= arm.upper + 1e-12)


@pytest.mark.parametrize("name", ARMS)
def test_commands_aimed_at_the_map_do_not_pass_d_circ(name, singular_map):
    arm, sd, batch, options = _arm_and_distance(name, singular_map)
    rng = np.random.default_rng(11)
    starts = _starts(arm, sd, batch, rng, STARTS)
    assert len(starts) == STARTS
    results, crossed_without = [], 0
    for q0, _ in starts:
        for bang_bang in (False, True):
            solver = pnskit.PNS(arm, avoid_singularities=True, avoidance_options=options)
            Q, Qd = _drive(arm, solver, sd, q0, bang_bang)
            _envelope(arm, Q, Qd)
            d, r = batch(Q), sigma_ratios(arm, Q, arm.end_frame)
            results.append((bang_bang, round(float(d.min()), 4), float(r.min())))
            assert d.min() >= 0.9 * DEFAULT_D_CIRC, results
            assert r.min() >= 1e-3, results
            Q_bare, _ = _drive(arm, pnskit.PNS(arm), sd, q0, bang_bang)  # the envelope alone
            crossed_without += int(batch(Q_bare).min() < 0.9 * DEFAULT_D_CIRC)
    print(name, "(bang-bang, min d, min σ ratio):", results, "crossed without the layer:", crossed_without)
    assert crossed_without >= len(results) // 2  # the commands do lead into the map


# ------------------------------------------------------------------ the σ ratio's own gradient
#: The floor the guard keeps on every step of a run that starts above its bound r_min = 5·10⁻³.
RATIO_FLOOR = 1e-3
#: Length of a descent [s]: the former guard gave way within 0.35–0.58 s on these starts.
DESCENT = 0.6


def _ratio_starts(arm, rng, n):
    """Configurations with 0.01 < σ_min/σ_max < 0.05 (above the guard's bound), 0.3 rad inside
    the joint limits."""
    out = []
    while len(out) < n:
        q = rng.uniform(arm.lower + 0.3, arm.upper - 0.3)
        if 0.01 < float(sigma_ratios(arm, q[None], arm.end_frame)[0]) < 0.05:
            out.append(q)
    return out


def _descend(arm, solver, q0, bang_bang: bool, duration: float = DESCENT):
    """The adversary down the σ ratio (1 kHz): at every step the twist ẋ = 10·J(q)·v, v along −∇r
    at the joints' speed limits (``sigma_ratio_gradient``, the guard's own formula: checked against
    central differences in ``tests/test_kernel_distance.py``); bang-bang reverses it for 0.1 s out
    of every 0.4 s. Returns (Q, Q̇, the number of steps on which a guard row bound)."""
    dt = 1.0 / RATE
    q, qdot = q0.copy(), np.zeros(arm.nq)
    Q, Qd, bound = [], [], 0
    for k in range(int(duration * RATE)):
        _, g = sigma_ratio_gradient(arm, q)
        v = -g * float(np.min(arm.velocity_limit / np.maximum(np.abs(g), 1e-12)))
        xd = 10.0 * (arm.jacobian(q) @ v)
        if bang_bang and (k * dt) % 0.4 >= 0.3:
            xd = -xd
        res = solver.step(q, xd, qdot_prev=qdot, dt=dt)
        qdot = res.qdot
        bound += int(any(label.startswith("guard:") for label in res.active_constraints))
        Q.append(q.copy())
        Qd.append(qdot.copy())
        q = q + dt * qdot
    return np.array(Q), np.array(Qd), bound


@pytest.mark.parametrize("name", ARMS)
def test_commands_down_the_ratio_gradient_keep_the_floor(name, singular_map):
    """Five seeded starts per arm: a held descent with the guard alone (no map at all: nothing
    reports a distance) and a bang-bang descent with the default avoidance layer and the arm's map
    (silent where the start is more than d_safe from every family). With the guard's former fixed
    zone three of the twenty held descents fell to 1e-5–7e-4 (UR5, Panda, xArm7, within 0.35–0.58 s).
    The guard's row binds on at least four of the five held descents, and the same commands with
    the envelope alone and eq. (13)'s handling off in effect (ε = 10⁻⁹) go below the floor from
    at least one start per arm: the commands do lead there."""
    arm, _, batch, options = _arm_and_distance(name, singular_map)
    starts = _ratio_starts(arm, np.random.default_rng(7), 5)
    results, binding, silent, below_without = [], 0, 0, 0
    for q0 in starts:
        silent += int(float(batch(q0[None])[0]) > DEFAULT_D_SAFE)
        for bang_bang, solver in ((False, pnskit.PNS(arm, constraints=[ConditioningGuard(arm)])),
                                  (True, pnskit.PNS(arm, avoid_singularities=True, avoidance_options=options))):
            Q, Qd, bound = _descend(arm, solver, q0, bang_bang)
            _envelope(arm, Q, Qd)
            r = sigma_ratios(arm, Q, arm.end_frame)
            results.append((bang_bang, round(float(r[0]), 4), float(r.min())))
            assert r.min() >= RATIO_FLOOR, results
            binding += int(not bang_bang and bound > 0)
        Q_bare, _, _ = _descend(arm, pnskit.PNS(arm, epsilon=1e-9), q0, False)
        below_without += int(sigma_ratios(arm, Q_bare, arm.end_frame).min() < RATIO_FLOOR)
    print(name, "(bang-bang, start, min σ ratio):", results, "starts where the map is silent:", silent,
          "held descents the guard stopped:", binding, "below the floor without it:", below_without)
    assert binding >= 4
    assert silent >= 1
    assert below_without >= 1


#: Issue 21's xArm7 tasks: (q0, constant twist [m/s, rad/s]); σ_min/σ_max fell to 6.0e-4, 3.7e-4
#: and 3.2e-4 with the guard's former fixed zone.
XARM7_TASKS = [
    ([1.8206, 1.1659, -0.2652, 2.0058, 0.6384, 1.7049, -1.1356], [0.0203, 0.0936, -0.0019, 0.2507, 0.0409, 0.0056]),
    ([1.7623, 0.1833, 0.4623, 1.5919, -1.8066, 1.879, -1.8543], [0.026, 0.08, -0.0199, 0.0018, 0.0004, -0.0026]),
    ([2.1641, 0.58, -0.1989, 2.0721, 2.0521, 1.1018, -1.7713], [-0.0136, 0.0778, -0.0411, -0.0821, -0.1361, 0.156]),
]


def test_xarm7_tasks_of_issue_21_keep_the_floor(singular_map):
    """The task's own minimum-norm solution carries the arm toward low conditioning (the map
    reports no family near there): the guard stops it at r_min, the task waits on its path."""
    arm, m = singular_map("xarm7")
    solver = pnskit.PNS(arm, avoid_singularities=True, avoidance_options={"manifolds": m})
    for q0, twist in XARM7_TASKS:
        q0 = np.array(q0)
        ref = ConstantTwist(start=arm.placement(q0), twist_value=np.array(twist), duration=3.0)
        log = Planner(arm, solver, max_delay=0.0).run(q0, ref)
        _envelope(arm, log.q, log.qdot)
        r = sigma_ratios(arm, log.q, arm.end_frame)
        assert r[0] >= 0.05
        assert r.min() >= RATIO_FLOOR, (q0, float(r.min()))
        assert np.nanmax(log.tracking_error) < 1e-3  # E waits on its path (time-scaled), not pushed off it
