"""The parts of plan_motion around its search, made cheaper, against what they replaced or an oracle.

Oracles: scipy's CubicSpline and PPoly evaluation (bit for bit), numpy's SVD, coal through Pinocchio (ValidityChecker.reasons
on the coal path), the collision model's own pair list, and a one-candidate-at-a-time faster_detour
written out here (the loop before its probes were batched). On the vendored MotionBenchMaker Panda
(59 spheres) and its scenes.
"""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ompl")

from pnskit import load_arm  # noqa: E402
from pnskit.collision import CollisionModel, _arm_geometry  # noqa: E402
from pnskit.plan import MotionOptions, ValidityChecker, plan_motion  # noqa: E402
from pnskit.plan import detour as detour_module  # noqa: E402
from pnskit.plan import motion as motion_module  # noqa: E402
from pnskit.plan.scene import load_scene  # noqa: E402
from pnskit.plan.shorten import segment_valid  # noqa: E402
from pnskit.plan.sphere_model import compiled_validity, grouping, sphere_model  # noqa: E402
from pnskit.plan.timing import MIN_PER_KNOT, estimate_duration, knot_grid, rest_to_rest_times  # noqa: E402
from pnskit.plan.validity import RATIO_MARGIN  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / "mbm"


@pytest.fixture(scope="module")
def mbm():
    arm = load_arm(DATA / "panda_spherized.urdf")
    problems = json.load(gzip.open(DATA / "mbm_panda.json.gz", "rt"))["problems"]
    first: dict = {}
    for p in problems:
        first.setdefault(p["scene"], p)
    return arm, list(first.values())


def test_the_compiled_spline_values_are_scipys_bit_for_bit():
    """q, q', q'' of plan.timing's one-pass evaluation (kernel.spline_eval) against PPoly.__call__ at 0, 1, 2,
    on seeded splines (CubicSpline's), at random points, the knots and beyond both ends."""
    from scipy.interpolate import CubicSpline

    from pnskit.plan.timing import spline_values

    rng = np.random.default_rng(3)
    for K in range(2, 20):
        Q = rng.normal(size=(K, 7))
        s = np.concatenate([[0.0], np.cumsum(rng.uniform(1e-3, 2.0, size=K - 1))])
        x = np.concatenate([rng.uniform(s[0], s[-1], 300), s, [s[0] - 0.1, s[-1] + 0.1]])
        for spline in (CubicSpline(s, Q, bc_type="not-a-knot"), CubicSpline(s, Q, bc_type="clamped")):
            for ours, nu in zip(spline_values(spline, x), range(3), strict=True):
                assert np.array_equal(ours, spline(x, nu))
    nan = spline_values(CubicSpline(s, Q, bc_type="not-a-knot"), np.array([np.nan, s[1]]))
    assert np.isnan(nan[0][0]).all() and np.isfinite(nan[2][1]).all()


def _estimate_by_numpy(s, Q, v, a, n):
    """estimate_duration's curve as numpy expressions (before the compiled velocity_curve_into), its passes."""
    from scipy.interpolate import CubicSpline

    from pnskit.kernel.speed_passes import speed_passes_into

    spline = CubicSpline(s, Q, bc_type="not-a-knot")
    span = float(s[-1] - s[0])
    g = np.concatenate([np.linspace(s[j], s[j + 1], max(MIN_PER_KNOT, int(math.ceil(n * (s[j + 1] - s[j]) / span)))
                                    + 1)[:-1] for j in range(len(s) - 1)] + [s[-1:]])
    p, c = spline(g, 1), spline(g, 2)
    ap = np.maximum(np.abs(p), 1e-12)
    beta = -c / np.where(p < 0, -ap, ap)
    half = a / ap
    den = beta[:, :, None] - beta[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        meet = np.where(den > 0, (half[:, :, None] + half[:, None, :]) / den, np.inf).min(axis=(1, 2))
    mvc = np.minimum(np.min((v / ap) ** 2, axis=1), meet)
    ds = np.diff(g)
    x = np.zeros(len(g))
    speed_passes_into(np.ascontiguousarray(mvc), np.ascontiguousarray(half), np.ascontiguousarray(beta), ds, x)
    r = np.sqrt(x)
    return g, float(np.sum(2.0 * ds / (r[:-1] + r[1:])))


def test_the_knot_grid_and_the_duration_estimate_equal_their_numpy_forms_bit_for_bit(mbm):
    """knot_grid (one vectorised pass) against the per-interval np.linspace it replaces, estimate_duration
    (its curve compiled) against the numpy expressions, on seeded paths of 2–13 knots at the Panda's limits."""
    arm = mbm[0]
    v, a = arm.velocity_limit, arm.acceleration_limit
    rng = np.random.default_rng(9)
    for K in range(2, 14):
        Q = np.cumsum(rng.normal(size=(K, arm.nq)) * 0.3, axis=0)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])
        for n in (64, 200):
            g, t = _estimate_by_numpy(s, Q, v, a, n)
            assert np.array_equal(knot_grid(s, n), g)
            assert estimate_duration(s, Q, v, a, n=n) == t


def test_the_sharp_ratio_test_never_accepts_at_or_below_the_ratio_and_decides_more():
    """ratio_at_least(J, b) True only where numpy's σ_min/σ_max > b; on J with ratios near b it accepts
    every J the Frobenius test accepts, and more; a zero or NaN J is undecided."""
    from pnskit.kernel.ratio_bound import ratio_at_least
    from pnskit.kernel.sphere_collision import well_conditioned

    rng = np.random.default_rng(11)
    sharp = frobenius = 0
    for _ in range(1500):
        U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
        V, _ = np.linalg.qr(rng.normal(size=(7, 7)))
        sv = np.sort(rng.uniform(0.05, 2.0, size=6))[::-1]
        sv[-1] = sv[0] * 10.0 ** rng.uniform(-4, -0.3)
        J = np.ascontiguousarray(U @ np.diag(sv) @ V[:6] * 10.0 ** rng.uniform(-3, 3))
        s = np.linalg.svd(J, compute_uv=False)
        ratio = s[-1] / s[0]
        b = ratio * rng.uniform(0.5, 1.05)
        ok = ratio_at_least(J, b)
        if ok:
            assert ratio > b
        f = well_conditioned(J, b)
        assert not f or ok  # the sharp test decides every row the Frobenius one does
        sharp += ok
        frobenius += f
    assert sharp > 1.2 * frobenius > 0
    assert not ratio_at_least(np.zeros((6, 7)), 1e-3)
    assert not ratio_at_least(np.full((6, 7), np.nan), 1e-3)
    assert not ratio_at_least(np.ones((6, 5)), 1e-3)  # tall: undecided


def test_the_trajectory_kinematics_with_the_sharp_test_equal_the_svd_minimum(mbm):
    """min_ratio_kinematics of kernel.ratio_bound: the minimum equal to ValidityChecker.min_ratio (bit for bit)
    and to numpy's SVD (1e-12), J and p bit for bit the batched Jacobians', R Pinocchio's (1e-12), on random
    rows, a line through a singular pose and a planned MBM trajectory, at several strides."""
    import pinocchio as pin

    from pnskit.kernel import jacobians_batch
    from pnskit.kernel.ratio_bound import min_ratio_kinematics

    arm, problems = mbm
    checker = ValidityChecker(arm, collision=False)
    data, fid = arm.model.createData(), arm.model.getFrameId(arm.end_frame)
    rng = np.random.default_rng(23)
    line = np.linspace(-0.3, 0.3, 41)[:, None] * rng.normal(size=arm.nq)  # through the zero pose (singular)
    traj = plan_motion(arm, problems[3]["q_start"], problems[3]["q_goal"], load_scene(problems[3]).obstacles)
    assert traj.success
    for rows in (arm.random_configuration(rng, 300), line, line[:1], traj.q):
        Q = np.ascontiguousarray(rows)
        J_ref, P_ref = jacobians_batch(Q, checker.kernel.chain, False)
        R0 = np.empty((len(Q), 3, 3))
        for n, q in enumerate(Q):
            pin.framesForwardKinematics(arm.model, data, q)
            R0[n] = data.oMf[fid].rotation
        s = np.linalg.svd(J_ref, compute_uv=False)
        for stride in (1, 7, 32, 10_000):
            J, P, R = np.empty((len(Q), 6, arm.nq)), np.empty((len(Q), 3)), np.empty((len(Q), 3, 3))
            ratio = min_ratio_kinematics(Q, checker.kernel.chain, stride, J, P, R)
            assert ratio == checker.min_ratio(Q)
            assert abs(ratio - (s[:, -1] / s[:, 0]).min()) <= 1e-12 * max(ratio, 1e-3)
            assert np.array_equal(J, J_ref) and np.array_equal(P, P_ref) and np.abs(R - R0).max() < 1e-12
    assert math.isclose(traj.info["min_ratio"], checker.min_ratio(traj.q), rel_tol=0, abs_tol=0)


def test_the_collision_model_adds_its_obstacle_pairs_at_first_use_in_its_order(mbm):
    """Built without the obstacle pairs in Pinocchio's GeometryModel; the first read of geometry_model adds
    them: its pair list then equals _pair_index (self pairs, then per obstacle every moving body), the names
    of pairs those of the bodies, and the collision query sees every pair."""
    arm, problems = mbm
    p = problems[0]
    cm = CollisionModel(arm, load_scene(p).obstacles)
    assert cm._pending < len(cm._pair_index)  # nothing added yet
    gm = cm.geometry_model
    listed = [(int(c.first), int(c.second)) for c in gm.collisionPairs]
    assert listed == [tuple(x) for x in cm._pair_index]
    names = [g.name for g in gm.geometryObjects]
    assert cm.names == tuple(names)
    assert cm.pairs == tuple((names[i], names[j]) for i, j in cm._pair_index)
    moving = [i for i in range(cm.n_arm) if cm._joint[i] != 0]
    n_self = len(cm._pair_index) - len(moving) * len(cm.obstacles)
    assert cm._pair_index[n_self:] == [(i, cm.n_arm + k) for k in range(len(cm.obstacles)) for i in moving]
    rng = np.random.default_rng(5)
    for q in arm.random_configuration(rng, 40):  # the query over every pair = the smallest distance's verdict
        d = cm.distances(q)
        if np.abs(d).min() > 1e-6:
            assert cm.in_collision(q, 0.0) == bool((d < 0).any())


def test_the_sphere_model_cached_per_arm_equals_the_model_read_afresh(mbm):
    """In every scene: the spheres, obstacle rows, pairs (the collision model's, remapped) and their grouping
    equal those of a model built on an uncached geometry (read from its geometry objects) and the grouping
    of the whole pair list computed at once."""
    arm, problems = mbm
    for p in problems:
        obstacles = load_scene(p).obstacles
        cached = sphere_model(CollisionModel(arm, obstacles))
        fresh_cm = CollisionModel(arm, obstacles, geometry_model=_arm_geometry(arm))
        fresh = sphere_model(fresh_cm)
        assert cached is not None and fresh is not None
        for name in ("spheres", "obstacles", "pairs", "grouped", "groups", "chain", "order"):
            a, b = getattr(cached, name), getattr(fresh, name)
            assert a.dtype == b.dtype and np.array_equal(a, b), (p["scene"], name)
        S, G = cached.n_spheres, len(cached.spheres)
        pairs = np.array(fresh_cm._pair_index, dtype=np.int64)
        pairs[pairs[:, 1] >= S, 1] += G - S
        order, groups = grouping(cached.spheres, pairs, cached.bound_of)
        assert np.array_equal(cached.pairs, pairs) and np.array_equal(cached.order, order)
        assert np.array_equal(cached.groups, groups) and np.array_equal(cached.grouped, pairs[order])


def test_the_verification_on_the_kept_pairs_gives_coals_verdicts(mbm):
    """CompiledValidity.reasons (the screen on the pairs the state checks keep, coal on those within NEAR)
    equals ValidityChecker.reasons on the coal path, on random configurations and on configurations
    bisected to within ~0.1 mm of contact, where NEAR (10 µm) leaves some to the compiled distance alone (rows
    within 1e-6 m of the clearance are not compared)."""
    arm, problems = mbm
    rng = np.random.default_rng(31)
    near_contact = compared = 0
    for p in problems:
        checker = ValidityChecker.from_options(arm, load_scene(p).obstacles)
        fast = compiled_validity(checker)
        assert fast is not None
        Q = list(arm.random_configuration(rng, 40))
        free = [q for q in Q if not checker.collision.in_collision(q, checker.clearance)]
        hit = [q for q in Q if checker.collision.in_collision(q, checker.clearance)]
        for a, b in zip(free[:12], hit[:12], strict=False):  # to the boundary between them
            lo, hi = 0.0, 1.0
            for _ in range(16):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if not checker.collision.in_collision(a + mid * (b - a), checker.clearance) \
                    else (lo, mid)
            Q += [a + lo * (b - a), a + hi * (b - a)]
            near_contact += 2
        Q = np.ascontiguousarray(Q)
        d = fast.model.min_distances(Q)
        keep = np.abs(d - checker.clearance) > 1e-6
        got, ref = fast.reasons(Q[keep]), checker.reasons(Q[keep])
        assert got == ref, p["scene"]
        compared += int(keep.sum())
    assert near_contact >= 50 and compared >= 300


def _one_by_one_detour(W, checker, resolution, v, a, seed):
    """faster_detour as it was before its probes were batched: every candidate drawn, probed and checked in turn."""
    D = detour_module
    qa, qb = W[0], W[-1]
    times = rest_to_rest_times(qb - qa, v, a)
    bound = float(times.max(initial=0.0))
    before = D._estimate(W, v, a)
    if len(W) <= 2 or bound <= 0 or before <= (1.0 + D.GOOD) * bound:
        return W, (False, bound, before, before, 0, 0)
    slack = 1.0 - times / bound
    rng = np.random.default_rng(seed)
    state = compiled_validity(checker) or checker
    best, best_t, tried, valid = None, before, 0, 0
    for radius in D.RADII:
        for _ in range(D.PER_RADIUS):
            u = slack * rng.normal(size=len(qa))
            lam = rng.uniform(0.1, 0.9)
            norm = float(np.linalg.norm(u))
            if not math.isfinite(norm) or norm <= 0:
                continue
            tried += 1
            w = np.clip(qa + lam * (qb - qa) + (radius / norm) * u, checker.arm.lower, checker.arm.upper)
            probes = [w] + [x + f * (y - x) for f in (0.5, 0.25, 0.75) for x, y in ((qa, w), (w, qb))]
            if not all(state.is_valid(np.ascontiguousarray(x), floor=RATIO_MARGIN) for x in probes):
                continue
            if not all(segment_valid(checker, x, y, r) for r in (D.SCREEN * resolution, resolution)
                       for x, y in ((qa, w), (w, qb))):
                continue
            valid += 1
            C = np.array([qa, w, qb])
            t = D._estimate(C, v, a)
            if t < best_t:
                best, best_t = C, t
            if valid >= D.EVALUATIONS or best_t <= (1.0 + D.GOOD) * bound:
                break
        else:
            continue
        break
    if best is None or best_t > (1.0 - D.GAIN) * before:
        return W, (False, bound, before, before, tried, valid)
    return best, (True, bound, before, best_t, tried, valid)


def test_the_batched_detour_equals_the_one_by_one_loop(mbm, monkeypatch):
    """On the paths faster_detour gets in three MBM problems, and on those paths with their middle waypoint
    pushed 0.3 rad aside (slower: more candidates valid), the same polyline and the same record."""
    arm, problems = mbm
    seen: list = []
    original = motion_module.faster_detour

    def grab(W, checker, resolution, v, a, *, seed=0):
        seen.append((np.array(W), checker, resolution, v, a, seed))
        return original(W, checker, resolution, v, a, seed=seed)

    monkeypatch.setattr(motion_module, "faster_detour", grab)
    for p in problems[:3]:
        assert plan_motion(arm, p["q_start"], p["q_goal"], load_scene(p).obstacles,
                           MotionOptions(time_limit=5.0)).success
    for W, checker, resolution, v, a, seed in seen:
        bent = W.copy()
        bent[len(W) // 2] = np.clip(bent[len(W) // 2] + 0.3, arm.lower, arm.upper)
        for path in (W, bent):
            got, record = detour_module.faster_detour(path, checker, resolution, v, a, seed=seed)
            ref, fields = _one_by_one_detour(path, checker, resolution, v, a, seed)
            assert np.array_equal(got, ref)
            assert (record.replaced, record.bound, record.before, record.after, record.tried, record.valid) == fields
    assert len(seen) == 3
