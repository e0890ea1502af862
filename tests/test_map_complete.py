"""The complete map of the RTR⁶ arm: the families Table 1 lacks, proved and checked numerically."""

import numpy as np
import pytest
import sympy as sp

from pnskit.arm import load_arm
from pnskit.singularity import PUBLISHED, classify, relative_min_singular_values, symbolic
from pnskit.singularity.complete import COMPLETE, MISSING
from pnskit.singularity.discover import analyse_members


@pytest.fixture(scope="module")
def arm():
    return load_arm()


def test_complete_is_published_plus_missing():
    assert [m.name for m in COMPLETE] == [m.name for m in PUBLISHED] + ["W0", "W90", "WE0", "WEπ"]
    for m in COMPLETE:
        for attr in ("name", "kind", "rule", "source", "subspace", "subspace_indices", "branches"):
            assert getattr(m, attr) is not None


@pytest.mark.parametrize("m", COMPLETE, ids=lambda m: m.name)
def test_every_member_verified_singular_on_200_samples(arm, m):
    Q = m.sample(200, 11)
    assert m.contains(Q, 1e-9).all()
    ratio = relative_min_singular_values(arm, Q)
    assert ratio.max() <= 1e-9
    # every branch (sign variant) is represented among the samples
    assert len(np.unique(m.distance(Q)[2])) == len(m.branches)


@pytest.mark.parametrize("m", MISSING, ids=lambda m: m.name)
def test_missing_families_are_new_and_two_dimensional(arm, m):
    Q = m.sample(200, 3)
    on_table1 = np.array([any(p.contains(q, 1e-6) for p in PUBLISHED) for q in Q])
    assert on_table1.mean() < 0.05  # generic members are not in Table 1
    a = analyse_members(arm, Q[:40])
    # dimension 5 in the 8-D space: TR, TL, WP free + 2 in (SH, UA, EL, LA, WT)
    assert np.bincount(a.dimension).argmax() == 5
    assert m.dimension == 5


def test_leaving_a_family_leaves_the_singular_set(arm):
    """Move off W90 along the relation's gradient: σ_min/σ_max grows linearly (so the checks can fail)."""
    m = MISSING[1]
    Q = m.sample(50, 1)
    grad = m.relation.grad(Q)
    grad[:, [2, 6]] = 0.0
    grad /= np.linalg.norm(grad, axis=1, keepdims=True)
    ratio = relative_min_singular_values(arm, Q + 1e-3 * grad)
    assert ratio.min() > 1e-6
    assert not m.contains(Q + 1e-3 * grad, 1e-6).any()


@pytest.mark.parametrize("row,family", [("A2", "W0"), ("A3", "W0"), ("A5", "W0"), ("A4", "W90"), ("A6", "W90")])
def test_table1_wrist_rows_are_slices(row, family):
    a = next(m for m in PUBLISHED if m.name == row)
    w = next(m for m in MISSING if m.name == family)
    Q = a.sample(200, 2)
    assert w.contains(Q, 1e-9).all()


def test_a1_is_a_slice_of_the_elbow_families():
    a1 = next(m for m in PUBLISHED if m.name == "A1")
    Q = a1.sample(200, 2)
    on = MISSING[2].contains(Q, 1e-9) | MISSING[3].contains(Q, 1e-9)
    assert on.all()


def test_classify_complete_names_new_families():
    q = MISSING[0].sample(1, 5)[0]
    assert classify(q) == []
    assert "W0" in classify(q, complete=True)


def test_distance_offsets_land_on_the_family(arm):
    Q = arm.random_configuration(4, 30)
    for m in MISSING:
        d, off, b = m.distance(Q)
        assert d.shape == (30,) and off.shape == (30, 8) and b.shape == (30,)
        assert m.contains(Q + off, 1e-9).all()
        assert np.allclose(np.linalg.norm(off, axis=1), d)
        assert d.max() <= np.pi * np.sqrt(len(m.subspace))  # foot points stay near (offsets wrapped)
        assert np.all(off[:, [0, 1, 7]] == 0)  # zero outside S
        assert relative_min_singular_values(arm, Q + off).max() < 1e-9
        # members are at distance 0
        Qm = m.sample(10, 1)
        assert m.distance(Qm)[0].max() < 1e-9


@pytest.mark.parametrize("name", list(symbolic.relation_expressions()))
def test_symbolic_proof_each_branch(name):
    assert symbolic.check_family(name)
    assert symbolic.check_not_singular(name)


def test_symbolic_proof_rejects_a_wrong_relation(monkeypatch):
    exprs = symbolic.relation_expressions()
    pins, rel = exprs["W90"]
    wrong = rel.subs(symbolic.d4, 2 * symbolic.d4)
    monkeypatch.setattr(symbolic, "relation_expressions", lambda: {"bad": (pins, wrong)})
    assert not symbolic.check_family("bad")


def test_numeric_relations_match_the_symbolic_ones(arm):
    """complete.py's numpy relations equal symbolic.py's polynomials with the model's lengths."""
    from pnskit.singularity import arm_lengths

    L = arm_lengths(arm)
    exprs = symbolic.relation_expressions()
    rng = np.random.default_rng(0)
    Q = rng.uniform(-np.pi, np.pi, size=(20, 8))
    for fam, key in zip(MISSING, ["W0", "W90", "WE0", "WEπ"]):
        _, rel = exprs[key]
        subs = {symbolic.d3: L["d3"], symbolic.d4: L["d4"], symbolic.d5: L["d5"]}
        f = sp.lambdify([v for q in (symbolic.SH, symbolic.UA, symbolic.EL, symbolic.LA) for v in symbolic.CS[q]],
                        rel.subs(subs), "numpy")
        args = [g(Q[:, i]) for i in (2, 3, 4, 5) for g in (np.cos, np.sin)]
        assert np.allclose(f(*args), fam.relation.f(Q), atol=1e-12)


def test_replacement_joint_argument_fails_on_w90(arm):
    """Section 3, Case 2 claims a singular wrist needs ≥ 2 non-candidate joints among TR, SH,
    UA, EL (axis parallel to the wrist plane, nᵀt_k = 0) unless L1–L4 holds. On W90 members
    no joint is a non-candidate and C keeps its full linear reserve, yet J is singular."""
    Q = MISSING[1].sample(100, 8)
    for q in Q:
        J = arm.jacobian(q, "C")
        n = np.cross(J[3:, 5], J[3:, 6])
        n /= np.linalg.norm(n)
        nt = np.abs(n @ J[3:, [0, 2, 3, 4]])
        assert np.sum(nt < 1e-9) < 2  # fewer than the two non-candidates the paper requires
        assert np.linalg.matrix_rank(J[:3, :5], 1e-9) == 3  # not L1–L4
    nts = np.array([np.abs(np.cross(arm.jacobian(q, "C")[3:, 5], arm.jacobian(q, "C")[3:, 6]) @ arm.jacobian(q, "C")[3:, [0, 2, 3, 4]]) for q in Q])
    assert np.mean(np.all(nts > 1e-3, axis=1)) > 0.9  # typically all four are candidates
    assert relative_min_singular_values(arm, Q).max() < 1e-9
