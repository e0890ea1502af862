"""Singular-value detection and handling, eqs. (12)–(13)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pnskit import load_arm
from pnskit.pns import critical_sigma, handled_svd, modify_singular_values
from pnskit.singularity import PUBLISHED

ARM = load_arm()


@settings(max_examples=1000, deadline=None)
@given(
    sigma=st.lists(st.floats(0.0, 1e6, allow_nan=False), min_size=1, max_size=6),
    eps=st.floats(1e-8, 0.4),
)
def test_modified_values_never_below_sigma_crit(sigma, eps):
    s = np.sort(np.array(sigma))[::-1]
    sc = critical_sigma(s, eps)
    s_mod, mask = modify_singular_values(s, sc)
    assert np.all(s_mod >= sc * (1 - 1e-15))
    assert np.array_equal(mask, s < 2 * sc)
    # unmodified values are untouched, modified ones are raised
    assert np.array_equal(s_mod[~mask], s[~mask])
    assert np.all(s_mod[mask] >= s[mask])


@pytest.mark.parametrize("sigma", [4.21836885e-308, 1e-160, 2.2250738585072014e-308, 5e-324])
def test_a_modified_value_is_not_below_its_value_where_its_square_underflows(sigma):
    """Hypothesis found σ = 4.2e-308: σ² underflowed to 0 and σ_mod = σ_crit fell below σ."""
    s = np.array([sigma])
    for eps in (0.3, 0.26, 1e-8):
        sc = critical_sigma(s, eps)
        s_mod, mask = modify_singular_values(s, sc)
        assert np.all(s_mod[mask] >= s[mask]) and np.all(s_mod >= sc * (1 - 1e-15))


def test_eq13_formula_and_minimum():
    sc = 0.01
    s = np.array([0.0, 0.005, 0.0199, 0.02, 0.5])
    s_mod, mask = modify_singular_values(s, sc)
    assert mask.tolist() == [True, True, True, False, False]
    expected = [sc, 0.005**2 / (4 * sc) + sc, 0.0199**2 / (4 * sc) + sc, 0.02, 0.5]
    np.testing.assert_allclose(s_mod, expected, rtol=1e-14)


@pytest.mark.parametrize("sc", [1e-6, 1e-3, 0.37])
def test_value_and_slope_continuous_at_two_sigma_crit(sc):
    edge = 2 * sc
    h = 1e-7 * sc
    f = lambda x: modify_singular_values(np.array([x]), sc)[0][0]  # noqa: E731
    # value: left and right limits agree with 2σ_crit
    assert abs(f(edge - h) - edge) < 1e-6 * sc
    assert f(edge) == edge
    # slope: one-sided difference quotients both → 1
    left = (f(edge) - f(edge - h)) / h
    right = (f(edge + h) - f(edge)) / h
    assert abs(left - 1) < 1e-5 and abs(right - 1) < 1e-6
    # and the quadratic's derivative σ/(2σ_crit) is 1 exactly there, smaller below
    assert f(sc) - f(sc - h) < h


def test_handled_svd_reconstructs_and_null_space_is_orthonormal():
    rng = np.random.default_rng(3)
    for q in ARM.random_configuration(rng, n=50):
        J = ARM.jacobian(q)
        h = handled_svd(J, 1e-3)
        np.testing.assert_allclose((h.U * h.sigma) @ h.Vt[:6], J, atol=1e-12)
        N = h.null_space_basis
        assert N.shape == (8, 2)
        np.testing.assert_allclose(N.T @ N, np.eye(2), atol=1e-12)
        np.testing.assert_allclose(J @ N, 0, atol=1e-12)
        np.testing.assert_allclose(h.sigma, np.linalg.svd(J, compute_uv=False), rtol=1e-10, atol=1e-14)
        if not h.modified.any():
            np.testing.assert_allclose(h.pinv(), np.linalg.pinv(J), atol=1e-10)


def test_exact_singularity_keeps_two_dimensional_null_space():
    """At L2 three directions annihilate J; N is still the 2 columns of V beyond σ_6."""
    L2 = next(m for m in PUBLISHED if m.name == "L2")
    for q in L2.sample(6, rng=1):
        J = ARM.jacobian(q)
        h = handled_svd(J)
        assert h.modified[-1] and not h.modified[:-1].any()
        assert h.sigma[-1] < 1e-12 * h.sigma[0]
        assert h.sigma_mod[-1] >= h.sigma_crit
        N = h.null_space_basis
        assert N.shape == (8, 2)
        np.testing.assert_allclose(J @ N, 0, atol=1e-12)
        # the modified J has full row rank and N spans its null space
        Jmod = (h.U * h.sigma_mod) @ h.Vt[:6]
        assert np.linalg.matrix_rank(Jmod) == 6
        np.testing.assert_allclose(Jmod @ N, 0, atol=1e-12)
        # the handled pseudo-inverse is bounded by 1/σ_crit
        assert np.linalg.norm(h.pinv(), 2) <= 1 / h.sigma_crit * (1 + 1e-12)


def test_handled_svd_rejects_bad_input():
    with pytest.raises(ValueError, match="non-finite"):
        handled_svd(np.full((6, 8), np.nan))
    with pytest.raises(ValueError, match="epsilon"):
        handled_svd(np.eye(6, 8), epsilon=-1)
