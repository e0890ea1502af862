"""Batched Jacobians and singular values of a serial arm (eqs. 1–3), compiled.

The map, the search and the figures evaluate σ_min(J(q)) on millions of
configurations. A per-configuration Pinocchio loop (``computeFrameJacobian`` +
``numpy.linalg.svd``) manages ~10⁴–10⁵ configurations/s; this module calls the
compiled kernels of :mod:`pnskit.kernel` on whole arrays (numba threads over rows).

Forward kinematics (read from the Pinocchio model by
:meth:`pnskit.kernel.ChainKernel.from_model`, so it works for any serial chain of
1-DOF revolute or prismatic joints, aligned or not): with ``oM_0 = I`` and for
joint k with parent placement ``M_k = (R_k, t_k)`` (``model.jointPlacements``)
and local axis ``a_k`` (the joint's motion subspace)

    R⁰_k = R_{k-1} R_k,   o_k = p_{k-1} + R_{k-1} t_k,   â_k = R⁰_k a_k,
    revolute:   R_{k} = R⁰_k Rot(a_k, q_k),  p_k = o_k
    prismatic:  R_{k} = R⁰_k,                p_k = o_k + â_k q_k,

with Rot(a, θ) = cos θ I + sin θ [a]_× + (1 − cos θ) a aᵀ (Rodrigues). The frame
origin is ``p_E = p_j + R_j t_E`` (j its parent joint). The Jacobian of eq. (1)
in world-aligned axes at ``p_E`` (Pinocchio's ``LOCAL_WORLD_ALIGNED``) has the
columns

    revolute:  [d_k; t_k] = [â_k × (p_E − o_k); â_k],
    prismatic: [d_k; t_k] = [â_k; 0],

and zero columns for joints after the frame's parent joint.

Singular values.

* :func:`min_singular_values`: per configuration the Gram matrix G = J Jᵀ (6 × 6)
  and λ_min(G) by Laguerre's iteration on det(G − xI) (:func:`gram_lambda_min`:
  Householder tridiagonalisation, then the characteristic polynomial and its
  derivatives by the three-term recurrence; monotone from x = 0, cubic),
  σ_min = √λ_min. G's rounding (ε·σ_max² in λ) makes σ = √λ accurate to
  ~ε σ_max²/(2σ) only, i.e. ~1e-8 near a singularity, so every row with
  λ_min < 1e-4·tr G (σ_min/σ_max ≲ 1e-2) or an unconverged iteration is recomputed
  by the SVD of J itself (:func:`pnskit.kernel.singular_values`, one-sided Jacobi).
  Every σ then has absolute error O(ε σ_max) also at singular configurations; the
  tests check agreement with the per-configuration SVD to 1e-12 on random and on
  singular configurations.
* :func:`batch_singular_values`: all singular values by the compiled SVD of each J.

Threads: numba's (``numba.set_num_threads``, default one per core);
``parallel=False`` runs on the calling thread only.
"""

from __future__ import annotations

import numpy as np

from ..arm import Arm
from ..errors import InputTypeError
from ..kernel import ACCURATE_BELOW, ChainKernel, gram_lambda_min_batch
from ..validation import as_matrix

__all__ = [
    "ChainKinematics",
    "chain_kinematics",
    "batch_jacobians",
    "batch_positions",
    "batch_singular_values",
    "min_singular_values",
    "relative_min_singular_values",
    "gram_jacobi_eigenvalues",
    "gram_lambda_min",
]

#: Kept for compatibility of the ``chunk`` arguments (the compiled kernels block internally).
CHUNK = 16384


class ChainKinematics:
    """The compiled kinematics (:class:`pnskit.kernel.ChainKernel`) of an arm, one per frame.

    Joint placements and axes are read from the Pinocchio model and cross-checked
    against Pinocchio on random configurations (a :class:`~pnskit.errors.ModelError`
    if they disagree, e.g. for a joint kind the kernel does not model).
    """

    def __init__(self, arm: Arm) -> None:
        self.arm = arm
        self.n = arm.nq
        self._kernels: dict[int, ChainKernel] = {}
        self.kernel(arm.end_frame)  # checks the model once

    def kernel(self, frame: str) -> ChainKernel:
        """The chain kernel of ``frame`` (built and checked on first use)."""
        fid = self.arm.frame_id(frame)
        ck = self._kernels.get(fid)
        if ck is None:
            ck = ChainKernel.from_model(self.arm.model, fid)
            self._kernels[fid] = ck
        return ck

    def positions(self, Q: np.ndarray, frame: str) -> np.ndarray:
        """Frame origins (N, 3) [m] for validated ``Q`` (N, n)."""
        return self.kernel(frame).jacobians(Q)[1]

    def jacobians(self, Q: np.ndarray, frame: str) -> np.ndarray:
        """Jacobians (N, 6, n), rows [v; ω], columns joints, for validated ``Q`` (N, n)."""
        return self.kernel(frame).jacobians(Q)[0]


def chain_kinematics(arm: Arm) -> ChainKinematics:
    """The (cached) :class:`ChainKinematics` of an arm."""
    kin = getattr(arm, "_pnskit_chain_kinematics", None)
    if kin is None:
        kin = ChainKinematics(arm)
        arm._pnskit_chain_kinematics = kin  # type: ignore[attr-defined]
    return kin


def _check(arm: Arm, Q, frame: str) -> np.ndarray:
    if not isinstance(arm, Arm):
        raise InputTypeError(f"arm must be a pnskit Arm, got {type(arm).__name__}")
    arm.frame_id(frame)  # UnknownFrameError (a ValueError) listing the valid frames
    Q = np.asarray(Q, dtype=float) if not isinstance(Q, np.ndarray) else Q
    if Q.ndim == 1 and Q.shape[0] == arm.nq:
        Q = Q[None, :]
    return np.ascontiguousarray(as_matrix(Q, arm.nq, "Q"), dtype=np.float64)


def batch_positions(arm: Arm, Q, frame: str = "E") -> np.ndarray:
    """World positions of a frame's origin [m] for each row of ``Q`` (N, nq) → (N, 3)."""
    Q = _check(arm, Q, frame)
    return chain_kinematics(arm).positions(Q, frame)


def batch_jacobians(arm: Arm, Q, frame: str = "E") -> np.ndarray:
    """Jacobians of eq. (1) (LOCAL_WORLD_ALIGNED, linear rows first), (N, 6, nq)."""
    Q = _check(arm, Q, frame)
    return chain_kinematics(arm).jacobians(Q, frame)


def gram_jacobi_eigenvalues(
    G: np.ndarray, max_sweeps: int = 10, tol: float = 1e-15, free_sweeps: int = 5
) -> np.ndarray:
    """Eigenvalues of a batch of symmetric matrices by cyclic Jacobi, vectorised.

    Args:
        G: (k, k, N) symmetric matrices in SoA layout (only the upper
           triangle is read). Overwritten.
        max_sweeps: cyclic sweeps at most (quadratic convergence; 6×6 needs 4–6).
        free_sweeps: sweeps done without the convergence test (5 suffice for
             random 6×6 Jacobian Gram matrices; the test then confirms).
        tol: a rotation (p, q) is skipped for the whole batch once every
             |G_pq| ≤ tol·√(G_pp G_qq); the loop stops when a sweep skips all.

    Returns:
        (N, k) eigenvalues, descending. Absolute error O(k ε ‖G‖).

    Rotation of (p, q) with α = G_pp, β = G_qq, γ = G_pq, δ = β − α:
    t = 2γ sgn δ / (|δ| + √(δ² + 4γ²)), c = 1/√(1+t²), s = c t;
    α ← α − tγ, β ← β + tγ, γ ← 0 and for r ∉ {p, q}
    G_rp ← c G_rp − s G_rq, G_rq ← s G_rp + c G_rq.
    """
    k = G.shape[0]
    N = G.shape[2]
    E = [[G[min(i, j), max(i, j)] for j in range(k)] for i in range(k)]
    tol2 = tol * tol
    t, c, s, w1, w2 = (np.empty(N) for _ in range(5))
    for sweep in range(max_sweeps):
        rotated = False
        for p in range(k - 1):
            for q in range(p + 1, k):
                a, b, g = E[p][p], E[q][q], E[p][q]
                if sweep >= free_sweeps:
                    np.multiply(a, b, out=w1)
                    np.abs(w1, out=w1)
                    w1 *= tol2
                    np.multiply(g, g, out=w2)
                    if not (w2 > w1).any():
                        continue
                rotated = True
                # t = 2γ sgn δ / (|δ| + hypot(δ, 2γ))
                np.subtract(b, a, out=w1)           # δ
                np.multiply(g, 2.0, out=w2)         # 2γ
                np.hypot(w1, w2, out=t)
                np.copysign(1.0, w1, out=s)         # sgn δ
                w2 *= s                             # 2γ sgn δ
                np.abs(w1, out=w1)
                t += w1
                t += 1e-300                         # δ = γ = 0 → t = 0
                np.divide(w2, t, out=t)             # t
                np.multiply(t, t, out=c)
                c += 1.0
                np.sqrt(c, out=c)
                np.reciprocal(c, out=c)             # c = 1/√(1+t²)
                np.multiply(c, t, out=s)            # s = c t
                np.multiply(t, g, out=w1)           # tγ
                a -= w1
                b += w1
                g[...] = 0.0
                for r in range(k):
                    if r == p or r == q:
                        continue
                    grp, grq = E[r][p], E[r][q]
                    np.multiply(s, grq, out=w1)
                    np.multiply(s, grp, out=w2)
                    grp *= c
                    grp -= w1
                    grq *= c
                    grq += w2
        if not rotated:
            break
    lam = np.stack([E[i][i] for i in range(k)], axis=1)
    lam.sort(axis=1)
    return lam[:, ::-1].copy()


#: Rows whose λ_min(J Jᵀ) < this × tr(J Jᵀ) are redone by the SVD of J (:data:`pnskit.kernel.ACCURATE_BELOW`).
ACCURATE_BELOW = ACCURATE_BELOW


def batch_singular_values(arm: Arm, Q, frame: str = "E", chunk: int = CHUNK) -> np.ndarray:
    """All min(6, nq) singular values of J(q) for each row of ``Q``, descending, (N, min(6, nq)).

    The compiled SVD of each Jacobian (:func:`pnskit.kernel.singular_values`: pivoted QR
    and one-sided Jacobi), so every σ has absolute error O(ε σ_max) everywhere.
    ``chunk`` is accepted for compatibility and unused.

    Raises:
        ValueError: ``Q`` is not (N, nq), or has NaN/inf; ``frame`` unknown
            (:class:`~pnskit.errors.UnknownFrameError`).
    """
    Q = _check(arm, Q, frame)
    return chain_kinematics(arm).kernel(frame).singular_values(Q)


def gram_lambda_min(G: np.ndarray, max_steps: int = 12, rtol: float = 1e-14) -> tuple[np.ndarray, np.ndarray]:
    """Smallest eigenvalue of a batch of SPD matrices by Laguerre's method on det(G − xI).

    Args:
        G: (k, k, N) symmetric positive semi-definite matrices (SoA layout, batch last).
        max_steps: Laguerre steps at most.
        rtol: a row has converged when its step is ≤ rtol·x (or ≤ 1e-300 absolute).

    Returns:
        (λ_min estimate (N,), converged mask (N,)).

    G/tr G is reduced to tridiagonal form by Householder similarity transforms; with
    p(x) = det(T − xI) = ∏(λ_i − x) and its derivatives from the three-term recurrence,
    g₁ = −p′/p = Σ 1/(λ_i − x) and h = g₁² − p″/p = Σ 1/(λ_i − x)². Laguerre's step
    x ← x + k/(g₁ + √((k−1)(k h − g₁²))) for a polynomial with real roots, started at
    x₀ = 0 ≤ λ_1, increases monotonically to λ_1 without passing it, cubically for a
    simple λ_1 and exactly in one step for a k-fold one; rows that do not converge within
    ``max_steps`` come back unconverged (p(x) ≤ 0 from rounding counts as converged: x is
    then λ_1 to rounding). The compiled iteration of
    :func:`pnskit.kernel.gram_lambda_min_batch`, the one :func:`min_singular_values` uses.
    """
    return gram_lambda_min_batch(np.ascontiguousarray(np.moveaxis(G, 2, 0)), max_steps, rtol)


def min_singular_values(arm: Arm, Q, frame: str = "E", chunk: int = CHUNK, parallel: bool = True) -> np.ndarray:
    """σ_min of the 6 × nq Jacobian (eq. 1, frame origin, world-aligned) per row of ``Q`` → (N,).

    σ_min = 0 ⇔ rank J < 6 ⇔ det(J Jᵀ) = 0 (eqs. 2–3). Units follow J: the
    linear rows are in m/rad, the angular rows dimensionless, so σ has mixed
    units; compare σ_min/σ_max (:func:`relative_min_singular_values`) across
    arms.

    Compiled (:func:`pnskit.kernel.min_singular_values_batch`): per configuration the
    Jacobian, λ_min(J Jᵀ) by Laguerre's method (:func:`gram_lambda_min`), σ_min = √λ_min.
    Rows where that cannot be accurate to 1e-12 — λ_min < 1e-4 · tr(J Jᵀ) (near a
    singularity, where the Gram matrix's ε·‖J‖² rounding would give σ errors up to
    ~1e-8) — or where the iteration did not converge are recomputed by the SVD of J
    itself. ``parallel``: numba threads over rows (else the calling thread only);
    ``chunk`` is accepted for compatibility and unused.
    """
    Q = _check(arm, Q, frame)
    return chain_kinematics(arm).kernel(frame).min_singular_values(Q, parallel)


def relative_min_singular_values(arm: Arm, Q, frame: str = "E") -> np.ndarray:
    """σ_min/σ_max per row of ``Q`` → (N,) (the test of ``verify.SINGULAR_RATIO``)."""
    s = batch_singular_values(arm, Q, frame)
    return s[:, -1] / s[:, 0]
