"""Repulsive preference (f(d)·d_S), radial safety-sphere rows (eq. 11), profiles and defaults."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pnskit import load_arm
from pnskit.avoidance import (
    ConditioningGuard,
    RepulsiveForce,
    SafetySphere,
    radial_scaling,
    repulsion,
    singularity_avoidance,
)
from pnskit.pns.constraint import Constraint
from pnskit.singularity import PUBLISHED

NAMES = [m.name for m in PUBLISHED]
L2_POINT = np.array([0.2, 0.3, 0.0, 0.0, 0.0, 0.4, 1.0, 0.2])
#: Near L2 ∩ A1 ∩ A5 (SH = UA = EL = LA = WT = 0): three zones overlap.
OVERLAP = np.array([0.2, 0.3, 0.05, 0.04, 0.03, 0.02, 0.05, 0.2])




def _d(sd, q, name):
    return sd.all_distances(np.asarray(q)[None])[0][0, NAMES.index(name)]


def _q_at(distance):
    """A configuration at distance ``distance`` from L2 along +EL (SH = UA = 0)."""
    q = L2_POINT.copy()
    q[4] = distance
    return q


# ------------------------------------------------------------------ profiles
def test_repulsion_profile_is_c1_at_d_safe_and_bounded():
    d_safe, k = 0.3, 0.7
    assert repulsion(0.0, d_safe, k) == pytest.approx(k)
    assert repulsion(d_safe, d_safe, k) == 0.0 and repulsion(1.0, d_safe, k) == 0.0
    h = 1e-6
    slope_in = (repulsion(d_safe, d_safe, k) - repulsion(d_safe - h, d_safe, k)) / h
    assert abs(slope_in) < 1e-5
    d = np.linspace(0, 0.5, 501)
    f = repulsion(d, d_safe, k)
    assert np.all(np.diff(f) <= 0) and f.max() <= k


def test_radial_scaling_endpoints_and_slopes():
    d_safe, d_circ = 0.3, 0.1
    assert radial_scaling(d_safe, d_safe, d_circ) == pytest.approx(1.0)
    assert radial_scaling(d_circ, d_safe, d_circ) == 0.0
    assert radial_scaling(0.05, d_safe, d_circ) == 0.0
    h = 1e-7
    assert (radial_scaling(d_safe, d_safe, d_circ) - radial_scaling(d_safe - h, d_safe, d_circ)) / h < 1e-5
    slope0 = (radial_scaling(d_circ + h, d_safe, d_circ) - 0.0) / h
    assert slope0 == pytest.approx(2 / (d_safe - d_circ), rel=1e-5)


# --------------------------------------------------------------------- force
def test_force_pushes_away_a_step_along_it_increases_d(sd):
    force = RepulsiveForce(sd, d_safe=0.3, gain=0.5)
    rng = np.random.default_rng(0)
    checked = 0
    for m in PUBLISHED:
        for q in m.sample(5, rng) + rng.normal(0, 0.08, (5, 8)):
            v, active, _ = force.explain(q)
            np.testing.assert_array_equal(v, force(q))
            if len(active) != 1:
                continue  # overlapping zones: checked below for the sum
            name = active[0]
            d0 = _d(sd, q, name)
            h = 1e-4
            assert _d(sd, q + h * v, name) > d0
            # first order: ∂d/∂q · v = f(d) (−d_S · −f d_S)
            e = 1e-6 / np.linalg.norm(v)
            dd = (_d(sd, q + e * v, name) - _d(sd, q - e * v, name)) / (2 * e)
            assert dd == pytest.approx(float(repulsion(d0, 0.3, 0.5)), rel=1e-6)
            checked += 1
    assert checked >= 20


def test_force_sum_increases_every_active_distance_to_first_order(sd):
    force = RepulsiveForce(sd, d_safe=0.3, gain=0.5)
    q = OVERLAP.copy()
    v, active, _ = force.explain(q)
    assert {"L2", "A1", "A5"} <= set(active)
    assert np.linalg.norm(v) <= 0.5 + 1e-12
    for name in active:
        e = 1e-6 / np.linalg.norm(v)
        dd = (_d(sd, q + e * v, name) - _d(sd, q - e * v, name)) / (2 * e)
        assert dd > 0, name


def test_force_vanishes_outside_and_is_zero_not_nan_on_the_manifold(sd):
    force = RepulsiveForce(sd, d_safe=0.3, gain=0.5)
    far = np.array([0.3, 0.3, 0.8, 0.7, 0.9, 0.6, 1.0, 0.0])
    assert min(n.distance for n in sd.per_manifold(far)) > 0.3
    v, active, _ = force.explain(far)
    assert np.all(v == 0) and active == ()
    v, _, on = force.explain(L2_POINT)
    assert np.isfinite(v).all() and "L2" in on
    # in a step the same goes to the step's diagnostics, not to the object
    from pnskit.state import ArmState

    st = ArmState.of(load_arm(), L2_POINT)
    force.velocity(st)
    assert "L2" in st.diagnostics["singularity_force.on"]


def test_force_is_c1_across_the_zone_boundary(sd):
    """|v| = f(d) ≈ k (ε/d_safe)² at d = d_safe − ε: value and slope vanish at the boundary."""
    force = RepulsiveForce(sd, d_safe=0.3, gain=0.5)
    for eps in (1e-2, 1e-3, 1e-4):
        v, active, _ = force.explain(_q_at(0.3 - eps))
        assert active == ("L2",)
        assert np.linalg.norm(v) / eps**2 == pytest.approx(0.5 / 0.3**2, rel=1e-8)
    assert np.all(force(_q_at(0.3 + 1e-9)) == 0)


def test_force_bad_parameters():
    with pytest.raises(ValueError):
        RepulsiveForce(d_safe=-1)
    with pytest.raises(ValueError):
        RepulsiveForce(d_safe=0.3, gain=float("nan"))
    with pytest.raises(ValueError):
        RepulsiveForce()(np.full(8, np.nan))


# -------------------------------------------------------------------- sphere
def test_sphere_is_a_constraint_and_validates_radii(sd):
    assert isinstance(SafetySphere(sd), Constraint)
    for d_safe, d_circ in [(0.3, 0.3), (0.3, 0.4), (0.3, 0.0), (0.3, -0.1), (float("nan"), 0.1)]:
        with pytest.raises(ValueError):
            SafetySphere(sd, d_safe=d_safe, d_circ=d_circ)
    for kw in (dict(k_out=-1.0), dict(smooth_speed=-0.1), dict(smooth_speed=float("inf")), dict(urgency_offset=float("nan"))):
        with pytest.raises(ValueError):
            SafetySphere(sd, **kw)


def test_sphere_row_scales_the_radial_approach(sd):
    sph = SafetySphere(sd, d_safe=0.3, d_circ=0.1, smooth_speed=0.05)
    toward = np.zeros(8)
    toward[4] = -0.2  # EL decreasing: toward L2, radial speed 0.2 rad/s ≥ smooth_speed
    away = -toward
    assert sph.rows(_q_at(0.35), toward) is None  # outside the sphere
    assert sph.rows(_q_at(0.2), away) is None  # inside, moving away: (11) false
    for d in (0.29, 0.2, 0.15, 0.1001):
        rows = sph.rows(_q_at(d), toward)
        assert rows is not None and rows.labels == ("sphere:L2",)
        dS = rows.A[0]
        assert np.linalg.norm(dS) == pytest.approx(1.0)
        assert dS[4] == pytest.approx(-1.0)  # d_S points to EL = 0
        v_unc = dS @ toward
        assert v_unc == pytest.approx(0.2)
        # the literal row of eq. (11) once v ≥ smooth_speed: d_Sᵀq̇ ≤ s(d)·v (an equality in eq. 7)
        assert rows.upper[0] == pytest.approx(float(radial_scaling(d, 0.3, 0.1)) * v_unc, abs=1e-15)
        assert rows.lower[0] == -np.inf
        assert -1.0 <= rows.urgency[0] <= 0.0  # below every joint-limit row (default offset −1)
    # continuity at the sphere boundary: the row equals the unconstrained radial speed
    rows = sph.rows(_q_at(0.3 - 1e-9), toward)
    assert rows.upper[0] == pytest.approx(rows.A[0] @ toward, rel=1e-6)


def test_sphere_target_is_c1_in_the_radial_speed(sd):
    """Switch-off at v = 0: target → v with slope 1 (no q̈ jump); = s·v for v ≥ ε; literal with ε = 0."""
    sph = SafetySphere(sd, d_safe=0.3, d_circ=0.1, smooth_speed=0.05)
    d = 0.15
    s = float(radial_scaling(d, 0.3, 0.1))
    h = 1e-7
    assert sph.target(d, 0.0) == 0.0
    assert (sph.target(d, h) - sph.target(d, 0.0)) / h == pytest.approx(1.0, abs=1e-5)
    assert sph.target(d, -0.1) == pytest.approx(-0.1)
    v = np.linspace(0.05, 1.0, 20)
    np.testing.assert_allclose(sph.target(d, v), s * v, atol=1e-15)
    vv = np.linspace(0, 0.05, 2001)
    slope = np.diff(sph.target(d, vv)) / np.diff(vv)
    assert np.abs(np.diff(slope)).max() < 1e-2  # no kink inside the blend
    lit = SafetySphere(sd, smooth_speed=0.0)
    assert lit.target(d, 1e-6) == pytest.approx(s * 1e-6)
    # creep bound at d_circ: b ≤ (4/27) ε
    assert sph.target(0.1, vv).max() <= 4 / 27 * 0.05 + 1e-15


def test_sphere_inside_d_circ_demands_outward_motion(sd):
    sph = SafetySphere(sd, d_safe=0.3, d_circ=0.1, k_out=2.0)
    still = np.zeros(8)
    rows = sph.rows(_q_at(0.04), still)
    assert rows is not None
    assert rows.upper[0] == pytest.approx(-2.0 * (0.1 - 0.04))  # d_Sᵀq̇ < 0: moving away
    fast_away = np.zeros(8)
    fast_away[4] = 1.0
    rows = sph.rows(_q_at(0.04), fast_away)  # kept inside d_circ, a little more outward
    assert rows.upper[0] == pytest.approx(rows.A[0] @ fast_away - 2.0 * 0.06)
    # exactly on the manifold: no row (any direction leads away), reported in the step's diagnostics
    from pnskit.avoidance.sphere import ON_KEY
    from pnskit.state import ArmState

    assert sph.rows(L2_POINT, still) is None
    st = ArmState.of(load_arm(), L2_POINT)
    assert sph.evaluate(st, still) is None and "L2" in st.diagnostics[ON_KEY]


def test_sphere_urgency_offset_orders_against_joint_limits(arm, sd):
    from pnskit.pns import JointLimits

    q = _q_at(0.15)
    q[2] = 0.0
    toward = np.zeros(8)
    toward[4] = -0.2
    jl = JointLimits(arm, zone=0.1)
    qj = q.copy()
    qj[6] = arm.upper[6] - 0.099  # WT barely inside its upper zone
    vj = toward.copy()
    vj[6] = 0.1
    jl_rows = jl.rows(qj, vj)
    sph_rows = SafetySphere(sd).rows(qj, vj)
    assert jl_rows is not None and sph_rows is not None
    assert jl_rows.urgency.min() > sph_rows.urgency.max()
    by_depth = SafetySphere(sd, urgency_offset=0.0).rows(qj, vj)
    assert by_depth.urgency.max() > jl_rows.urgency.min()


def test_sphere_one_row_per_entered_manifold(sd):
    q = OVERLAP.copy()
    toward = np.zeros(8)
    toward[2:7] = -q[2:7]  # straight at the common point SH = UA = EL = LA = WT = 0
    rows = SafetySphere(sd).rows(q, toward)
    assert rows is not None and {"sphere:L2", "sphere:A1", "sphere:A5"} <= set(rows.labels)
    assert len(set(rows.labels)) == len(rows)
    for a in rows.A:
        assert np.linalg.norm(a) == pytest.approx(1.0)


def test_sphere_bad_input(sd):
    sph = SafetySphere(sd)
    with pytest.raises(ValueError):
        sph.rows(np.full(8, np.nan), np.zeros(8))
    with pytest.raises(ValueError):
        sph.rows(_q_at(0.2), np.zeros(7))
    with pytest.raises(ValueError):
        sph.rows(_q_at(0.2), np.full(8, np.inf))


# ------------------------------------------------------------------ defaults
def test_defaults_by_mode(arm):
    prefs, cons = singularity_avoidance(arm)
    assert len(prefs) == 1 and isinstance(prefs[0], RepulsiveForce)
    assert len(cons) == 2 and isinstance(cons[0], SafetySphere)
    assert isinstance(cons[1], ConditioningGuard)  # σ-guard: on by default (issue: distance ≠ conditioning)
    assert cons[0].d_safe == 0.3 and cons[0].d_circ == 0.1 and prefs[0].gain == 0.5
    assert cons[0].k_out == 5.0 and cons[0].smooth_speed == 0.05
    p, c = singularity_avoidance(arm, mode="force")
    assert len(p) == 1 and [type(x) for x in c] == [ConditioningGuard]
    assert singularity_avoidance(arm, mode="force", ratio_min=None)[1] == ()
    p, c = singularity_avoidance(arm, mode="sphere", d_safe=0.4, d_circ=0.2)
    assert p == () and c[0].d_safe == 0.4
    for bad in [dict(mode="magic"), dict(d_safe=0.1, d_circ=0.1), dict(d_circ=0.5), dict(gain=-1.0)]:
        with pytest.raises(ValueError):
            singularity_avoidance(arm, **bad)


def test_pns_turns_the_layer_on(arm):
    from pnskit import PNS

    solver = PNS(arm, avoid_singularities=True)
    assert any(isinstance(p, RepulsiveForce) for p in solver.preferences)
    assert any(isinstance(c, SafetySphere) for c in solver.constraints)
    res = solver.step(_q_at(0.2), np.array([0, 0.1, 0, 0, 0, 0.0]))
    assert np.isfinite(res.qdot).all()


# ------------------------------------------------------ braking-aware sphere
def _stops_before(d0, v0, a, dt, d_circ):
    """Independent 1-D check: hold v0 for one step, then decelerate by a·dt per step; the
    smallest distance reached."""
    d, v = d0, v0
    while v > 0.0:
        d -= v * dt
        v -= a * dt
    return d


def test_braking_speed_is_the_largest_speed_that_still_stops_before_d_circ(arm, sd):
    dt = 1e-3
    sph = SafetySphere(sd, braking=0.5, acceleration=arm.acceleration_limit)
    for d in (0.3, 0.2, 0.12, 0.1001):
        for a in (0.5, 3.0, 20.0):
            v = sph.braking_speed(d, a, dt)
            assert _stops_before(d, v, a, dt, 0.1) >= 0.1 - 1e-12
            if d >= 0.12:  # and not much more (where the room is many steps long)
                assert _stops_before(d, 1.1 * v, a, dt, 0.1) < 0.1
    assert sph.braking_speed(0.05, 3.0, dt) == pytest.approx(-5.0 * 0.05)  # inside d_circ: outward push
    assert sph.braking_speed(0.2, 3.0) == pytest.approx(math.sqrt(2 * 3.0 * 0.1))  # no dt: √(2 a (d − d_circ))
    # the radial deceleration granted: κ · min_i a_i/|d_S,i|
    u = np.zeros(8)
    u[[3, 4]] = [0.6, -0.8]
    assert sph.radial_deceleration(u) == pytest.approx(0.5 * min(arm.acceleration_limit[3] / 0.6,
                                                                 arm.acceleration_limit[4] / 0.8))


def _level(rows, level="safety"):
    """The one row set of a level among a constraint's rows (a list of them, or one)."""
    parts = [r for r in (rows if isinstance(rows, list) else [rows]) if r.level == level]
    assert len(parts) == 1
    return parts[0]


def test_braking_rows_are_a_safety_bound_and_the_papers_profile_a_soft_one(arm, sd):
    """Outside d_circ the braking bound is a safety row (the invariant); the paper's profile (eq. 11), where
    it is the stricter, a soft row below the task (the paper's sphere takes only the redundancy, eq. 7)."""
    dt = 1e-3
    sph = SafetySphere(sd, braking=0.5, acceleration=arm.acceleration_limit, speed_cap=False)
    paper = SafetySphere(sd)
    toward = np.zeros(8)
    away = np.zeros(8)
    profiled = 0
    for d, speed in ((0.29, 0.2), (0.2, 0.2), (0.2, 3.0), (0.12, 1.0)):
        toward[4], away[4] = -speed, speed
        q = _q_at(d)
        found = sph.rows(q, toward, dt)
        rows = _level(found)
        assert rows.urgency is None and rows.labels == ("sphere:L2",)  # an inequality in every mode
        assert rows.A[0, 4] == pytest.approx(-1.0) and rows.lower[0] == -np.inf  # d_Sᵀq̇ ≤ b
        a = 0.5 * arm.acceleration_limit[4]
        brake = a * (math.sqrt(dt * dt + 2 * (d - 0.1) / a) - dt)
        b_paper = paper.rows(q, toward).upper[0]  # the paper's target for this approach
        assert rows.upper[0] == pytest.approx(brake)
        soft = [r for r in (found if isinstance(found, list) else [found]) if r.level == "soft"]
        if b_paper < brake:
            profiled += 1
            assert len(soft) == 1 and soft[0].labels == ("sphere_profile:L2",)
            assert soft[0].upper[0] == pytest.approx(b_paper) and soft[0].A[0, 4] == pytest.approx(-1.0)
        else:
            assert soft == []
        # moving away inside the sphere: still a bound (the command may differ from q̇_unc), the braking one
        rows = _level(sph.rows(q, away, dt))
        assert rows.upper[0] == pytest.approx(brake)
        assert paper.rows(q, away) is None  # (11) is false: the paper has no row
    assert profiled >= 2  # both cases met
    assert sph.rows(_q_at(0.35), toward, dt) is None  # outside the sphere: nothing
    # the bound does not change a step that already meets it: q̇_unc satisfies it when moving away
    rows = _level(sph.rows(_q_at(0.2), away, dt))
    assert np.all(rows.A @ away <= rows.upper)
    # inside d_circ: the outward push as a soft row below the task; from f·d_circ on also no
    # deeper (safety, a ratchet); below f·d_circ (a start near the map) the push alone
    for d in (0.095, 0.05):
        inside = sph.rows(_q_at(d), np.zeros(8), dt)
        push = _level(inside, "soft")
        assert push.labels == ("sphere_escape:L2",) and push.upper[0] == pytest.approx(-5.0 * (0.1 - d))
        safety = [r for r in inside if r.level == "safety"]
        if d >= 0.09:
            assert len(safety) == 1 and safety[0].upper[0] == 0.0 and safety[0].A[0, 4] == pytest.approx(-1.0)
        else:
            assert safety == []


def _one_step_reach(sph, d0, dt, n, a_r):
    """Independent discrete check of the cap with the radial rows (module doc of the sphere): the
    worst case moves the distance by min(√n·c(d), radial bound) per step straight at the map, every
    joint at the cap; the radial bound is the braking speed at a_r above d_circ, 0 (no deeper)
    from f·d_circ to d_circ. The smallest distance reached from d0 (2·10⁴ steps)."""
    d = d0
    for _ in range(20000):
        c = sph.joint_cap(d, dt)
        if not math.isfinite(c):
            return d  # at or inside the floor: the invariant is broken
        radial = a_r * (math.sqrt(dt * dt + 2 * (d - 0.1) / a_r) - dt) if d > 0.1 else 0.0
        d -= min(math.sqrt(n) * c, radial) * dt
    return d


def test_speed_cap_bounds_every_joint_of_the_map_and_keeps_the_floor(arm, sd):
    dt = 1e-3
    sph = SafetySphere(sd, braking=0.5, acceleration=arm.acceleration_limit)
    M = [arm.joint_index(j) for j in ("SH", "UA", "EL", "LA", "WT")]  # the joints of Table 1's rules
    n = len(M)
    a_c = 0.25 * math.sqrt(n) * arm.acceleration_limit[M].min()
    assert sph.cap_deceleration() == pytest.approx(a_c)
    toward = np.zeros(8)
    toward[4] = -0.2
    for d in (0.6, 0.25, 0.15, 0.1001, 0.095):
        rows = _level([r for r in sph.rows(_q_at(d), toward, dt, velocity_limit=arm.velocity_limit)
                       if r.labels[0].startswith("sphere_cap:")])
        cap = [i for i, lab in enumerate(rows.labels) if lab.startswith("sphere_cap:")]
        assert {rows.labels[i].split(":")[1] for i in cap} == {arm.joint_names[j] for j in M}
        d_f = 0.09 + 0.2**2 / (2 * a_c) + 0.2 * dt  # the braking target: the escape speed's creep beyond 0.9 d_circ
        brake = a_c * (math.sqrt(dt * dt + 2 * (d - d_f) / a_c) - dt) if d > d_f else 0.0
        c = max(0.2, brake) / math.sqrt(n)
        for i in cap:  # −c ≤ q̇_j ≤ c on one joint: a box tightening
            assert np.count_nonzero(rows.A[i]) == 1 and rows.A[i].max() == 1.0
            assert rows.upper[i] == pytest.approx(c) and rows.lower[i] == pytest.approx(-c)
    # beyond the radius where the cap could bind, c·√n ≥ ‖v_M‖: it never binds there
    far = sph.cap_radius(arm.velocity_limit, dt)
    assert far > 0.3
    assert sph.joint_cap(far, dt) * math.sqrt(n) >= np.linalg.norm(arm.velocity_limit[M]) * (1 - 1e-3)
    # the invariant, checked by an independent discrete simulation from the cap at every distance
    a_r = 0.5 * arm.acceleration_limit[M].min()  # the smallest κ·min a_i/|d_S,i| (|d_S,i| ≤ 1)
    for d0 in (0.8, 0.3, 0.15, 0.1):
        assert _one_step_reach(sph, d0, dt, n, a_r) > 0.09
    # the cap alone brings any approach down to the escape speed at d_f (where d_S may jump)
    d_f = 0.09 + 0.2**2 / (2 * a_c) + 0.2 * dt
    assert sph.joint_cap(d_f, dt) * math.sqrt(n) == pytest.approx(0.2)
    # inside the floor (a start on the map): the escape speed, so that the null space can leave it
    assert sph.joint_cap(0.05, dt) * math.sqrt(n) == pytest.approx(0.2)


def test_braking_parameters_are_validated_and_braking_is_the_default(arm, sd):
    for kw in (dict(braking=0.5), dict(braking=0.0, acceleration=arm.acceleration_limit),
               dict(braking=1.5, acceleration=arm.acceleration_limit),
               dict(braking=0.5, acceleration=np.ones(3)),
               dict(braking=0.5, acceleration=arm.acceleration_limit, floor=1.0)):
        with pytest.raises(ValueError):
            SafetySphere(sd, **kw)
    # on every arm (the bundled one included) the braking-aware sphere with its cap is the default
    _, cons = singularity_avoidance(arm)
    assert cons[0].braking == 0.5 and cons[0].speed_cap
    np.testing.assert_array_equal(cons[0].acceleration, arm.acceleration_limit)
    _, cons = singularity_avoidance(arm, braking=None)  # the paper's row (eq. 11)
    assert cons[0].braking is None and not cons[0].speed_cap
