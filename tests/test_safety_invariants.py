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
"""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from oracles import sigma_ratios
from pnskit.avoidance import DEFAULT_D_CIRC, DEFAULT_D_SAFE, SingularityDistance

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
