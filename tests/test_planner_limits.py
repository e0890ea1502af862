"""Property: PNS with its joint-limit rows never leaves the joint limits (500 random trajectories).

Each example starts anywhere in the range — with every joint independently
drawn in its lower zone, its upper zone or anywhere — and commands a constant
random twist of E (up to 0.5 m/s and 1 rad/s, so singular regions and several
simultaneous limits are reached) for 0.25 s at 1 kHz. When more joints need a
row than the arm has redundant DOF, the dropped joint-limit rows are hard and
are enforced at the cost of the task (reported), so the limits still hold.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pnskit
from pnskit.control import Planner

ARM = pnskit.load_arm()
ZONE = 0.1


@st.composite
def starts(draw):
    q = np.empty(ARM.nq)
    for i in range(ARM.nq):
        lo, hi = float(ARM.lower[i]), float(ARM.upper[i])
        where = draw(st.sampled_from(("lower", "upper", "anywhere")))
        if where == "lower":
            q[i] = draw(st.floats(lo, lo + ZONE))
        elif where == "upper":
            q[i] = draw(st.floats(hi - ZONE, hi))
        else:
            q[i] = draw(st.floats(lo, hi))
    return q


unit = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array).filter(lambda v: np.linalg.norm(v) > 1e-3)


@settings(max_examples=500, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(q0=starts(), lin=unit, ang=unit, speed=st.floats(0.01, 0.5), spin=st.floats(0.0, 1.0))
def test_pns_never_exceeds_joint_limits(q0, lin, ang, speed, spin):
    xdot = np.concatenate([speed * lin / np.linalg.norm(lin), spin * ang / np.linalg.norm(ang)])
    # The rows alone (the paper's method, no envelope: its position bound would hold the limits by
    # itself); the default solver's envelope is fuzzed in test_envelope_fuzz.py.
    solver = pnskit.PNS.paper(ARM, constraints=(pnskit.JointLimits(ARM, zone=ZONE),))  # fresh: no warm start
    log = Planner(ARM, solver, rate=1000.0, monitor=None).run(q0, lambda t: xdot, 0.25)
    assert np.isfinite(log.qdot).all()
    below = log.q < ARM.lower - 1e-10
    above = log.q > ARM.upper + 1e-10
    assert not below.any() and not above.any(), (
        f"limit crossed by {[ARM.joint_names[j] for j in np.flatnonzero((below | above).any(axis=0))]}"
    )
