"""Distances to the singular manifolds (eqs. 9–10) against brute force and the SVD of J."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import minimize

import pnskit
from pnskit.avoidance import ON_SINGULARITY, SingularityDistance
from pnskit.singularity import PUBLISHED, classify, relative_sigma_min, wrap_angle
from pnskit.singularity.verify import SINGULAR_RATIO

NAMES = [m.name for m in PUBLISHED]




def _near_manifold_configs(rng, n_per=6, spread=0.4):
    """Configurations near every manifold (samples + noise) and uniform ones."""
    Q = [rng.uniform(-math.pi, math.pi, (40, 8))]
    for m in PUBLISHED:
        S = m.sample(n_per, rng)
        Q.append(S + rng.normal(0, spread, S.shape))
    Q = np.vstack(Q)
    Q[:, 1] = rng.uniform(0, 0.6, len(Q))  # TL within its range
    return Q


def _brute_force_branch_distance(branch, q):
    """Distance to one branch by enumerating the 2π lattice and projecting with pinv.

    Independent of the production formula: no wrapping, no use of the
    orthogonality of the conditions (a generic least-norm projection onto the
    affine set C p = v + 2πn).
    """
    C, v = branch.matrix, branch.values
    P = np.linalg.pinv(C)
    shifts = 2 * math.pi * np.array(list(itertools.product((-2, -1, 0, 1, 2), repeat=len(v))))
    R = (C @ q - v)[None, :] - shifts  # (L, k): residual for every lattice instance
    steps = R @ P.T  # (L, nq): q − p
    return float(np.min(np.linalg.norm(steps, axis=1)))


def test_fast_path_equals_manifold_distance(sd):
    Q = _near_manifold_configs(np.random.default_rng(0))
    d, off, br = sd.all_distances(Q)
    for i, m in enumerate(PUBLISHED):
        dm, om, bm = m.distance(Q)
        np.testing.assert_allclose(d[:, i], dm, atol=1e-14)
        np.testing.assert_allclose(off[:, i], om, atol=1e-14)
        # branch index may differ only at exact ties
        srt = np.sort(np.stack([b.distance(Q) for b in m.branches], 1), 1)
        tie = np.isclose(srt[:, 1] - srt[:, 0], 0)
        assert np.all((br[:, i] == bm) | tie)


def test_distance_matches_lattice_brute_force(sd):
    rng = np.random.default_rng(1)
    Q = _near_manifold_configs(rng, n_per=2)
    d, off, _ = sd.all_distances(Q)
    for i, m in enumerate(PUBLISHED):
        for k, q in enumerate(Q[::3]):
            bf = min(_brute_force_branch_distance(b, q) for b in m.branches)
            assert d[3 * k, i] == pytest.approx(bf, abs=1e-12), (m.name, q)


def test_distance_matches_scipy_minimisation(sd):
    """SLSQP on ‖p − q‖² subject to the (unwrapped) conditions of the branch the formula picks,
    started far from the answer: the optimiser finds the same nearest point."""
    rng = np.random.default_rng(2)
    for m in PUBLISHED:
        q = m.sample(1, rng)[0] + rng.normal(0, 0.3, 8)
        nearest = sd.per_manifold(q)
        mine = next(n for n in nearest if n.name == m.name)
        br = m.branches[mine.branch]
        target = q + mine.offset  # the lattice instance of the branch the formula found
        rhs = br.matrix @ target
        res = minimize(
            lambda p: float(np.sum((p - q) ** 2)),
            q + rng.normal(0, 1.0, 8),
            jac=lambda p: 2 * (p - q),
            constraints=[{"type": "eq", "fun": lambda p: br.matrix @ p - rhs, "jac": lambda p: br.matrix}],
            method="SLSQP",
            options={"ftol": 1e-15, "maxiter": 200},
        )
        assert res.success, res.message
        assert math.sqrt(res.fun) == pytest.approx(mine.distance, abs=1e-7)
        np.testing.assert_allclose(res.x, target, atol=1e-6)


def test_dense_manifold_samples_are_never_closer(sd):
    """Direct geometry: no sampled singular point is nearer (wrapped, in S) than d."""
    rng = np.random.default_rng(3)
    for m in PUBLISHED:
        S = m.sample(1500, rng)
        for q in m.sample(3, rng) + rng.normal(0, 0.25, (3, 8)):
            d = next(n.distance for n in sd.per_manifold(q) if n.name == m.name)
            diff = wrap_angle(S - q)[:, m.subspace_indices]
            assert np.min(np.linalg.norm(diff, axis=1)) >= d - 1e-12


def test_direction_is_unit_and_points_to_a_numerically_singular_point(arm, sd):
    rng = np.random.default_rng(4)
    for m in PUBLISHED:
        for q in m.sample(4, rng) + rng.normal(0, 0.2, (4, 8)):
            q[1] = 0.3
            n = next(x for x in sd.per_manifold(q) if x.name == m.name)
            assert np.linalg.norm(n.direction) == pytest.approx(1.0, abs=1e-12)
            # zero outside S
            outside = np.setdiff1d(np.arange(8), m.subspace_indices)
            assert np.all(n.direction[outside] == 0)
            qs = q + n.distance * n.direction
            assert m.contains(qs, tol=1e-9)
            assert m.name in classify(qs, tol=1e-9)
            assert relative_sigma_min(arm, qs)[0] <= SINGULAR_RATIO
            # and q itself is regular (σ ratio well above the singular threshold)
            if n.distance > 0.05:
                assert relative_sigma_min(arm, q)[0] > 1e3 * SINGULAR_RATIO


def test_direction_is_minus_gradient_of_distance(sd):
    rng = np.random.default_rng(5)
    for m in PUBLISHED:
        q = m.sample(1, rng)[0] + rng.normal(0, 0.2, 8)
        i = NAMES.index(m.name)
        dist = lambda x: sd.all_distances(x[None])[0][0, i]  # noqa: E731
        h = 1e-6
        g = np.array([(dist(q + h * e) - dist(q - h * e)) / (2 * h) for e in np.eye(8)])
        n = next(x for x in sd.per_manifold(q) if x.name == m.name)
        np.testing.assert_allclose(g, -n.direction, atol=1e-7)


def test_a5_distance_is_the_rotated_coordinate(sd):
    """A5 (SH=0, EL=0, WT=0 branch): d = |wrap(UA + LA)|/√2 — the axis u = (UA+LA)/√2."""
    i = NAMES.index("A5")
    for ua, la in [(0.1, 0.05), (-0.2, 0.12), (0.3, -0.41)]:
        q = np.array([0.5, 0.3, 0.0, ua, 0.0, la, 0.0, 0.7])
        d = sd.all_distances(q[None])[0][0, i]
        assert d == pytest.approx(abs(ua + la) / math.sqrt(2), abs=1e-14)
        # the rotation R = [[1, 1], [-1, 1]]/√2 is orthonormal with det +1 and maps the
        # relation onto its first axis
        R = np.array([[1.0, 1.0], [-1.0, 1.0]]) / math.sqrt(2)
        assert np.allclose(R @ R.T, np.eye(2)) and np.linalg.det(R) == pytest.approx(1.0)
        u = (R @ np.array([ua, la]))[0]
        assert d == pytest.approx(abs(u), abs=1e-14)


def test_nearest_over_the_map_and_batch(sd):
    rng = np.random.default_rng(6)
    Q = _near_manifold_configs(rng, n_per=3)
    names, d, dS = sd.nearest_batch(Q)
    dall = sd.all_distances(Q)[0]
    np.testing.assert_allclose(d, dall.min(axis=1), atol=1e-15)
    for k in range(0, len(Q), 7):
        name, dk, dSk = sd(Q[k])
        assert name == names[k] and dk == pytest.approx(d[k], abs=1e-15)
        np.testing.assert_allclose(dSk, dS[k], atol=1e-15)
        assert sd.nearest(Q[k]).name == name
        within = sd.within(Q[k], 0.5)
        assert [w.name for w in within] == [NAMES[j] for j in np.argsort(dall[k]) if dall[k, j] < 0.5]


def test_on_the_manifold_direction_is_zero_not_nan(sd):
    q = np.array([0.2, 0.3, 0.0, 0.0, 0.0, 0.4, 1.0, 0.2])  # L2
    name, d, dS = sd(q)
    assert name == "L2" and d == 0.0
    assert np.all(dS == 0) and np.isfinite(dS).all()
    n = sd.nearest(q)
    assert n.on_singularity and d <= ON_SINGULARITY
    _, dd, dSb = sd.nearest_batch(q[None])
    assert dd[0] == 0 and np.all(dSb == 0)


class _Wrapped:
    """A non-Manifold object with the same interface (the complete map's families may be such)."""

    def __init__(self, m):
        self.m, self.name = m, m.name + "*"

    def distance(self, Q):
        return self.m.distance(Q)


def test_generic_members_use_their_own_distance(sd):
    mixed = SingularityDistance([PUBLISHED[0], _Wrapped(PUBLISHED[1])], joint_names=PUBLISHED[0].joint_names)
    Q = _near_manifold_configs(np.random.default_rng(7), n_per=2)
    d = mixed.all_distances(Q)[0]
    ref = sd.all_distances(Q)[0]
    np.testing.assert_allclose(d, ref[:, :2], atol=1e-15)
    name, _, _ = mixed(PUBLISHED[1].sample(1, 0)[0] + 0.01)
    assert name == "L2*"


def test_default_map_is_complete_when_available():
    sd = SingularityDistance()
    try:
        from pnskit.singularity.complete import COMPLETE
    except ImportError:
        assert sd.names == tuple(NAMES)
    else:
        assert sd.names == tuple(m.name for m in COMPLETE)
        assert set(NAMES) <= set(sd.names)


@pytest.mark.parametrize(
    "bad", [np.full(8, np.nan), np.zeros(7), np.zeros((2, 8)), "abc", [0, 0, 0, 0, 0, 0, 0, np.inf]]
)
def test_bad_configuration_raises(sd, bad):
    with pytest.raises(ValueError):
        sd(bad)


def test_bad_batch_and_map_raise(sd):
    with pytest.raises(ValueError):
        sd.nearest_batch(np.zeros(8))
    with pytest.raises(ValueError):
        sd.nearest_batch(np.full((3, 8), np.nan))
    with pytest.raises(ValueError):
        SingularityDistance([])
    with pytest.raises(ValueError):
        SingularityDistance([PUBLISHED[0], PUBLISHED[0]])
    with pytest.raises(ValueError):
        SingularityDistance([object()])


# ------------------------------------------------ complete map (relation families)
def _complete():
    try:
        from pnskit.singularity.complete import COMPLETE
    except ImportError:
        pytest.skip("pnskit.singularity.complete not available")
    return COMPLETE


def test_relation_families_point_to_singular_points(arm):
    COMPLETE = _complete()
    sd = SingularityDistance(COMPLETE)
    rng = np.random.default_rng(8)
    fams = [m for m in COMPLETE if not hasattr(m, "matrix") and m.name not in NAMES]
    assert fams
    for m in fams:
        for q in m.sample(3, rng) + rng.normal(0, 0.05, (3, 8)):
            q[1] = 0.3
            n = next(x for x in sd.per_manifold(q) if x.name == m.name)
            assert np.linalg.norm(n.direction) == pytest.approx(1.0, abs=1e-12)
            qs = q + n.offset
            assert relative_sigma_min(arm, qs)[0] <= SINGULAR_RATIO
            # d is at least the pinned-joint part (the pruning bound) and at most the
            # distance to the sampled member we started from
            i = sd.names.index(m.name)
            assert sd._slow_lower_bound(i, q) <= n.distance + 1e-15


def test_pruned_queries_agree_with_the_full_evaluation():
    COMPLETE = _complete()
    sd = SingularityDistance(COMPLETE)
    rng = np.random.default_rng(9)
    fams = [m for m in COMPLETE if m.name not in NAMES]
    Q = np.vstack([rng.uniform(-math.pi, math.pi, (15, 8))] + [m.sample(3, rng) + rng.normal(0, 0.1, (3, 8)) for m in fams])
    d = sd.all_distances(Q)[0]
    for k, q in enumerate(Q):
        name, dk, _ = sd(q)
        assert dk == pytest.approx(d[k].min(), abs=1e-12)
        idx, dw, dS = sd.within_arrays(q, 0.3)
        assert set(idx.tolist()) == set(np.flatnonzero(d[k] < 0.3).tolist())
        if idx.size:
            np.testing.assert_allclose(np.linalg.norm(dS, axis=1), 1.0, atol=1e-12)
        if k % 4 == 0:
            full = [n for n in sd.per_manifold(q) if n.distance < 0.3]
            fast = sd.within(q, 0.3)
            assert [(n.name, n.branch) for n in fast] == [(n.name, n.branch) for n in full]
            for a_, b_ in zip(fast, full):
                assert a_.distance == pytest.approx(b_.distance, abs=1e-12)
                np.testing.assert_allclose(a_.direction, b_.direction, atol=1e-12)


def test_lipschitz_skip_never_misses_a_manifold():
    """A random walk in and out of the zones: the cheap skip (1-Lipschitz bound from the last full
    evaluation) returns exactly the manifolds a full evaluation finds within the radius."""
    sd = SingularityDistance(PUBLISHED)
    rng = np.random.default_rng(10)
    walk = np.cumsum(rng.normal(0, 0.01, (600, 8)), axis=0) + PUBLISHED[1].sample(1, rng)
    d = sd.all_distances(walk)[0]
    skipped = 0
    for k, q in enumerate(walk):
        before = sd.evaluations
        idx, dw, _ = sd.within_arrays(q, 0.3)
        skipped += sd.evaluations == before
        assert set(idx.tolist()) == set(np.flatnonzero(d[k] < 0.3).tolist())
        np.testing.assert_allclose(np.sort(dw), np.sort(d[k][d[k] < 0.3]), atol=1e-12)
    assert 0 < skipped < len(walk)  # the skip was exercised, and so was the full path


def test_nearest_batch_pruning_changes_nothing():
    """nearest_batch skips relation families by a pinned-joint lower bound: same answer as all_distances."""
    from pnskit.singularity import COMPLETE

    arm = pnskit.load_arm()
    full = SingularityDistance(COMPLETE)
    rng = np.random.default_rng(3)
    Q = np.vstack([arm.random_configuration(rng, 300)]
                  + [m.sample(40, rng) + rng.normal(scale=0.05, size=(40, 8)) for m in COMPLETE])
    names, d, d_S = full.nearest_batch(Q)
    D, off, _ = full.all_distances(Q)
    k = D.argmin(axis=1)
    np.testing.assert_allclose(d, D[np.arange(len(Q)), k], atol=1e-14)
    assert list(names) == [full.names[i] for i in k]
    assert {n for n in names} >= {"W0", "W90", "WE0", "WEπ"}  # the families were not all skipped


def test_the_lipschitz_references_smallest_distance_is_numpys_minimum():
    """distance._smallest (Python's min on the list) against numpy's reduction: random distances,
    infinite entries, a NaN anywhere, no entries."""
    import math

    from pnskit.avoidance.distance import _smallest

    rng = np.random.default_rng(21)
    for n in (1, 2, 7, 14):
        a = rng.uniform(0.0, 3.0, n)
        assert _smallest(a) == float(a.min())
        a[rng.integers(n)] = np.inf
        assert _smallest(a) == float(a.min())
        a[rng.integers(n)] = np.nan
        assert math.isnan(_smallest(a)) and math.isnan(float(a.min()))
    assert _smallest(np.zeros(0)) == math.inf
