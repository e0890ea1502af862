"""Batched kinematics and singular values (pnskit.singularity.batch) against Pinocchio and LAPACK."""

import numpy as np
import pinocchio as pin
import pytest

from pnskit.arm import Arm
from pnskit.errors import ModelError, UnknownFrameError
from pnskit.singularity import PUBLISHED, batch_jacobians, batch_positions, batch_singular_values, min_singular_values
from pnskit.singularity.batch import gram_jacobi_eigenvalues
from pnskit.singularity.complete import COMPLETE


def _pin_reference(arm, Q, frame):
    P = np.array([arm.position(q, frame) for q in Q])
    J = np.array([arm.jacobian(q, frame) for q in Q])
    return P, J


@pytest.mark.parametrize("frame", ["E", "C", "A", "O"])
def test_fk_and_jacobian_match_pinocchio_rtr6(rtr6, frame):
    Q = rtr6.random_configuration(1, 200)
    P, J = _pin_reference(rtr6, Q, frame)
    assert np.abs(batch_positions(rtr6, Q, frame) - P).max() < 1e-13
    assert np.abs(batch_jacobians(rtr6, Q, frame) - J).max() < 1e-13


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_fk_and_jacobian_match_pinocchio_erd(name, request):
    arm = request.getfixturevalue(name)
    rng = np.random.default_rng(2)
    Q = rng.uniform(-np.pi, np.pi, size=(200, arm.nq))
    P, J = _pin_reference(arm, Q, arm.end_frame)
    assert np.abs(batch_positions(arm, Q, arm.end_frame) - P).max() < 1e-13
    assert np.abs(batch_jacobians(arm, Q, arm.end_frame) - J).max() < 1e-13


def test_unaligned_and_prismatic_joints_generic_chain():
    """Arbitrary axes (RevoluteUnaligned, PrismaticUnaligned) and placements with rotations."""
    rng = np.random.default_rng(5)
    model = pin.Model()
    parent = 0
    for k in range(7):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        joint = pin.JointModelPrismaticUnaligned(axis) if k in (1, 4) else pin.JointModelRevoluteUnaligned(axis)
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)
        parent = model.addJoint(parent, joint, placement, f"j{k}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", parent, 0, pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3)), pin.FrameType.OP_FRAME))
    arm = Arm.from_model(model, end_frame="tip")
    Q = rng.uniform(-2, 2, size=(100, arm.nq))
    P, J = _pin_reference(arm, Q, "tip")
    assert np.abs(batch_positions(arm, Q, "tip") - P).max() < 1e-12
    assert np.abs(batch_jacobians(arm, Q, "tip") - J).max() < 1e-12
    s = batch_singular_values(arm, Q, "tip")
    assert np.abs(s - np.linalg.svd(J, compute_uv=False)).max() < 1e-12


def test_min_singular_values_agree_with_svd_random_and_singular(rtr6):
    Q = np.vstack([rtr6.random_configuration(3, 3000)] + [m.sample(60, 4) for m in COMPLETE])
    ref = np.array([np.linalg.svd(rtr6.jacobian(q), compute_uv=False) for q in Q])
    s = min_singular_values(rtr6, Q)
    assert s.shape == (len(Q),)
    assert np.abs(s - ref[:, -1]).max() < 1e-12
    assert np.abs(batch_singular_values(rtr6, Q) - ref).max() < 1e-12
    # the singular samples really are at σ ≈ 0 (so the check covers the hard case)
    assert s[3000:].max() < 1e-12


def test_agreement_across_the_fast_path_threshold(rtr6):
    """Walk from a regular configuration onto L2: σ_min spans 1 … 1e-15 and the
    Gram-Jacobi / LAPACK switch is crossed."""
    q_sing = PUBLISHED[1].sample(1, 0)[0]
    direction = np.zeros(8)
    direction[[2, 3, 4]] = [0.3, -0.7, 0.5]
    t = np.logspace(-14, 0, 400)
    Q = q_sing + t[:, None] * direction
    ref = np.array([np.linalg.svd(rtr6.jacobian(q), compute_uv=False)[-1] for q in Q])
    assert np.abs(min_singular_values(rtr6, Q) - ref).max() < 1e-12
    assert ref.min() < 1e-12 and ref.max() > 1e-2


def test_min_singular_values_other_arms(ur5, panda):
    for arm in (ur5, panda):
        Q = np.random.default_rng(9).uniform(-3, 3, size=(500, arm.nq))
        ref = np.array([np.linalg.svd(arm.jacobian(q), compute_uv=False)[-1] for q in Q])
        assert np.abs(min_singular_values(arm, Q, arm.end_frame) - ref).max() < 1e-12


def test_gram_jacobi_eigenvalues_with_repeated_and_zero_eigenvalues():
    rng = np.random.default_rng(0)
    N = 300
    U = np.linalg.qr(rng.normal(size=(N, 6, 6)))[0]
    lam = rng.uniform(0, 3, size=(N, 6))
    lam[: N // 3, :3] = 1.0  # triple eigenvalue
    lam[N // 3 : 2 * N // 3, -2:] = 0.0  # double zero
    G = np.einsum("nij,nj,nkj->nik", U, lam, U)
    out = gram_jacobi_eigenvalues(np.ascontiguousarray(G.transpose(1, 2, 0)))
    assert np.abs(out - np.sort(lam, axis=1)[:, ::-1]).max() < 1e-13


def test_single_configuration_accepted(rtr6):
    q = rtr6.random_configuration(0)
    assert min_singular_values(rtr6, q).shape == (1,)


def test_bad_input(rtr6):
    Q = rtr6.random_configuration(0, 3)
    with pytest.raises(UnknownFrameError, match="unknown frame 'tool'"):
        min_singular_values(rtr6, Q, frame="tool")
    bad = Q.copy()
    bad[1, 3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        min_singular_values(rtr6, bad)
    with pytest.raises(ValueError, match=r"shape \(N, 8\)"):
        min_singular_values(rtr6, Q[:, :7])
    with pytest.raises(ValueError, match=r"shape \(N, 8\)"):
        batch_jacobians(rtr6, np.zeros((2, 3, 8)))
    with pytest.raises(TypeError, match="pnskit Arm"):
        min_singular_values(object(), Q)


def test_non_serial_model_rejected():
    """Panda with its two finger joints is a tree: the Arm (and so every batch call) refuses it."""
    import example_robot_data

    model = example_robot_data.load("panda").model
    with pytest.raises(ModelError, match="not a serial chain"):
        Arm.from_model(model)


def test_gram_lambda_min_matches_eigvalsh_including_clusters():
    from pnskit.singularity.batch import gram_lambda_min

    rng = np.random.default_rng(1)
    N = 600
    U = np.linalg.qr(rng.normal(size=(N, 6, 6)))[0]
    lam = rng.uniform(0.01, 3, size=(N, 6))
    lam[: N // 4, :2] = lam[: N // 4, :1]  # double smallest
    lam[N // 4 : N // 2] = 1.3  # all equal
    lam[N // 2 : 3 * N // 4, 0] = lam[N // 2 : 3 * N // 4, 1] * (1 + 1e-9)  # near-cluster
    G = np.einsum("nij,nj,nkj->nik", U, lam, U)
    x, ok = gram_lambda_min(np.ascontiguousarray(G.transpose(1, 2, 0)))
    ref = np.linalg.eigvalsh(G)[:, 0]
    # simple and k-fold smallest eigenvalues converge; a double one may not within max_steps
    # (linear rate) and is then reported, so min_singular_values hands it to LAPACK
    assert ok[3 * N // 4 :].all() and ok[N // 4 : N // 2].all() and ok.mean() > 0.8
    assert np.abs(x[ok] - ref[ok]).max() < 1e-13
    assert np.all(x[ok] <= ref[ok] + 1e-13)  # monotone from below
