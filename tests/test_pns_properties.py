"""Property tests: any input gives a clear ValueError or a finite q̇ — never NaN."""

from __future__ import annotations

import os

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pnskit import PNS, JointLimits, load_arm
from pnskit.singularity import PUBLISHED

ARM = load_arm()
#: Exact singular configurations of every published manifold (Table 1).
SINGULAR = np.vstack([m.sample(20, rng=i) for i, m in enumerate(PUBLISHED)])
SOLVERS = (
    PNS(ARM),
    PNS(ARM, weights=np.linspace(0.3, 3.0, ARM.nq)),
    PNS(ARM, constraints=[JointLimits(ARM, zone=0.3)]),
)
BOXED = PNS(ARM, velocity_limits=True, constraints=[JointLimits(ARM, zone=0.3)])

SPECIAL = (np.nan, np.inf, -np.inf, 1e150, -1e200, 1e300, -1.79e308, 1e-300, 0.0)


@st.composite
def configurations(draw):
    """Cheap draws: a kind, a seed, and optionally one entry replaced by a special value."""
    kind = draw(st.integers(0, 3))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if kind in (0, 2):  # exact singularity of Table 1
        q = SINGULAR[rng.integers(len(SINGULAR))].copy()
    elif kind == 1:  # regular, inside the limits
        q = ARM.random_configuration(rng)
    else:  # anywhere, possibly far outside the limits
        q = rng.normal(size=ARM.nq) * 10.0 ** rng.integers(0, 6)
    if kind >= 2:
        q[draw(st.integers(0, ARM.nq - 1))] = draw(st.sampled_from(SPECIAL))
    return q


@st.composite
def vectors(draw, n):
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    v = rng.normal(size=n) * draw(st.sampled_from((0.0, 1e-9, 0.1, 1.0, 10.0, 1e120, 1e300)))
    for _ in range(draw(st.integers(0, 2))):
        v[draw(st.integers(0, n - 1))] = draw(st.sampled_from(SPECIAL))
    return v


twists = vectors(6)
preferences = st.one_of(st.none(), vectors(ARM.nq))


#: ≥ 10,000 examples (the issue's acceptance); PNS_EXAMPLES overrides it for quick local runs.
EXAMPLES = int(os.environ.get("PNS_EXAMPLES", 10_000))


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(q=configurations(), xdot=twists, z_r=preferences, which=st.integers(0, len(SOLVERS) - 1))
def test_step_gives_value_error_or_finite_velocity(q, xdot, z_r, which):
    solver = SOLVERS[which]
    bad_input = not (np.isfinite(q).all() and np.isfinite(xdot).all() and (z_r is None or np.isfinite(z_r).all()))
    try:
        r = solver.step(q, xdot, z_r)
    except ValueError as exc:
        assert bad_input, f"finite input rejected: {exc}"
        assert any(name in str(exc) for name in ("q ", "q has", "xdot", "z_r"))
        return
    assert not bad_input
    assert np.isfinite(r.qdot).all()
    assert np.isfinite(r.singular_values).all()
    assert np.all(r.singular_values_modified >= r.sigma_crit * (1 - 1e-15))
    assert len(r.active_constraints) <= 2


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(q=configurations(), xdot=twists)
def test_boxed_step_gives_value_error_or_finite_velocity(q, xdot):
    """Velocity boxes + joint-limit rows (the QP path with inequalities)."""
    try:
        r = BOXED.step(q, xdot)
    except ValueError:
        assert not (np.isfinite(q).all() and np.isfinite(xdot).all())
        return
    assert np.isfinite(r.qdot).all()
    if r.scaled:
        return
    # every enforced joint-limit row is met (q̇_i = s_i q̇_i,unc), boxes or not
    jl = BOXED.constraints[0]
    s_lo, s_hi = jl.scaling(q)
    first = jl.rows(q, r.qdot_unconstrained)
    first_pass = set(first.labels) if first is not None else set()
    # The speed limit holds for every finite input (the envelope outranks rows and task).
    assert np.all(np.abs(r.qdot) <= ARM.velocity_limit * (1 + 1e-12))
    exact_rows = r.envelope == "inside"  # else the rows became bounds on their safe side
    for lab in r.active_constraints:
        _, joint, side = lab.split(":")
        i = ARM.joint_index(joint)
        s = (s_lo if side == "lower" else s_hi)[jl.joint_names.index(joint)]
        if lab in first_pass:  # eq. (8) on the unconstrained velocity
            target = s * r.qdot_unconstrained[i]
            tol = 1e-8 * max(1.0, abs(r.qdot_unconstrained[i]))
            if exact_rows:
                assert abs(r.qdot[i] - target) <= tol
            else:  # no faster toward the limit than the row allows
                assert (r.qdot[i] >= target - tol) if side == "lower" else (r.qdot[i] <= target + tol)
    if r.rows is not None and exact_rows:  # second-pass rows (added on the constrained q̇) hold too
        A, b = r.rows
        assert np.abs(A @ r.qdot - b).max() <= 1e-8 * max(1.0, float(np.abs(b).max()))
