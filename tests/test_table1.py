"""Table 1 as executable rules, checked against the numerical SVD of J."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pnskit.singularity import PUBLISHED, arm_lengths, classify, classify_many, relative_sigma_min, wrap_angle
from pnskit.singularity.verify import SINGULAR_RATIO

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"



def test_ten_published_manifolds():
    assert [m.name for m in PUBLISHED] == ["L1", "L2", "L3", "L4", "A1", "A2", "A3", "A4", "A5", "A6"]
    for m in PUBLISHED:
        assert m.kind == ("positioning" if m.name[0] == "L" else "wrist")


def test_l4_angle_comes_from_the_model(arm):
    d = arm_lengths(arm)
    alpha = math.atan(d["d3"] / d["d4"])
    assert alpha == pytest.approx(math.atan(0.75), abs=1e-12)
    L4 = PUBLISHED[3]
    el = set(np.round(L4.pinned["EL"], 9))
    expected = {round(float(wrap_angle(v)), 9) for v in (-alpha, -alpha + math.pi, alpha, alpha + math.pi)}
    assert el == expected
    # the UA sign goes with the EL sign as printed: UA=+π/2 with EL=−atan|d3/d4|
    q = np.zeros(8)
    q[2], q[3], q[4] = math.pi / 2, math.pi / 2, -alpha
    assert classify(q) == ["L4"]
    q[4] = +alpha
    assert "L4" not in classify(q)


def test_subspaces_and_relations():
    by = {m.name: m for m in PUBLISHED}
    assert by["L1"].subspace == ("SH", "UA", "EL")
    assert by["A1"].subspace == ("UA", "EL", "LA", "WT")
    assert by["A5"].subspace == ("SH", "UA", "EL", "LA", "WT")
    assert set(by["A5"].relations) == {"UA+LA=0", "UA+LA=π", "UA-LA=0", "UA-LA=π"}
    assert set(by["A6"].relations) == set(by["A5"].relations)
    assert "LA" not in by["A5"].pinned and "UA" not in by["A5"].pinned
    for m in PUBLISHED:
        assert not set(m.subspace) & {"TR", "TL", "WP"}


@pytest.mark.parametrize("manifold", PUBLISHED, ids=lambda m: m.name)
def test_every_sign_variant_is_singular(arm, manifold):
    """≥ 200 samples with random free joints on every branch: σ_min/σ_max ≤ 1e-9."""
    rng = np.random.default_rng(abs(hash(manifold.name)) % 2**32)
    for k in range(len(manifold.branches)):
        Q = manifold.sample(200, rng, branch=k)
        assert manifold.contains(Q).all()
        ratio = relative_sigma_min(arm, Q)
        assert ratio.max() <= SINGULAR_RATIO, (manifold.name, manifold.branches[k].text(), ratio.max())
        assert all(manifold.name in classify(q) for q in Q[:20])
        assert classify_many(Q)[manifold.name].all()


def test_random_configurations_are_regular(arm):
    """10,000 uniform configurations (revolute joints over the full circle): none classified.

    The σ_min/σ_max distribution is written to benchmarks/results/random_sigma_ratio.json; the
    1e-9 threshold sits ~6 orders below its minimum and ~6 above the rounding noise on the map.
    """
    rng = np.random.default_rng(7)
    m = PUBLISHED[0]
    Q = rng.uniform(m.free_lower, m.free_upper, size=(10_000, 8))
    assert not any(mask.any() for mask in classify_many(Q).values())
    assert not any(classify(q) for q in Q[:500])
    ratio = relative_sigma_min(arm, Q)
    assert ratio.min() > 1e3 * SINGULAR_RATIO
    RESULTS.mkdir(parents=True, exist_ok=True)
    pct = {f"p{p}": float(np.percentile(ratio, p)) for p in (0.1, 1, 5, 50, 95)}
    (RESULTS / "random_sigma_ratio.json").write_text(
        json.dumps({"n": len(Q), "min": float(ratio.min()), "max": float(ratio.max()), **pct,
                    "threshold": SINGULAR_RATIO}, indent=2)
    )


def test_classify_wraps_angles_and_tolerance():
    q = np.zeros(8)
    assert set(classify(q)) >= {"L2", "A1"}  # the straight-up pose, Fig. 7, wrist aligned too
    q2 = q.copy()
    q2[2], q2[3], q2[4] = 2 * math.pi, -math.pi, math.pi  # same point modulo 2π / the {0, ±π} set
    assert "L2" in classify(q2)
    q3 = q.copy()
    q3[4] = 1e-4
    assert "L2" not in classify(q3)
    assert "L2" in classify(q3, tol=1e-3)


def test_classify_bad_input():
    with pytest.raises(ValueError, match=r"shape \(8,\)"):
        classify(np.zeros(3))
    with pytest.raises(ValueError, match="non-finite"):
        classify(np.full(8, np.nan))


def _null_motion_angular_rank(D) -> int:
    """Rank of the angular velocities of C-fixed positioning motions, modulo span(t5…t7)."""
    P, W = D.positioning, D.wrist
    T = D.jacobian[3:, :5]
    _, s, Vt = np.linalg.svd(P)
    null = Vt[int((s > 1e-9 * s[0]).sum()):].T
    Uw, sw, _ = np.linalg.svd(W)
    rw = int((sw > 1e-9 * sw[0]).sum())
    comp = Uw[:, rw:]  # directions the wrist cannot rotate about
    M = comp.T @ T @ null
    sm = np.linalg.svd(M, compute_uv=False) if M.size else np.zeros(0)
    return int((sm > 1e-9).sum())


@pytest.mark.parametrize("manifold", PUBLISHED, ids=lambda m: m.name)
def test_decomposition_explains_the_manifold(arm, manifold):
    """L1–L4: [d0…d4] loses rank at C. A1–A6: [t5…t7] does, [d0…d4] does not, and no
    replacement exists: every motion of the positioning joints that keeps C still rotates E
    only about axes the wrist already has (so J stays rank 5)."""
    for q in manifold.sample(60, np.random.default_rng(11)):
        D = arm.decomposition(q)
        sp = np.linalg.svd(D.positioning, compute_uv=False)
        sw = np.linalg.svd(D.wrist, compute_uv=False)
        if manifold.kind == "positioning":
            assert sp[-1] / sp[0] <= 1e-9
        else:
            assert sp[-1] / sp[0] > 1e-6
            assert sw[-1] / sw[0] <= 1e-9
            assert _null_motion_angular_rank(D) == 0


def test_regular_wrist_singularity_has_a_replacement(arm):
    """WT = 0 alone (off A1–A6) is compensated: a replacement motion exists and J has rank 6."""
    rng = np.random.default_rng(12)
    for _ in range(50):
        q = arm.random_configuration(rng)
        q[6] = 0.0
        assert not classify(q)
        D = arm.decomposition(q)
        assert np.linalg.svd(D.wrist, compute_uv=False)[-1] < 1e-12
        assert _null_motion_angular_rank(D) == 1
        s = arm.singular_values(q)
        assert s[-1] / s[0] > 1e-6
