"""NullSpaceQP backends: the default (reused ProxQP) and every qpsolvers solver installed
give the same optimum as an independent KKT solve on random problems."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pnskit.errors import InputError, SolverError
from pnskit.pns.qp import NullSpaceQP, available_backends

qpsolvers = pytest.importorskip("qpsolvers")

BACKENDS = ["proxsuite", *qpsolvers.available_solvers]


def _make(backend):
    """The default backend with PNS's settings; qpsolvers' ProxQP (eps 1e-5 by
    default) given PNS's tolerances; any other solver with its own defaults."""
    if backend == "proxsuite":
        return NullSpaceQP()
    if backend == "proxqp":
        return NullSpaceQP(backend="proxqp", backend_options={
            "eps_abs": 1e-10, "eps_rel": 0.0, "check_duality_gap": True,
            "eps_duality_gap_abs": 1e-10, "eps_duality_gap_rel": 0.0})
    return NullSpaceQP(backend=backend)


def _kkt_optimum(H, g, A, b, C, l, u):
    """Brute-force optimum of ½tᵀHt + gᵀt s.t. A t = b, l ≤ C t ≤ u (H SPD): the KKT
    point of every choice of active rows (each inactive, at its lower or at its upper
    side), solved as equalities; the best feasible one is the optimum."""
    k = H.shape[0]
    best, best_f = None, np.inf
    for sides in itertools.product((None, "l", "u"), repeat=C.shape[0]):
        rows = [C[i] for i, s in enumerate(sides) if s]
        rhs = [l[i] if s == "l" else u[i] for i, s in enumerate(sides) if s]
        if any(not np.isfinite(r) for r in rhs) or len(rows) + len(b) > k:
            continue
        E = np.vstack([A, *rows]) if rows else A
        e = np.concatenate([b, rhs])
        m = E.shape[0]
        K = np.block([[H, E.T], [E, np.zeros((m, m))]])
        if np.linalg.matrix_rank(K) < k + m:
            continue
        t = np.linalg.solve(K, np.concatenate([-g, e]))[:k]
        if np.all(C @ t >= l - 1e-9) and np.all(C @ t <= u + 1e-9):
            f = 0.5 * t @ H @ t + g @ t
            if f < best_f:
                best, best_f = t, f
    return best


def _problem(rng, k, n_eq, n_in):
    M = rng.normal(size=(k, k))
    H = M @ M.T + 0.1 * np.eye(k)
    g = rng.normal(size=k) * 3
    A = rng.normal(size=(n_eq, k))
    t0 = rng.normal(size=k)  # a feasible point
    b = A @ t0
    C = rng.normal(size=(n_in, k))
    l = C @ t0 - rng.uniform(0.05, 1.0, n_in)
    u = C @ t0 + rng.uniform(0.05, 1.0, n_in)
    open_side = rng.random(n_in)
    l[open_side < 0.2] = -np.inf
    u[open_side > 0.8] = np.inf
    return H, g, A, b, C, l, u


ONE_SIDED_PROXQP = pytest.mark.xfail(
    strict=True,
    reason="qpsolvers hands ProxQP the one-sided rows G t <= h, on which it reports some feasible "
    "problems primal infeasible (one of these 300); the default backend gives it l <= C t <= u",
)


@pytest.mark.parametrize(
    "backend", [pytest.param(b, marks=ONE_SIDED_PROXQP) if b == "proxqp" else b for b in BACKENDS]
)
def test_backends_match_independent_kkt(backend):
    rng = np.random.default_rng(7)
    qp = _make(backend)
    active = 0
    for _ in range(300):
        k = int(rng.integers(2, 4))
        n_eq, n_in = int(rng.integers(0, 2)), int(rng.integers(1, 5))
        H, g, A, b, C, l, u = _problem(rng, k, n_eq, n_in)
        ref = _kkt_optimum(H, g, A, b, C, l, u)
        sol = qp.solve(H, g, A if n_eq else None, b if n_eq else None, C, l, u)
        assert not sol.infeasible, sol.status
        assert sol.status == ("proxqp" if backend == "proxsuite" else f"qpsolvers:{backend}")
        np.testing.assert_allclose(sol.t, ref, atol=1e-6, err_msg=f"{backend}: {sol.status}")
        unconstrained = np.linalg.solve(H, -g)
        active += not np.allclose(ref, unconstrained, atol=1e-6)
    assert active > 150  # most problems have active rows: the rows were really solved


def test_backends_agree_on_equality_rows():
    rng = np.random.default_rng(3)
    solvers = [_make(name) for name in BACKENDS]
    for _ in range(40):
        H, g, A, b, *_ = _problem(rng, 3, 2, 0)
        ref = np.linalg.solve(np.block([[H, A.T], [A, np.zeros((2, 2))]]), np.concatenate([-g, b]))[:3]
        for qp in solvers:
            np.testing.assert_allclose(qp.solve(H, g, A, b).t, ref, atol=1e-7, err_msg=qp.backend)


@pytest.mark.parametrize("backend", BACKENDS)
def test_infeasible_boxes_fall_back_to_equalities(backend):
    qp = _make(backend)
    H, g = np.eye(2), np.array([1.0, -2.0])
    C = np.array([[1.0, 0.0], [1.0, 0.0]])  # t0 ≥ 1 and t0 ≤ −1
    sol = qp.solve(H, g, None, None, C, np.array([1.0, -np.inf]), np.array([np.inf, -1.0]))
    assert sol.infeasible
    np.testing.assert_allclose(sol.t, -g)


def test_unknown_backend_lists_the_installed_ones():
    with pytest.raises(InputError, match="unknown QP backend 'nope'") as info:
        NullSpaceQP(backend="nope")
    assert isinstance(info.value, ValueError)
    for name in qpsolvers.available_solvers:
        assert name in str(info.value)
    assert available_backends() == ("proxsuite", *qpsolvers.available_solvers)
    with pytest.raises(InputError, match="backend_options"):
        NullSpaceQP(backend_options={"eps_abs": 1e-9})


@pytest.mark.parametrize("backend", qpsolvers.available_solvers)
def test_a_raising_backend_gives_solver_error(backend):
    qp = NullSpaceQP(backend=backend, backend_options={"no_such_option": 1})
    with pytest.raises(SolverError, match=f"QP backend '{backend}' failed") as info:
        qp.solve(np.eye(2), np.ones(2), None, None, np.eye(2), -0.1 * np.ones(2), 0.1 * np.ones(2))
    assert isinstance(info.value, RuntimeError) and info.value.__cause__ is not None
