"""The compiled sphere checks (pnskit.kernel.sphere_collision) against coal, in MotionBenchMaker scenes.

Oracle: coal through Pinocchio (:class:`pnskit.collision.CollisionModel`: its collision query and
its distances), on the vendored Panda with VAMP's 59 spheres and the obstacles of each MBM scene.
Configurations whose distance lies within ``TOL`` of the clearance are excluded (and counted):
there the verdict rests on rounding, not on geometry.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ompl")

from pnskit import load_arm  # noqa: E402
from pnskit.collision import CollisionModel  # noqa: E402
from pnskit.plan.scene import load_scene  # noqa: E402
from pnskit.plan.sphere_model import compiled_validity, sphere_model  # noqa: E402
from pnskit.plan.validity import RATIO_MARGIN, ValidityChecker  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / "mbm"
#: [m] band about the clearance where a verdict is not compared.
TOL = 1e-6
#: Random configurations per scene (7 scenes: 10,500 in all).
PER_SCENE = 1500


@pytest.fixture(scope="module")
def mbm():
    arm = load_arm(DATA / "panda_spherized.urdf")
    problems = json.load(gzip.open(DATA / "mbm_panda.json.gz", "rt"))["problems"]
    first = {}
    for p in problems:
        first.setdefault(p["scene"], p)
    return arm, list(first.values())


def test_sphere_model_reads_the_urdf_and_the_srdf(mbm):
    arm, problems = mbm
    cm = CollisionModel(arm)
    model = sphere_model(cm)
    assert model is not None and model.n_spheres == 59 == cm.n_arm
    assert len(model.pairs) == len(cm.pairs)
    # the SRDF's disabled link pairs are not checked (the URDF has 59 spheres on 9 links)
    from pnskit.collision import read_srdf_disabled

    disabled = read_srdf_disabled(DATA / "panda_spherized.srdf")
    link = [cm.model.frames[g.parentFrame].name for g in cm.geometry_model.geometryObjects[:59]]
    checked = {frozenset((link[i], link[j])) for i, j in model.pairs}
    assert len(disabled) > 20 and not checked & disabled and len(checked) >= 5
    # centres against Pinocchio's geometry placements
    q = arm.random_configuration(np.random.default_rng(3))
    placements = cm.body_placements(q)
    assert np.abs(model.centres(q) - np.array([M.translation for M in placements[:59]])).max() < 1e-12


def test_compiled_verdicts_agree_with_coal_on_10500_configurations(mbm):
    """Every verdict at clearance 0 (10,500 configurations, uniform in the limits) and at 1 cm
    (2,100 of them) equals coal's collision query."""
    arm, problems = mbm
    rng = np.random.default_rng(20261223)
    compared = excluded = collided = 0
    for p in problems:
        cm = CollisionModel(arm, load_scene(p).obstacles)
        model = sphere_model(cm)
        assert model is not None
        Q = arm.random_configuration(rng, PER_SCENE)  # uniform in the limits
        d = model.min_distances(Q)
        for clearance, every in ((0.0, 1), (0.01, 5)):  # the second clearance on a fifth of them
            near = np.abs(d - clearance) < TOL
            fast = d < clearance
            near[np.arange(len(d)) % every != 0] = True  # not compared
            for i in np.flatnonzero(~near):
                assert cm.in_collision(Q[i], clearance) == fast[i], (p["scene"], clearance, d[i])
            compared += int((~near).sum())
            excluded += int((np.abs(d - clearance) < TOL)[::every].sum())
            collided += int(fast[~near].sum())
    assert compared >= 12_000
    assert excluded <= compared // 1000  # the tolerance band holds (almost) nothing
    assert 0.1 * compared < collided < 0.9 * compared  # both verdicts well represented


def test_pair_distances_equal_coal_distances(mbm):
    arm, problems = mbm
    rng = np.random.default_rng(7)
    worst = 0.0
    for p in problems:
        cm = CollisionModel(arm, load_scene(p).obstacles)
        model = sphere_model(cm)
        for q in arm.random_configuration(rng, 15):
            d_coal = cm.distances(q)
            d_fast = model.distances(q)
            outside = d_coal > 0  # coal's penetration depth (EPA) is its own approximation
            worst = max(worst, float(np.abs(d_coal - d_fast)[outside].max()))
            assert ((d_fast <= 1e-9) | outside).all()
    assert worst < 1e-7


def test_state_and_motion_checks_equal_the_validity_checker(mbm):
    """σ ratio floor and the joint limits too: the compiled state check against
    ValidityChecker.reasons (coal + the SVD), the edge check against its samples one by one."""
    arm, problems = mbm
    rng = np.random.default_rng(11)
    p = problems[3]
    checker = ValidityChecker(arm, load_scene(p).obstacles, clearance=0.005, ratio_min=0.02)
    fast = compiled_validity(checker)
    assert fast is not None
    Q = arm.random_configuration(rng, 400)
    Q[:20] = 1.1 * arm.upper  # outside the limits
    model = fast.model
    far = np.abs(model.min_distances(Q) - checker.clearance) > TOL
    ratio = checker.ratio(Q)
    far &= np.abs(ratio - RATIO_MARGIN * checker.ratio_min) > 1e-9
    ref = np.array([r is None for r in checker.reasons(Q, floor=RATIO_MARGIN)])
    got = fast.valid(Q, floor=RATIO_MARGIN)
    assert (ref[far] == got[far]).all() and far.sum() > 350
    assert got[far].any() and not got[far].all()
    assert all(fast.is_valid(Q[i]) == got[i] for i in range(0, 400, 7))
    # the planners' verification (coal on the pairs near contact): the same reasons as the checker's
    assert fast.reasons(Q, floor=RATIO_MARGIN) == checker.reasons(Q, floor=RATIO_MARGIN)
    # its collision part alone (the escapes' check), against coal's query over every pair
    free = fast.collision_free(Q)
    coal_free = np.array([not checker.collision.in_collision(q, checker.clearance) for q in Q])
    assert (free[far] == coal_free[far]).all() and free[far].any() and not free[far].all()
    # edges: from valid states to random targets 0.3 rad away
    starts = Q[got & far][:40]
    res = 0.01
    n_ok = 0
    for q0 in starts:
        step = rng.normal(size=arm.nq)
        q1 = np.clip(q0 + 0.3 * step / np.linalg.norm(step), arm.lower, arm.upper)
        n = int(np.ceil(np.linalg.norm(q1 - q0) / res))
        S = q0 + np.linspace(0, 1, n + 1)[1:, None] * (q1 - q0)
        if (np.abs(model.min_distances(S) - checker.clearance) < TOL).any():
            continue
        expected = all(r is None for r in checker.reasons(S, floor=RATIO_MARGIN))
        assert fast.motion_valid(q0, q1, res) == expected
        n_ok += expected
    assert 0 < n_ok < len(starts)


def test_plan_motion_in_an_mbm_scene_uses_the_compiled_checks(mbm):
    """One MBM problem end to end: the compiled path is taken, and the trajectory is checked by the
    oracles (coal at every control sample, numpy's SVD at every sample and midpoint, finite differences)."""
    pytest.importorskip("toppra")
    from oracles import Collisions, envelope, sigma_ratios, with_midpoints
    from pnskit.plan import MotionOptions, plan_motion

    arm, problems = mbm
    p = next(p for p in problems if p["scene"] == "box_panda")
    obstacles = load_scene(p).obstacles
    traj = plan_motion(arm, p["q_start"], p["q_goal"], obstacles, options=MotionOptions(seed=0))
    assert traj.success, traj.message
    assert traj.info["validity"] == "compiled spheres"
    for key in ("search_time", "simplify_time", "timing_time"):
        assert traj.info[key] >= 0.0
    assert np.allclose(traj.q[[0, -1]], [p["q_start"], p["q_goal"]], atol=1e-9)
    rv, ra, inside = envelope(arm, traj.t, traj.q)
    assert rv <= 1 + 1e-9 and ra <= 1 + 1e-9 and inside
    Q = with_midpoints(traj.q)
    assert sigma_ratios(arm, Q, arm.end_frame).min() >= 5e-3
    assert Collisions(arm, obstacles, urdf=DATA / "panda_spherized.urdf").first_hit(traj.q) == -1


def test_a_goal_just_above_the_floor_is_reached_along_a_falling_escape(mbm):
    """MBM table_under_pick #8: the goal's σ_min/σ_max (5.2e-3) holds r_min = 5e-3 but not the
    search's RATIO_MARGIN · r_min, and no edge reaches it (RRTConnect ran out of 10 s). Its escape:
    r rises monotonically from the goal to ≥ ESCAPE_FLOOR · r_min (numpy's SVD at every sample), no
    collision (coal), and plan_motion arrives along it, reversed."""
    pytest.importorskip("toppra")
    from oracles import Collisions, sigma_ratios
    from pnskit.plan import MotionOptions, plan_motion
    from pnskit.plan.escape import ESCAPE_FLOOR, escapes

    arm = mbm[0]
    problems = json.load(gzip.open(DATA / "mbm_panda.json.gz", "rt"))["problems"]
    p = next(p for p in problems if p["scene"] == "table_under_pick_panda" and p["index"] == 8)
    obstacles = load_scene(p).obstacles
    checker = ValidityChecker(arm, obstacles, clearance=0.005)
    qg = np.array(p["q_goal"])
    r = sigma_ratios(arm, qg[None, :], arm.end_frame)[0]
    assert checker.ratio_min <= r < RATIO_MARGIN * checker.ratio_min
    assert checker.describe(qg) == "" and escapes(checker, qg) == []  # valid: nothing to escape at r_min
    found = escapes(checker, qg, floor=RATIO_MARGIN)
    assert found
    e = found[0]
    ratios = sigma_ratios(arm, e.q, arm.end_frame)
    assert (np.diff(ratios) >= 0).all() and ratios[-1] >= ESCAPE_FLOOR * checker.ratio_min
    collisions = Collisions(arm, obstacles, urdf=DATA / "panda_spherized.urdf")
    assert collisions.first_hit(e.q) == -1
    traj = plan_motion(arm, p["q_start"], qg, options=MotionOptions(time_limit=10.0), validity=checker)
    assert traj.success, traj.message
    assert "goal_escape" in traj.info and np.allclose(traj.q[-1], qg, atol=1e-9)
    assert collisions.first_hit(traj.q) == -1


def test_the_cholesky_conditioning_test_never_accepts_below_the_floor():
    """well_conditioned(J, r) ⇒ σ_min/σ_max ≥ r by numpy's SVD, on 1000 random wide, nearly singular J."""
    from pnskit.kernel.sphere_collision import well_conditioned

    rng = np.random.default_rng(5)
    accepted = 0
    for k in range(1000):
        J = rng.normal(size=(6, 7))
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        s[-1] *= 10.0 ** rng.uniform(-4, 0)  # ratios spread across the floors
        J = np.ascontiguousarray((U * s) @ Vt)
        ratio = s.min() / s.max()
        for floor in (5e-3, 6e-3, 0.05):
            if well_conditioned(J, floor):
                accepted += 1
                assert ratio >= floor, (k, ratio, floor)
    assert 300 < accepted < 2700  # both outcomes met


def test_the_margin_test_never_accepts_a_margin_the_svd_does_not_have():
    """_margin_holds(J, f, e) ⇒ σ_min ≥ f σ_max + e by numpy's SVD (the proof of motion_valid_bounded's
    conditioning neighbourhoods), on 1000 random wide J; e = 0 is well_conditioned's test."""
    from pnskit.kernel.sphere_collision import _margin_holds, well_conditioned

    rng = np.random.default_rng(6)
    G = np.empty((6, 6))
    accepted = 0
    for k in range(1000):
        J = rng.normal(size=(6, 7))
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        s[-1] *= 10.0 ** rng.uniform(-3, 0)
        J = np.ascontiguousarray((U * s) @ Vt)
        assert _margin_holds(J, 6e-3, 0.0, G) == well_conditioned(J, 6e-3)
        for extra in (1e-3, 0.01, 0.1, 0.5):
            if _margin_holds(J, 6e-3, extra, G):
                accepted += 1
                assert s.min() >= 6e-3 * s.max() + extra, (k, extra)
    assert 300 < accepted < 3700


def test_the_screened_min_ratio_equals_the_svd_minimum(mbm):
    """ValidityChecker.min_ratio (the SVD on a stride, a Cholesky test excluding the other rows) against
    numpy's SVD of every row, on random rows and on a path through a singular configuration."""
    from oracles import sigma_ratios

    arm = mbm[0]
    checker = ValidityChecker(arm, collision=False)
    rng = np.random.default_rng(21)
    Q = arm.random_configuration(rng, 300)
    q_sing = np.zeros(arm.nq)  # the zero pose: elbow straight, singular
    line = q_sing + np.linspace(-0.3, 0.3, 97)[:, None] * rng.normal(size=arm.nq)
    for rows in (Q, line, np.vstack([Q[:50], line, Q[50:]]), Q[:1]):
        ref = sigma_ratios(arm, rows, arm.end_frame).min()
        assert checker.min_ratio(rows) == pytest.approx(ref, rel=1e-9, abs=1e-15)


def test_the_trajectory_kinematics_in_one_pass_equal_their_separate_computations(mbm):
    """min_ratio_kinematics (plan_motion's result: J, pose and min σ ratio of every sample from one forward
    kinematics per row) against ValidityChecker.min_ratio (bit for bit), the batched Jacobians (bit for bit),
    and Pinocchio's frame placement (to 1e-12), on random rows and a path through a singular pose."""
    import pinocchio as pin

    from pnskit.kernel import jacobians_batch
    from pnskit.kernel.ratio_bound import min_ratio_kinematics

    arm = mbm[0]
    checker = ValidityChecker(arm, collision=False)
    rng = np.random.default_rng(22)
    line = np.linspace(-0.3, 0.3, 41)[:, None] * rng.normal(size=arm.nq)  # through the zero pose (singular)
    data, fid = arm.model.createData(), arm.model.getFrameId(arm.end_frame)
    for rows in (arm.random_configuration(rng, 37), line, line[:1]):
        Q = np.ascontiguousarray(rows)
        J, P, R = np.empty((len(Q), 6, arm.nq)), np.empty((len(Q), 3)), np.empty((len(Q), 3, 3))
        ratio = min_ratio_kinematics(Q, checker.kernel.chain, 16, J, P, R)
        assert ratio == checker.min_ratio(Q)
        J_ref, P_ref = jacobians_batch(Q, checker.kernel.chain, False)
        assert np.array_equal(J, J_ref) and np.array_equal(P, P_ref)
        for q, p, Rk in zip(Q, P, R, strict=True):
            pin.framesForwardKinematics(arm.model, data, q)
            M = data.oMf[fid]
            assert np.abs(p - M.translation).max() < 1e-12 and np.abs(Rk - M.rotation).max() < 1e-12


def test_the_proven_self_pair_bounds_hold_against_coal(mbm):
    """self_pair_bounds (a grid over the ≤ 2 joints a self pair depends on, less a Lipschitz bound):
    every bounded pair's coal distance at seeded configurations is ≥ its bound, and the link5/link7
    spheres of the Panda (15 mm apart whatever q6, q7) are proven clear of a 5 mm clearance."""
    from pnskit.plan.sphere_model import self_pair_bounds

    arm = mbm[0]
    checker = ValidityChecker(arm, clearance=0.005)
    fast = compiled_validity(checker)
    assert fast is not None
    bounds = self_pair_bounds(fast.model, fast.lower, fast.upper)
    bounded = np.flatnonzero(np.isfinite(bounds))
    assert len(bounded) > 100
    Q = arm.random_configuration(np.random.default_rng(8), 150)
    D = np.array([checker.collision.distances(q) for q in Q])  # coal
    assert (D[:, bounded] >= bounds[bounded] - 1e-9).all()
    k = checker.collision.pairs.index(("panda_link5_0", "panda_link7_0"))
    assert bounds[k] > 0.005 + 1e-3 and D[:, k].min() < 0.005 + 0.02  # near, so coal was asked before


def test_the_checks_without_the_proven_pairs_give_the_same_verdicts(mbm):
    """The state and motion checks leave out the pairs proven clear over the whole box (self_pair_bounds;
    out_of_reach: a link that cannot reach an obstacle): coal's distances of the unreachable pairs at the
    random states above their clearance, and on 3000 random states of two scenes and 150 edges from the
    valid ones, the same verdicts as with every pair (the SphereModel's own grouping)."""
    from pnskit.kernel import sphere_collision as sc
    from pnskit.plan.sphere_model import out_of_reach

    arm, problems = mbm
    rng = np.random.default_rng(30)
    for p in (problems[0], problems[4]):
        checker = ValidityChecker(arm, load_scene(p).obstacles, clearance=0.005)
        fast = compiled_validity(checker)
        assert fast is not None
        m = fast.model
        lo, up, ch, jc, sp, ob, grouped, groups, cl, fl = fast._args(RATIO_MARGIN)
        far = out_of_reach(m, fast.lower, fast.upper, checker.clearance)
        assert far.sum() > 50 and not (far & fast._proven).any()
        assert (fast._proven | far).sum() == len(m.pairs) - len(grouped)
        Q = arm.random_configuration(rng, 1500)
        D = np.array([checker.collision.distances(q)[far] for q in Q[:60]])  # coal
        assert D.min() > checker.clearance
        mine, every = np.empty(len(Q), np.bool_), np.empty(len(Q), np.bool_)
        sc.states_valid(Q, lo, up, ch, jc, sp, ob, grouped, groups, cl, fl, mine)
        sc.states_valid(Q, lo, up, ch, jc, sp, ob, m.grouped, m.groups, cl, fl, every)
        assert np.array_equal(mine, every) and mine.any() and not mine.all()
        for q0 in Q[mine][:75]:
            step = rng.normal(size=arm.nq)
            q1 = np.clip(q0 + 0.5 * step / np.linalg.norm(step), arm.lower, arm.upper)
            assert (sc.motion_valid(q0, q1, 0.01, lo, up, ch, jc, sp, ob, grouped, groups, cl, fl, fl)
                    == sc.motion_valid(q0, q1, 0.01, lo, up, ch, jc, sp, ob, m.grouped, m.groups, cl, fl, fl))


def test_plan_motions_endpoint_checks_on_the_compiled_path_equal_coals(mbm):
    """plan_motion's endpoint checks (motion._valid, motion._in_contact: the compiled verdicts first) against
    ValidityChecker.reasons and coal's contact query over every pair, on 400 random states of an MBM scene
    (in contact, inside the 5 mm margin, free) and a few outside the limits."""
    from pnskit.plan.motion import _in_contact, _valid

    arm, problems = mbm
    checker = ValidityChecker(arm, load_scene(problems[2]).obstacles, clearance=0.005)
    rng = np.random.default_rng(31)
    Q = arm.random_configuration(rng, 400)
    Q[:5] = 1.05 * arm.upper
    d = compiled_validity(checker).model.min_distances(Q)
    keep = np.abs(d) > 1e-6  # not on the verdict's rounding edge
    contact = [_in_contact(checker, q) for q in Q[keep]]
    assert contact == [checker.collision.in_collision(q, 0.0) for q in Q[keep]]
    assert any(contact) and not all(contact)
    valid = [_valid(checker, q) for q in Q]
    assert valid == [r is None for r in checker.reasons(Q, floor=1.0)] and any(valid) and not all(valid)
    assert ((d > 0) & (d < 0.005) & ~np.array(valid)).any()  # free of contact, inside the margin: invalid


def test_a_via_point_at_a_joint_limit_is_timed(mbm):
    """MBM bookshelf_tall #82: the detour's via point was clipped to the checker's bounds (the limits
    widened by their 1e-9 rounding tolerance), landed 1.0000000008e-9 below a lower limit, and every
    timing, the stops at waypoints last, refused the path: plan_motion raised TimingError. Now the
    via point stays in the arm's own limits; the plan is timed inside them (checked on every sample)."""
    pytest.importorskip("toppra")
    from pnskit.plan import MotionOptions, PlanStatus, plan_motion

    arm = mbm[0]
    problems = json.load(gzip.open(DATA / "mbm_panda.json.gz", "rt"))["problems"]
    p = next(p for p in problems if p["scene"] == "bookshelf_tall_panda" and p["index"] == 82)
    checker = ValidityChecker(arm, load_scene(p).obstacles, clearance=0.005)
    traj = plan_motion(arm, p["q_start"], p["q_goal"], options=MotionOptions(time_limit=10.0), validity=checker)
    assert traj.status is PlanStatus.PLANNED, traj.message
    assert ((traj.q >= arm.lower - 1e-9) & (traj.q <= arm.upper + 1e-9)).all()  # the limits, to their rounding


def test_the_verifications_coal_queries_equal_pinocchios_and_build_no_geometry_data(mbm):
    """CompiledValidity's coal queries of the pairs near contact (coal.collide on Pinocchio's placements)
    against Pinocchio's computeCollision of the same pairs at the same clearance, on every pair within 3 cm
    of it at 300 random states of an MBM scene; a verification with no pair near contact leaves the
    collision model's GeometryData unbuilt."""
    import pinocchio as pin

    arm, problems = mbm
    checker = ValidityChecker(arm, load_scene(problems[2]).obstacles, clearance=0.005)
    fast = compiled_validity(checker)
    assert fast is not None
    cm = checker.collision
    Q = arm.random_configuration(np.random.default_rng(41), 300)
    D = np.array([fast.model.distances(q) for q in Q])
    clear = [q for q, d in zip(Q, D, strict=True) if d.min() > checker.clearance + 0.01
             and checker.conditioned(q[None, :])[0]]
    assert len(clear) >= 3 and cm._geometry_data is None
    assert fast.reasons(np.array(clear[:3])) == [None] * 3 and cm._geometry_data is None
    near = (D < checker.clearance + 0.03) & (np.abs(D - checker.clearance) > TOL)
    mine = np.zeros(len(Q), dtype=bool)
    for i in range(len(Q)):  # one near pair at a time: each pair's verdict
        for k in np.flatnonzero(near[i]):
            one = np.zeros_like(near)
            one[i, k] = True
            hit = fast._coal_hits(Q, np.array([i]), one) == [i]
            cm._set_margin(checker.clearance)
            pin.updateGeometryPlacements(cm.model, cm.data, cm.geometry_model, cm.geometry_data, Q[i])
            assert hit == pin.computeCollision(cm.geometry_model, cm.geometry_data, int(k)), (i, k, D[i, k])
            mine[i] |= hit
    assert mine.any() and not mine.all() and near.sum() > 300


def test_the_edge_rates_bound_how_fast_the_spheres_and_the_jacobian_move(mbm):
    """sphere_rates_into and jacobian_rates_into against Pinocchio: on 300 random states and directions, the
    displacement of every sphere centre (the geometry placements) and the change of the task Jacobian
    (pin.computeFrameJacobian, LOCAL_WORLD_ALIGNED) over a step h stay within h Σ_l |Δq_l| · rate; and the
    bounds are not vacuous (the hand's spheres move at ≥ 30 % of their bound somewhere). The state-dependent
    bound of the Jacobian's change (its rate at t0 and the growth of that rate) holds along random edges."""
    import pinocchio as pin

    from pnskit.kernel import sphere_collision as sc

    arm, problems = mbm
    checker = ValidityChecker(arm, load_scene(problems[0]).obstacles, clearance=0.005)
    fast = compiled_validity(checker)
    assert fast is not None
    m, cm = fast.model, checker.collision
    S, nj = m.n_spheres, len(m.chain) - 1
    col = m.chain[:nj, 34].astype(int)
    fid = arm.frame_id(checker.frame)
    model, data = arm.model, arm.model.createData()

    def jac(q):
        return pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)

    rng = np.random.default_rng(40)
    Q = arm.random_configuration(rng, 300)
    worst_c, worst_j, best_c = 0.0, 0.0, 0.0
    for q in Q:
        dq = rng.normal(size=arm.nq)
        dq /= np.linalg.norm(dq)
        h = 1e-3
        q2 = q + h * dq
        c1 = np.array([M.translation for M in cm.body_placements(q)[:S]])
        c2 = np.array([M.translation for M in cm.body_placements(q2)[:S]])
        bound = h * (fast.rates[:S] * np.abs(dq[col])[None, :]).sum(axis=1) + 1e-12
        moved = np.linalg.norm(c2 - c1, axis=1)
        worst_c = max(worst_c, float((moved / bound).max()))
        best_c = max(best_c, float((moved / bound)[-10:].max()))
        dJ = np.linalg.norm(jac(q2) - jac(q))
        worst_j = max(worst_j, dJ / (h * float(np.abs(dq) @ fast.jrates)))
    assert worst_c <= 1.0 and worst_j <= 1.0 and best_c > 0.3
    # the state's own rate and its growth (_jacobian_speed, _jacobian_curvature): along 200 random edges of up
    # to 1 rad, Pinocchio's J at t0 + τ within D1 τ + A τ² / 2 of J(t0), and D1 below the box's rate
    worst, tighter = 0.0, 0
    for q0 in Q[:200]:
        d = rng.normal(size=arm.nq)
        q1 = q0 + rng.uniform(0.05, 1.0) * d / np.linalg.norm(d)
        J0 = jac(q0)
        d1 = sc._jacobian_speed(np.ascontiguousarray(J0), fast.jchain, q0, q1)
        A = sc._jacobian_curvature(fast.jchain, fast.lower, fast.upper, q0, q1)
        box = float(np.abs(q1 - q0) @ fast.jrates)
        assert d1 <= box * (1 + 1e-12)
        tighter += d1 < 0.5 * box
        for tau in (1e-3, 0.01, 0.05, 0.2, 0.5):
            change = np.linalg.norm(jac(q0 + tau * (q1 - q0)) - J0)
            worst = max(worst, change / (d1 * tau + 0.5 * A * tau * tau))
    assert worst <= 1.0 and tighter > 100
    # the bound spheres' rates cover their link's spheres (each is a rigid part of the link)
    R = np.empty_like(fast.rates)
    sc.sphere_rates_into(m.chain, m.spheres, fast.lower, fast.upper, R)
    assert np.array_equal(R, fast.rates)


@pytest.mark.parametrize("floor", [RATIO_MARGIN, 16.0])
def test_the_bounded_edge_check_gives_the_sampled_edge_checks_verdicts(mbm, floor):
    """motion_valid_bounded (the samples its bounds prove are not evaluated) against motion_valid (every
    sample) on 700 edges of 0.02–1.5 rad from valid states in the 7 MBM scenes: the same verdict on every
    edge, both verdicts met; at the floor 16 · r_min (0.08) the σ criterion decides many of them (an end floor
    of 0: the endpoint unchecked for σ, as the interior is not)."""
    from pnskit.kernel import sphere_collision as sc

    arm, problems = mbm
    rng = np.random.default_rng(41)
    verdicts = []
    for p in problems:
        checker = ValidityChecker(arm, load_scene(p).obstacles, clearance=0.005)
        fast = compiled_validity(checker)
        assert fast is not None
        lo, up, ch, jc, sp, ob, pa, gr, cl, fl = fast._args(floor)
        Q = arm.random_configuration(rng, 400)
        Q = Q[fast.valid(Q, floor=floor)][:100]
        for q0 in Q:
            step = rng.normal(size=arm.nq)
            q1 = np.clip(q0 + rng.choice([0.02, 0.1, 0.3, 0.7, 1.5]) * step / np.linalg.norm(step), arm.lower,
                         arm.upper)
            for end in (fl, 0.0):
                every = sc.motion_valid(q0, q1, 0.01, lo, up, ch, jc, sp, ob, pa, gr, cl, fl, end)
                bounded = sc.motion_valid_bounded(q0, q1, 0.01, lo, up, ch, jc, sp, ob, pa, gr, cl, fl, end,
                                                  fast.rates, fast.jrates)
                assert every == bounded, (p["scene"], q0.tolist(), q1.tolist())
                verdicts.append(every)
    assert 0.2 < np.mean(verdicts) < 0.9


def test_the_bounded_edge_check_on_an_arm_with_a_prismatic_joint():
    """Fetch (MBM's spherized model: a prismatic torso, 8 joints): motion_valid_bounded against motion_valid on
    160 edges of 0.05–1.5 rad in two of its scenes at two floors (the prismatic joint's rate: 1 per unit, its
    travel in the reach of the joints after it), the same verdicts, both met; and its sphere rates bound the
    spheres' motion (Pinocchio's placements)."""
    from pnskit.kernel import sphere_collision as sc

    arm = load_arm(DATA / "fetch_spherized.urdf")
    assert "prismatic" in arm.joint_types
    problems = json.load(gzip.open(DATA / "mbm_fetch.json.gz", "rt"))["problems"]
    first: dict = {}
    for p in problems:
        first.setdefault(p["scene"], p)
    rng = np.random.default_rng(42)
    verdicts = []
    for p in list(first.values())[:2]:
        fast = compiled_validity(ValidityChecker(arm, load_scene(p).obstacles, clearance=0.005))
        assert fast is not None
        for floor in (RATIO_MARGIN, 16.0):
            lo, up, ch, jc, sp, ob, pa, gr, cl, fl = fast._args(floor)
            Q = arm.random_configuration(rng, 200)
            for q0 in Q[fast.valid(Q, floor=floor)][:40]:
                d = rng.normal(size=arm.nq)
                q1 = np.clip(q0 + rng.choice([0.05, 0.3, 0.7, 1.5]) * d / np.linalg.norm(d), arm.lower, arm.upper)
                every = sc.motion_valid(q0, q1, 0.01, lo, up, ch, jc, sp, ob, pa, gr, cl, fl, fl)
                assert every == sc.motion_valid_bounded(q0, q1, 0.01, lo, up, ch, jc, sp, ob, pa, gr, cl, fl, fl,
                                                        fast.rates, fast.jrates)
                verdicts.append(every)
    assert len(verdicts) == 160 and 0.2 < np.mean(verdicts) < 0.95
    # the sphere rates against Pinocchio's placements over small steps (the torso's included)
    m, cm = fast.model, fast.model.collision
    S, col = m.n_spheres, m.chain[:-1, 34].astype(int)
    for q in arm.random_configuration(rng, 100):
        step = 1e-4 * rng.normal(size=arm.nq)
        q2 = np.clip(q + step, arm.lower, arm.upper)
        moved = np.linalg.norm(np.array([M.translation for M in cm.body_placements(q2)[:S]])
                               - np.array([M.translation for M in cm.body_placements(q)[:S]]), axis=1)
        assert (moved <= (fast.rates[:S] * np.abs(q2 - q)[col][None, :]).sum(axis=1) * (1 + 1e-9) + 1e-15).all()


def test_fetchs_bodies_on_one_joint_get_one_bound_each_and_the_verdicts_stay_coals():
    """Fetch's spherized model carries several URDF links on one joint (head, torso, bellows on the torso
    joint; gripper and fingers on the wrist roll): those joints get one broad-phase bound per link (bound_of;
    the Panda's overlapping hand and link 7 keep one per joint), each enclosing its spheres, and the compiled
    collision verdicts at the 5 mm clearance — broad phase and proven pairs included — equal coal's collision
    query over every pair on 300 seeded random states of an MBM scene, and the brute-force minimum over every
    pair's compiled distance on 3000 (none within TOL)."""
    from pnskit.kernel import sphere_collision as sc

    urdf = DATA / "fetch_spherized.urdf"
    arm = load_arm(urdf)
    p = next(p for p in json.load(gzip.open(DATA / "mbm_fetch.json.gz", "rt"))["problems"]
             if p["scene"].startswith("bookshelf_small"))
    if list(arm.joint_names) != p["joint_names"]:
        arm = load_arm(urdf, locked_joints=[j for j in arm.joint_names if j not in p["joint_names"]])
    checker = ValidityChecker(arm, load_scene(p).obstacles, clearance=0.005)
    fast = compiled_validity(checker)
    assert fast is not None
    m = fast.model
    S = m.n_spheres
    link = [int(g.parentFrame) for g in checker.collision.geometry_model.geometryObjects[:S]]
    joints = m.spheres[:S, 0]
    head = link.index(next(i for i, f in enumerate(arm.model.frames) if f.name == "head_pan_link"))
    assert len(set(joints.tolist())) < len(m.spheres) - S < len(set(link))
    for b in range(S, len(m.spheres)):  # a bound holds one link's spheres or its joint's, in that joint's frame
        mine = np.flatnonzero(m.bound_of == b)
        assert (joints[mine] == m.spheres[b, 0]).all()
        assert len({link[i] for i in mine}) == 1 or set(mine) == set(np.flatnonzero(joints == m.spheres[b, 0]))
        reach = np.linalg.norm(m.spheres[mine, 1:4] - m.spheres[b, 1:4], axis=1) + m.spheres[mine, 4]
        assert (reach <= m.spheres[b, 4]).all()
    on_head = np.flatnonzero(m.bound_of == m.bound_of[head])
    assert {link[i] for i in on_head} == {link[head]} and len(on_head) == 28  # the head alone
    panda = sphere_model(CollisionModel(load_arm(DATA / "panda_spherized.urdf")))
    assert panda is not None and len(panda.spheres) - panda.n_spheres == len(set(panda.spheres[:59, 0].tolist()))
    Q = arm.random_configuration(np.random.default_rng(41), 3000)
    lo, up, ch, jc, sp, ob, grouped, groups, cl, _ = fast._args(RATIO_MARGIN)
    mine_ = np.empty(len(Q), np.bool_)
    sc.states_valid(Q, lo, up, ch, jc, sp, ob, grouped, groups, cl, 0.0, mine_)
    d = m.min_distances(Q)
    keep = np.abs(d - cl) > TOL
    assert keep.sum() > 2900
    assert np.array_equal(mine_[keep], d[keep] >= cl) and mine_.any() and not mine_.all()
    coal_free = np.array([not checker.collision.in_collision(q, cl) for q in Q[:300]])
    assert np.array_equal(mine_[:300][keep[:300]], coal_free[keep[:300]])


def test_the_balanced_rrt_connect_returns_a_coal_valid_seeded_path():
    """CompiledValidity.search (pnskit.kernel.rrt_connect) on an MBM Fetch problem: the path runs from the
    start to the goal, every state along its straight edges (every 0.005 rad) valid by coal and numpy's SVD
    (ValidityChecker.reasons at the search's floor RATIO_MARGIN · r_min, the ends at r_min), and the same
    seed gives the same path."""
    urdf = DATA / "fetch_spherized.urdf"
    arm = load_arm(urdf)
    p = next(p for p in json.load(gzip.open(DATA / "mbm_fetch.json.gz", "rt"))["problems"]
             if p["scene"].startswith("box"))
    qs = np.clip(np.asarray(p["q_start"]), arm.lower, arm.upper)
    qg = np.clip(np.asarray(p["q_goal"]), arm.lower, arm.upper)
    checker = ValidityChecker(arm, load_scene(p).obstacles, clearance=0.005)
    fast = compiled_validity(checker)
    assert fast is not None and fast.is_valid(qs, 1.0) and fast.is_valid(qg, 1.0)
    W = fast.search([qs], [qg], 0.01, seed=3, time_limit=20.0)
    assert W is not None and len(W) >= 2
    assert np.array_equal(W[0], qs) and np.array_equal(W[-1], qg)
    assert np.array_equal(W, fast.search([qs], [qg], 0.01, seed=3, time_limit=20.0))
    S = []
    for a, b in zip(W[:-1], W[1:], strict=True):
        m = max(2, int(np.ceil(np.linalg.norm(b - a) / 0.005)) + 1)
        S.append(a + np.linspace(0.0, 1.0, m)[1:-1, None] * (b - a))
    S = np.vstack(S)
    assert checker.reasons(S, floor=RATIO_MARGIN) == [None] * len(S)
    assert checker.reasons(W[[0, -1]], floor=1.0) == [None, None]


def test_plan_motion_searches_with_the_balanced_rrt_connect_or_with_ompls():
    """On the compiled checks RRTConnect is the balanced compiled search unless compiled_search=False (then
    OMPL's): both plan an MBM Panda problem, say which search ran, and the plans are collision-free by coal."""
    from pnskit.plan import MotionOptions, plan_motion

    arm = load_arm(DATA / "panda_spherized.urdf")
    p = json.load(gzip.open(DATA / "mbm_panda.json.gz", "rt"))["problems"][1]
    obstacles = load_scene(p).obstacles
    checker = ValidityChecker(arm, obstacles, clearance=0.005)
    for compiled, name in ((True, "balanced RRT-Connect (compiled)"), (False, "OMPL RRTConnect")):
        traj = plan_motion(arm, p["q_start"], p["q_goal"], options=MotionOptions(compiled_search=compiled),
                           validity=checker)
        assert traj.success and traj.info["search"] == name and traj.info["validity"] == "compiled spheres"
        assert checker.reasons(traj.q, floor=0.0, clearance=0.0) == [None] * len(traj.q)


def test_the_escapes_closest_distance_on_the_compiled_checks_equals_coals():
    """escape._closest on the sphere model (every pair's compiled distance, capped) against coal's witnesses
    (the same cap) at 40 seeded states within 0.1 rad of an MBM Fetch cage goal inside the 5 mm margin."""
    from pnskit.plan import escape

    urdf = DATA / "fetch_spherized.urdf"
    arm = load_arm(urdf)
    p = next(p for p in json.load(gzip.open(DATA / "mbm_fetch.json.gz", "rt"))["problems"]
             if p["scene"].startswith("cage"))
    qg = np.clip(np.asarray(p["q_goal"]), arm.lower, arm.upper)
    checker = ValidityChecker(arm, load_scene(p).obstacles, clearance=0.005)
    assert compiled_validity(checker) is not None
    below = checker.clearance + 2 * escape.ESCAPE_ROOM
    rng = np.random.default_rng(43)
    Q = np.clip(qg + 0.1 * rng.uniform(-1.0, 1.0, (40, arm.nq)), arm.lower, arm.upper)
    mine = np.array([escape._closest(checker, q) for q in Q])
    coal = np.array([min((w.distance for w in checker.collision.witnesses(q, below)), default=below) for q in Q])
    assert (mine < below).sum() > 20  # near pairs, not only the cap
    assert np.abs(mine - coal).max() < 1e-7
