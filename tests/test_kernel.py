"""The compiled kernel (pnskit.kernel) against independent oracles.

Oracles: numpy.linalg.svd per matrix (LAPACK), Pinocchio's computeFrameJacobian and
frame placements, a direct KKT solve of criterion (6) under J q̇ = ẋ, and eq. (13)
written out in numpy. Random and exactly singular / rank-deficient inputs.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pnskit
from pnskit import kernel as K
from pnskit.errors import ModelError
from pnskit.kernel.chain import sincos_into
from pnskit.singularity import PUBLISHED
from pnskit.singularity.complete import COMPLETE

FLOOR = K.SIGMA_FLOOR
NONE = np.empty(0)


@pytest.fixture(scope="module", autouse=True)
def compiled():
    """Compile (or load) every kernel once, so no test's time is the compiler's."""
    K.warmup()


# ------------------------------------------------------------------ helpers
def _matrix(rng, n, m, rank=None, repeated=False, zero_cols=0, scale=1.0):
    """A random n×m matrix of the given exact rank (U Σ Vᵀ with chosen σ)."""
    p = min(n, m)
    r = p if rank is None else rank
    sig = np.sort(rng.uniform(0.1, 3.0, r))[::-1] * scale
    if repeated and r >= 3:
        sig[1:3] = sig[1]
    U = np.linalg.qr(rng.normal(size=(n, n)))[0]
    V = np.linalg.qr(rng.normal(size=(m, m)))[0]
    A = (U[:, :r] * sig) @ V[:, :r].T
    if zero_cols:
        A[:, rng.choice(m, zero_cols, replace=False)] = 0.0
    return A


def _clusters(s, gap):
    """Index groups of s (descending) whose neighbours are closer than ``gap``."""
    groups, cur = [], [0]
    for i in range(1, len(s)):
        if s[i - 1] - s[i] < gap:
            cur.append(i)
        else:
            groups.append(cur)
            cur = [i]
    groups.append(cur)
    return groups


def _check_svd(J, U, s, V, tol_sigma=1e-13, tol_space=1e-12, gap_rel=1e-2):
    n, m = J.shape
    p = min(n, m)
    smax = max(np.linalg.norm(J, 2), 1e-300)
    assert U.shape == (n, n) and s.shape == (p,) and V.shape == (m, m)
    assert np.all(np.diff(s) <= 0) and np.all(s >= 0)
    np.testing.assert_allclose(U.T @ U, np.eye(n), atol=1e-13)
    np.testing.assert_allclose(V.T @ V, np.eye(m), atol=1e-13)
    S = np.zeros((n, m))
    S[np.arange(p), np.arange(p)] = s
    assert np.abs(U @ S @ V.T - J).max() <= 1e-13 * max(smax, 1.0)
    Ur, sr, Vtr = np.linalg.svd(J)
    assert np.abs(s - sr).max() <= tol_sigma * max(smax, 1.0)
    # singular subspaces: projectors of σ clusters separated by ≥ gap_rel·σ_max
    for grp in _clusters(sr, gap_rel * smax):
        if sr[grp[0]] <= 1e-10 * smax:  # the null cluster: compare its complement instead
            continue
        Pu, Pu_ref = U[:, grp] @ U[:, grp].T, Ur[:, grp] @ Ur[:, grp].T
        Pv, Pv_ref = V[:, grp] @ V[:, grp].T, Vtr[grp].T @ Vtr[grp]
        assert np.abs(Pu - Pu_ref).max() < tol_space
        assert np.abs(Pv - Pv_ref).max() < tol_space
    # the null space of J: V's columns beyond the numerical rank span it
    r = int(np.sum(sr > 1e-10 * smax))
    if r < m:
        Nk = V[:, r:]
        assert np.abs(J @ Nk).max() <= 1e-13 * max(smax, 1.0)


# -------------------------------------------------------------------- SVD
@pytest.mark.parametrize("shape", [(6, 8), (6, 6), (6, 7), (6, 12), (3, 5), (1, 4), (8, 6), (6, 3)])
def test_small_svd_random_matches_lapack(shape):
    rng = np.random.default_rng(sum(shape))
    for _ in range(100):
        J = rng.normal(size=shape)
        _check_svd(J, *K.small_svd(J))


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**31 - 1),
    m=st.integers(6, 12),
    rank=st.integers(0, 6),
    repeated=st.booleans(),
    zero_cols=st.integers(0, 3),
    scale=st.sampled_from([1e-6, 1.0, 1e4]),
)
def test_small_svd_rank_deficient_matches_lapack(seed, m, rank, repeated, zero_cols, scale):
    rng = np.random.default_rng(seed)
    J = _matrix(rng, 6, m, rank=rank, repeated=repeated, zero_cols=zero_cols, scale=scale)
    U, s, V = K.small_svd(J)
    _check_svd(J, U, s, V)
    if rank < 6 and zero_cols == 0:
        assert s[rank:].max() <= 1e-13 * max(s[0], 1e-300) + 1e-300


def test_small_svd_degenerate_inputs():
    for J in (np.zeros((6, 8)), np.eye(6, 8), np.eye(6, 8) * 1e-200, np.ones((6, 8)), np.zeros((8, 6))):
        U, s, V = K.small_svd(J)
        _check_svd(J, U, s, V)
    U, s, V = K.small_svd(np.zeros((6, 8)))
    assert np.all(s == 0.0)


def test_small_svd_on_singular_jacobians(rtr6):
    """Members of every manifold of the complete map: σ_min ≈ 0, the other subspaces still agree."""
    for man in COMPLETE:
        for q in man.sample(10, 3):
            J = rtr6.jacobian(q)
            U, s, V = K.small_svd(J)
            _check_svd(J, U, s, V)
            assert s[-1] < 1e-12


def test_singular_values_only_agree_with_full(rtr6):
    rng = np.random.default_rng(4)
    for q in rtr6.random_configuration(rng, 50):
        J = rtr6.jacobian(q)
        assert np.abs(K.singular_values(J) - np.linalg.svd(J, compute_uv=False)).max() < 1e-13


def test_non_finite_input_is_not_checked_but_does_not_raise():
    """Policy: the kernels assume validated input (no check, no exception); a NaN comes out."""
    J = np.ones((6, 8))
    J[2, 3] = np.nan
    U, s, V = K.small_svd(J)
    assert not np.isfinite(s).all() or not np.isfinite(U).all() or not np.isfinite(V).all()
    # the validated entry point stops it
    with pytest.raises(ValueError, match="non-finite"):
        pnskit.pns.handled_svd(J)


# -------------------------------------------------------------- eqs. 12–13
@settings(max_examples=300, deadline=None, derandomize=True)
@given(sigma=st.lists(st.floats(0.0, 1e6), min_size=1, max_size=8), eps=st.floats(1e-8, 0.4))
def test_handling_matches_eq13_in_numpy(sigma, eps):
    s = np.sort(np.array(sigma))[::-1].copy()
    smod, mask, sc = K.handle_singular_values(s, eps, FLOOR)
    sc_ref = max(eps * s[0], FLOOR)
    assert sc == sc_ref
    ref_mask = s < 2 * sc_ref
    ref = np.where(ref_mask, s**2 / (4 * sc_ref) + sc_ref, s)
    assert np.array_equal(mask, ref_mask)
    np.testing.assert_allclose(smod, ref, rtol=1e-15, atol=0)


# ----------------------------------------------------------------- PNS core
def _kkt(J, xdot, w, zr):
    """min ½‖B q − z_r‖² s.t. J q = ẋ, B = diag(w): [[B², Jᵀ], [J, 0]] [q; λ] = [B z_r; ẋ]."""
    n, m = J.shape
    K_ = np.block([[np.diag(w * w), J.T], [J, np.zeros((n, n))]])
    rhs = np.concatenate([w * zr, xdot])
    return np.linalg.solve(K_, rhs)[:m]


@pytest.mark.parametrize("unit", [True, False])
@pytest.mark.parametrize("with_zr", [True, False])
def test_pns_core_is_the_kkt_solution_on_regular_jacobians(arm, unit, with_zr):
    rng = np.random.default_rng(7 + 2 * unit + with_zr)
    checked = 0
    for q in arm.random_configuration(rng, 60):
        J = arm.jacobian(q)
        xdot = rng.normal(size=6)
        w = np.ones(8) if unit else rng.uniform(0.3, 3.0, 8)
        zr = rng.normal(size=8) if with_zr else NONE
        U, _s, V, _smod, mask, _sc, ux, qp, t, qu, H, g = K.pns_core(J, xdot, 1e-3, FLOOR, zr, w, unit)
        if mask.any():
            continue  # near a singularity: not the plain KKT problem
        checked += 1
        ref = _kkt(J, xdot, w, zr if with_zr else np.zeros(8))
        assert np.abs(qu - ref).max() < 1e-10 * (1 + np.abs(ref).max())
        np.testing.assert_allclose(J @ qu, xdot, atol=1e-11)
        # the particular part is the minimum-norm solution, N its orthogonal complement
        np.testing.assert_allclose(qp, np.linalg.pinv(J) @ xdot, atol=1e-10)
        N = V[:, 6:]
        np.testing.assert_allclose(qu, qp + N @ t, atol=1e-13)
        np.testing.assert_allclose(ux, U.T @ xdot, atol=1e-13)
        # H, g describe ½tᵀHt + gᵀt, minimised by t
        np.testing.assert_allclose(H @ t, -g, atol=1e-11)
        if not unit:
            np.testing.assert_allclose(H, N.T @ np.diag(w * w) @ N, atol=1e-13)
    assert checked >= 40  # most random configurations are regular


def test_pns_core_handled_step_at_exact_singularities(arm):
    """At L2 (rank 5): invariants of the handled step that do not depend on how the 3-D
    null space of J is split between v_6 and N."""
    rng = np.random.default_rng(11)
    for man in PUBLISHED[:4]:
        for q in man.sample(5, 2):
            J = arm.jacobian(q)
            xdot = rng.normal(size=6)
            zr = rng.normal(size=8)
            _U, _s, V, smod, mask, sc, _ux, qp, t, _qu, _H, _g = K.pns_core(J, xdot, 1e-3, FLOOR, zr, np.ones(8), True)
            Ur, sr, _ = np.linalg.svd(J)
            sc_ref = 1e-3 * sr[0]
            assert abs(sc - sc_ref) < 1e-13 * sr[0]
            assert mask[-1] and smod[-1] >= sc
            smod_ref = np.where(sr < 2 * sc_ref, sr**2 / (4 * sc_ref) + sc_ref, sr)
            # task part J q̇_p = U Σ Σ_mod⁻¹ Uᵀ ẋ and ‖q̇_p‖ = ‖Σ_mod⁻¹ Uᵀ ẋ‖ are unique
            np.testing.assert_allclose(J @ qp, Ur @ (sr / smod_ref * (Ur.T @ xdot)), atol=1e-10)
            assert abs(np.linalg.norm(qp) - np.linalg.norm((Ur.T @ xdot) / smod_ref)) < 1e-9 * np.linalg.norm(qp)
            assert np.linalg.norm(qp) <= np.linalg.norm(xdot) / sc * (1 + 1e-12)
            N = V[:, 6:]
            np.testing.assert_allclose(J @ N, 0, atol=1e-12)
            np.testing.assert_allclose(N.T @ qp, 0, atol=1e-10 * np.linalg.norm(qp))
            np.testing.assert_allclose(t, N.T @ zr, atol=1e-13)


def test_pns_core_weighted_with_singular_jacobian_minimises_over_the_affine_set(arm):
    """B ≠ I at a singularity: t* minimises ½‖B(q̇_p + N t) − z_r‖² (least squares oracle)."""
    rng = np.random.default_rng(5)
    q = PUBLISHED[1].sample(1, 0)[0]
    J = arm.jacobian(q)
    for _ in range(20):
        w = rng.uniform(0.2, 5.0, 8)
        zr = rng.normal(size=8)
        res = K.pns_core(J, rng.normal(size=6), 1e-3, FLOOR, zr, w, False)
        V, qp, t = res[2], res[7], res[8]
        N = V[:, 6:]
        t_ref = np.linalg.lstsq(w[:, None] * N, zr - w * qp, rcond=None)[0]
        np.testing.assert_allclose(t, t_ref, atol=1e-10)


# --------------------------------------------------------------- kinematics
def _robots():
    out = [("rtr6", pnskit.load_arm())]
    for name in ("ur5", "panda", "xarm7"):
        out.append((name, pnskit.load_robot(name)))
    return out


@pytest.fixture(scope="module")
def robots():
    return _robots()


def test_chain_jacobian_and_placement_match_pinocchio(robots):
    ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for name, a in robots:
        frames = {a.end_frame, a.model.frames[-1].name}
        if name == "rtr6":
            frames |= {"O", "A", "C", "E"}
        rng = np.random.default_rng(len(name))
        for frame in sorted(frames):
            fid = a.frame_id(frame)
            ck = K.ChainKernel.from_model(a.model, fid)
            data = a.model.createData()
            for q in rng.uniform(-np.pi, np.pi, size=(50, a.nq)):
                Jp = pin.computeFrameJacobian(a.model, data, q, fid, ref)
                pin.updateFramePlacements(a.model, data)
                J, pos, rot = ck.kinematics(q)
                assert np.abs(J - Jp).max() < 1e-12, (name, frame)
                assert np.abs(ck.jacobian(q) - Jp).max() < 1e-12
                assert np.abs(pos - data.oMf[fid].translation).max() < 1e-12
                assert np.abs(rot - data.oMf[fid].rotation).max() < 1e-12
            Q = rng.uniform(-2, 2, size=(20, a.nq))
            Js, P = ck.jacobians(Q)
            for i, q in enumerate(Q):
                assert np.abs(Js[i] - pin.computeFrameJacobian(a.model, data, q, fid, ref)).max() < 1e-12
                pin.updateFramePlacements(a.model, data)
                assert np.abs(P[i] - data.oMf[fid].translation).max() < 1e-12


def test_chain_unaligned_and_prismatic_joints():
    rng = np.random.default_rng(5)
    model = pin.Model()
    parent = 0
    for k in range(7):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        joint = pin.JointModelPrismaticUnaligned(axis) if k in (1, 4) else pin.JointModelRevoluteUnaligned(axis)
        if k == 5:
            joint = pin.JointModelPY()
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)
        parent = model.addJoint(parent, joint, placement, f"j{k}")
    model.addFrame(pin.Frame("tip", parent, 0, pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3)),
                             pin.FrameType.OP_FRAME))
    fid = model.getFrameId("tip")
    ck = K.ChainKernel.from_model(model, fid)
    data = model.createData()
    for q in rng.uniform(-2, 2, size=(50, model.nq)):
        Jp = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        J, pos, rot = ck.kinematics(q)
        assert np.abs(J - Jp).max() < 1e-12
        assert np.abs(pos - data.oMf[fid].translation).max() < 1e-12
        assert np.abs(rot - data.oMf[fid].rotation).max() < 1e-12


@pytest.mark.parametrize("bad", ["spherical", "unbounded", "tree", "freeflyer"])
def test_unsupported_models_raise_model_error(bad):
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    if bad == "spherical":
        model.addJoint(j1, pin.JointModelSpherical(), pin.SE3.Identity(), "j2")
    elif bad == "unbounded":
        model.addJoint(j1, pin.JointModelRUBZ(), pin.SE3.Identity(), "j2")
    elif bad == "tree":
        model.addJoint(j1, pin.JointModelRX(), pin.SE3.Identity(), "j2")
        model.addJoint(j1, pin.JointModelRY(), pin.SE3.Identity(), "j3")
    else:
        model.addJoint(j1, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "j2")
    with pytest.raises(ModelError):
        K.ChainKernel.from_model(model, len(model.frames) - 1)


def test_step_core_and_step_into_equal_jacobian_plus_pns_core(arm):
    ck = K.ChainKernel.from_model(arm.model, arm.frame_id("E"))
    rng = np.random.default_rng(3)
    layout = K.step_layout(8)
    buf = np.empty(layout["size"][0])
    Qs = np.vstack([arm.random_configuration(rng, 10), PUBLISHED[1].sample(3, 1)])
    for q in Qs:
        xdot = rng.normal(size=6)
        w = rng.uniform(0.5, 2.0, 8)
        zr = rng.normal(size=8)
        for unit, weights in ((True, np.ones(8)), (False, w)):
            res = ck.step_core(q, xdot, 1e-3, zr, weights, unit)
            J = res[0]
            np.testing.assert_array_equal(J, ck.jacobian(q))
            ref = K.pns_core(J, xdot, 1e-3, FLOOR, zr, weights, unit)
            for a, b in zip(res[1:], ref):
                np.testing.assert_array_equal(a, b)
            sc = ck.step_into(q, xdot, 1e-3, zr, weights, unit, buf)
            names = ["J", "U", "s", "V", "smod", "mask", "sc", "ux", "qdot_p", "t", "qdot_unc", "H", "g"]
            for name, val in zip(names, res):
                off, shape = layout[name]
                view = buf[off:off + int(np.prod(shape))].reshape(shape)
                np.testing.assert_array_equal(view, np.asarray(val, dtype=float).reshape(shape))
            assert sc == res[6]
            _J, pos, _rot = ck.kinematics(q)
            np.testing.assert_array_equal(buf[layout["pos"][0]:][:3], pos)


# ----------------------------------------------------------------- batch σ
def test_min_singular_values_batch_serial_parallel_and_svd(arm):
    ck = K.ChainKernel.from_model(arm.model, arm.frame_id("E"))
    Q = np.vstack([arm.random_configuration(8, 2000)] + [m.sample(20, 5) for m in COMPLETE])
    ref = np.array([np.linalg.svd(arm.jacobian(q), compute_uv=False) for q in Q])
    a = ck.min_singular_values(Q, parallel=True)
    b = ck.min_singular_values(Q, parallel=False)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - ref[:, -1]).max() < 1e-12
    assert np.abs(ck.singular_values(Q) - ref).max() < 1e-12


def test_gram_lambda_min_batch_against_eigvalsh():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(500, 6, 8))
    G = A @ A.transpose(0, 2, 1)
    x, ok = K.gram_lambda_min_batch(G)
    ref = np.linalg.eigvalsh(G)[:, 0]
    assert ok.mean() > 0.95
    assert np.abs(x[ok] - ref[ok]).max() < 1e-12 * np.abs(ref).max()


def test_sincos_matches_libm_to_one_ulp():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-10, 10, 20000), rng.uniform(-1e5, 1e5, 2000), [0.0, -0.0, np.pi / 4, np.pi / 2,
                        -np.pi, 3 * np.pi / 4, 1e-300, 5e-324, 2e5, -3e7], np.arange(-40, 41) * np.pi / 4])
    s, c = np.empty_like(x), np.empty_like(x)
    sincos_into(x, s, c)
    assert np.abs(s - np.sin(x)).max() <= 2.3e-16
    assert np.abs(c - np.cos(x)).max() <= 2.3e-16


def test_step_buffer_views_hold_the_step(arm):
    ck = K.ChainKernel.from_model(arm.model, arm.frame_id("E"))
    sb = K.StepBuffer(8)
    rng = np.random.default_rng(9)
    for q in arm.random_configuration(rng, 5):
        xdot, zr = rng.normal(size=6), rng.normal(size=8)
        sc = ck.step(q, xdot, 1e-3, zr, np.ones(8), True, sb)
        J, U, s, V, smod, mask, sc_ref, ux, qp, t, qu, H, g = ck.step_core(q, xdot, 1e-3, zr, np.ones(8), True)
        assert sc == sc_ref == sb.sc[0]
        for view, ref in ((sb.J, J), (sb.U, U), (sb.s, s), (sb.V, V), (sb.N, V[:, 6:]), (sb.smod, smod),
                          (sb.mask, mask.astype(float)), (sb.ux, ux), (sb.qdot_p, qp), (sb.t, t),
                          (sb.qdot_unc, qu), (sb.H, H), (sb.g, g)):
            np.testing.assert_array_equal(view, ref)
        assert np.shares_memory(sb.N, sb.buf)


@pytest.mark.parametrize("m", [5, 6, 7])
def test_pns_core_other_joint_counts_is_the_handled_pseudo_inverse(m):
    """m < 6 (tall J: p = m, no null space), m = 6 (square), m = 7: q̇_p = V_p Σ_mod⁻¹ U_pᵀ ẋ."""
    rng = np.random.default_rng(m)
    for _ in range(30):
        J = rng.normal(size=(6, m))
        xdot = rng.normal(size=6)
        U, s, V, smod, mask, sc, ux, qp, t, qu, H, g = K.pns_core(J, xdot, 1e-3, FLOOR, NONE, np.ones(m), True)
        p = min(6, m)
        assert s.shape == (p,) and t.shape == (m - p,) and H.shape == (m - p, m - p)
        Ur, sr, Vtr = np.linalg.svd(J)
        smod_ref = np.where(sr < 2e-3 * sr[0], sr**2 / (4e-3 * sr[0]) + 1e-3 * sr[0], sr)
        ref = Vtr[:p].T @ ((Ur[:, :p].T @ xdot) / smod_ref)
        np.testing.assert_allclose(qp, ref, atol=1e-12 * (1 + np.abs(ref).max()))
        np.testing.assert_allclose(qu, qp, atol=1e-15)
        if not mask.any():
            np.testing.assert_allclose(qp, np.linalg.pinv(J) @ xdot, atol=1e-11)
