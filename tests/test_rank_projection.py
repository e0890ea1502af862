"""The control loop's distance to a mapped family (eq. 9, ``kernel.rank_projection``) and the
allocation-free 6-row SVD it runs on (``kernel.linalg.svd6_into``).

Independent evidence: ``svd6_into`` against ``svd_into`` bit for bit (the projection's answers are
those of the generic SVD only if every number is) and against numpy's SVD; the control loop's
query (``MapFamily.distance_into``, radius 0.3) on seeded configurations near each Panda, xArm7
and UR5 family: its foot point singular by numpy's SVD of Pinocchio's Jacobian, its offset normal
to the family (∂J/∂q by central differences of Pinocchio's Jacobian), and, on the codimension-1
families, no point of the family near the foot nearer to q (neighbours of the foot projected back
onto σ_min = 0 by a NumPy Newton iteration on finite differences).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from numba import njit

from pnskit.kernel.linalg import svd6_into, svd6_workspace, svd_into
from pnskit.singularity.singular_map import TANGENT_TOL


@njit
def _both(J, first):
    m = J.shape[1]
    U0, s0, V0 = np.empty((6, 6)), np.empty(6), np.empty((m, m))
    svd_into(J, True, U0, s0, V0)
    U1, s1, V1 = np.empty((6, 6)), np.empty(6), np.zeros((m, m))
    svd6_into(J, first, svd6_workspace(m), U1, s1, V1)
    return U0, s0, V0, U1, s1, V1


def test_svd6_is_svd_into_bit_for_bit_and_an_svd():
    rng = np.random.default_rng(0)
    for trial in range(600):
        m = 6 + trial % 3
        J = rng.normal(size=(6, m)) * rng.uniform(0.0, 2.0, m)
        if trial % 4 == 0:  # a σ at rounding level
            J[:, 0] = 0.3 * J[:, 1] + 1e-14 * rng.normal() * J[:, 2]
        if trial % 7 == 0:
            J[rng.integers(6)] = 0.0
        if trial % 11 == 0:
            J[:, rng.integers(m)] = 0.0
        first = trial % m
        U0, s0, V0, U1, s1, V1 = _both(J, first)
        assert np.array_equal(U0, U1) and np.array_equal(s0, s1), trial
        assert np.array_equal(V0[:, first:], V1[:, first:]) and not V1[:, :first].any(), trial
        s_np = np.linalg.svd(J, compute_uv=False)
        assert np.max(np.abs(s1 - s_np)) <= 1e-13 * max(s_np[0], 1e-300), trial
        V = V1 if first == 0 else V0
        assert np.allclose(U1 @ np.diag(s1) @ V[:, :6].T, J, atol=1e-13 * max(s_np[0], 1.0)), trial


def _jac(arm, frame):
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId(frame)
    return lambda x: np.array(pin.computeFrameJacobian(model, data, x, fid, pin.LOCAL_WORLD_ALIGNED))


def _normal_space(jac, foot, rel, codim, h=1e-6):
    """The family's normal directions in the related joints at ``foot`` (codim leading right singular
    vectors of D_jr = u₀ᵀ ∂J/∂q_r w_j, central differences; u₀, W = V[:, 5:] from numpy)."""
    U, s, Vt = np.linalg.svd(jac(foot))
    u, W = U[:, 5], Vt[5:].T
    D = np.empty((W.shape[1], len(rel)))
    for c, j in enumerate(rel):
        e = np.zeros(foot.shape[0])
        e[j] = h
        D[:, c] = u @ ((jac(foot + e) - jac(foot - e)) / (2 * h)) @ W
    return np.linalg.svd(D)[2][:codim].T, s


def _back_onto(jac, y, rel, h=1e-7, iters=30):
    """y moved in the related joints onto σ_min(J) = 0 (codimension 1): minimum-norm Newton steps on
    σ_min with its gradient by central differences of numpy's SVD; None if it does not converge."""
    y = y.copy()
    for _ in range(iters):
        s = np.linalg.svd(jac(y), compute_uv=False)
        if s[-1] <= 1e-11 * s[0]:
            return y
        g = np.empty(len(rel))
        for c, j in enumerate(rel):
            e = np.zeros(y.shape[0])
            e[j] = h
            g[c] = (np.linalg.svd(jac(y + e), compute_uv=False)[-1] - np.linalg.svd(jac(y - e), compute_uv=False)[-1]) / (2 * h)
        gg = float(g @ g)
        if not gg > 0.0:
            return None
        y[rel] -= s[-1] * g / gg
    return None


@pytest.mark.parametrize("name", ["panda", "xarm7", "ur5"])
def test_control_loop_foot_points_are_singular_normal_and_locally_nearest(name, singular_map):
    arm, smap = singular_map(name)
    jac = _jac(arm, smap.frame)
    rng = np.random.default_rng(11)
    off = np.empty(arm.nq)
    checked = neighbours = 0
    for fam in smap.families:
        rel = [int(j) for j in fam._kin.keep[fam._rel_red]]
        for _ in range(12):
            p = fam.members[rng.integers(len(fam.members))]
            u = rng.normal(size=arm.nq)
            q = np.ascontiguousarray(p + rng.uniform(0.02, 0.25) * u / np.linalg.norm(u))
            d, _b = fam.distance_into(q, 0.3, off)
            if not np.isfinite(d):
                continue
            foot = q + off
            assert d == pytest.approx(np.linalg.norm(off), abs=1e-12)
            N, s = _normal_space(jac, foot, rel, fam.codim)
            assert s[-1] <= 1e-9 * s[0], (fam.name, s[-1] / s[0])
            checked += 1
            if not rel or d < 1e-6:
                continue
            o = off[rel]
            t = o - N @ (N.T @ o)
            # the corrections stop at ‖t‖ ≤ TANGENT_TOL on the kernel's linearisation (10⁻⁶ rad)
            assert np.linalg.norm(t) <= 2 * TANGENT_TOL + 1e-4 * np.linalg.norm(o), (fam.name, np.linalg.norm(t), d)
            if fam.codim != 1 or len(rel) < 2:
                continue
            for _k in range(4):  # neighbours on the family are not nearer to q
                v = rng.normal(size=len(rel))
                v -= N @ (N.T @ v)
                y = foot.copy()
                y[rel] += 0.02 * v / np.linalg.norm(v)
                y = _back_onto(jac, y, rel)
                if y is not None:
                    neighbours += 1
                    assert np.linalg.norm(y - q) >= d - 1e-9, (fam.name, np.linalg.norm(y - q), d)
    assert checked >= 8 * len(smap.families)
    assert neighbours >= (40 if name == "panda" else 0)


def _numpy_step(chain, P, rel, codim, h=1e-6):
    """The Gauss–Newton step −D⁺F of the module docstring from numpy's SVD of the kernel's J at ``P``,
    with D_jr = uᵀ(∂J/∂q_r)w_j by central differences of J (truncated as the kernel truncates)."""
    from pnskit.kernel.chain import fk_into

    def jac(x):
        J = np.empty((6, len(x)))
        fk_into(np.ascontiguousarray(x), chain, J, np.empty(3), np.empty((3, 3)))
        return J

    U, s, Vt = np.linalg.svd(jac(P))
    u, W = U[:, 5], Vt[5:].T
    D = np.empty((W.shape[1], len(rel)))
    for c, r in enumerate(rel):
        e = np.zeros(len(P))
        e[r] = h
        dJ = (jac(P + e) - jac(P - e)) / (2 * h)
        D[:, c] = u @ dJ @ W
    Ud, sd, Vdt = np.linalg.svd(D, full_matrices=False)
    kept = [i for i in range(min(codim, len(sd))) if sd[i] > 1e-8 * sd[0]]
    F = np.zeros(W.shape[1])
    F[0] = s[5]
    return -sum(Vdt[i] * (Ud[:, i] @ F) / sd[i] for i in kept), s[5], s[0]


@pytest.mark.parametrize("name", ["panda", "xarm7", "ur5"])
def test_gram_evaluation_is_the_svd_evaluation(name, singular_map):
    """The rank condition's evaluation from J Jᵀ (``_gram_newton``, away from the family) is the SVD's:
    σ_min and σ_max against numpy's SVD of the same J, the Gauss–Newton step against the SVD path
    (``_svd_newton``) and against numpy's SVD with D by central differences; nearer the family than
    GRAM_RATIO it declines, and the evaluation is the SVD's."""
    from pnskit.kernel import rank_projection as rp
    from pnskit.kernel.chain import fk_into

    arm, smap = singular_map(name)
    rng = np.random.default_rng(5)
    used = declined = families = 0
    for fam in smap.families:
        if not len(fam._rel64):
            continue
        families += 1
        kin = fam._kin
        n = len(fam._keep64)
        ws = rp._workspace(n, len(fam._rel64))
        for trial in range(40):
            p = fam.members[rng.integers(len(fam.members))][fam._keep64]
            P = np.ascontiguousarray(p + rng.normal(size=n) * (1e-7, 1e-3, 0.05, 0.3)[trial % 4])
            rp._newton(P + 0.01, kin.chain, kin.revolute, fam._rel64, fam.codim, ws)  # a previous evaluation
            fk_into(P, kin.chain, ws[0], ws[1], ws[2])
            ok, smin, smax, kept = rp._gram_newton(fam._rel64, fam.codim, kin.revolute, ws, ws[16])
            gram_step = ws[13].copy()
            s = np.linalg.svd(ws[0], compute_uv=False)
            e_min, e_max, e_kept = rp._svd_newton(fam._rel64, fam.codim, kin.revolute, ws)
            if not ok:
                assert s[5] < 1.01 * rp.GRAM_RATIO * s[0] or trial % 4 == 0, (fam.name, s[5] / s[0])
                declined += 1
                continue
            used += 1
            assert s[5] >= 0.99 * rp.GRAM_RATIO * s[0]
            assert smin == pytest.approx(s[5], rel=1e-9) and smax == pytest.approx(s[0], rel=1e-12)
            assert kept == e_kept
            scale = np.linalg.norm(ws[13])
            assert np.linalg.norm(gram_step - ws[13]) <= 1e-7 * scale, (fam.name, s[5] / s[0])
            ref, _smin, _smax = _numpy_step(kin.chain, P, fam._rel64, fam.codim)
            assert np.linalg.norm(gram_step - ref) <= 1e-5 * scale + 1e-9, (fam.name, s[5] / s[0])
    assert used >= 25 * families and declined >= 5


def test_gram_evaluation_declines_degenerate_jacobians_instead_of_raising():
    """Where J Jᵀ cannot serve (J zero, a zero row, rank-deficient, overflowed, NaN) the Gram evaluation
    returns ``ok`` false — compiled code raises on a division by zero or a √ of a negative, numpy does
    not — and the evaluation is the SVD's."""
    from pnskit.kernel import rank_projection as rp

    rng = np.random.default_rng(9)
    rel = np.arange(7, dtype=np.int64)
    rev = np.ones(7, np.bool_)
    base = rng.normal(size=(6, 7))
    cases = [np.zeros((6, 7)), base.copy(), base.copy(), base * 1e200, base * 1e-200, np.full((6, 7), np.nan)]
    cases[1][3] = 0.0
    cases[2][:, 1] = 0.0
    cases[2][5] = cases[2][4]
    for n in (6, 7):
        for J in cases:
            ws = rp._workspace(n, n)
            ws[0][:, :] = J[:, :n]
            ok, _smin, _smax, _kept = rp._gram_newton(rel[:n], 1, rev[:n], ws, ws[16])
            assert not ok, (n, J[0, 0])
