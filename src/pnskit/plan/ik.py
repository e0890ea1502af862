"""Batched inverse kinematics of the end frame with a null-space preference.

For each row ``q`` of a batch, Newton steps on the pose error of the task frame E,

    e = [p_d − p(q) ; log(R_d R(q)ᵀ)]                       (6,) [m; rad], world axes,
    Δq = J⁺ e + (I − J⁺ J) k (q_pref − q),                  J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹,

i.e. Gauss–Newton on the task with the redundancy pulled toward ``q_pref`` (k = 1: the
full null-space projection of the offset each step, which converges to the point of the
self-motion manifold nearest ``q_pref`` to first order). λ is tiny (1e-9 relative to the
scale of J Jᵀ): it only keeps the solve defined on an exact singularity; the planners never
accept such configurations. Steps are capped at ``max_step`` [rad | m] (∞-norm).

Kinematics come from the compiled chain (:class:`pnskit.kernel.ChainKernel`, checked
against Pinocchio when built), batched: ``jacobians_batch`` gives J and the frame origin p of
every row in one call; the rotation's first two columns are the origins of two auxiliary
frames, E displaced by 1 m along its own x and y axes, minus p (the third is their cross
product) — three batched calls instead of one call per row. The auxiliary chains are checked
against the per-row kinematics when built (else the per-row path is used). Everything else
is vectorised over the batch.

**Inside the joint limits** (:meth:`BatchIK.solve_within`): the same Newton iteration with each
step the box-constrained least-squares problem

    min_Δ ½‖J Δ − e‖² + ½ ρ ‖Δ‖²   s.t.  max(q_lo − q, −max_step) ≤ Δ ≤ min(q_hi − q, max_step),

ρ = 1e-12 · tr(JᵀJ) (keeps H = JᵀJ + ρI definite on a wide J), solved by proxsuite's dense
ProxQP with its native box constraints, one QP a row and step (≈ 130–170 µs of CPU each, 5–8 ProxQP
iterations at the median: ``benchmarks/bench_ik_limits.py``; the planners call
it only on rows the unconstrained iteration took out of the limits, a path refinement's or a
layer's last resort; on a square J near a singularity ProxQP can run to its cap of 1000 iterations,
about 5 ms on UR5, and the step is then 0). The QP's x is clipped to the box afterwards (ProxQP meets it to its
tolerance, the limits must hold exactly), so every iterate is inside the limits.
"""

from __future__ import annotations

import numpy as np

from ..arm import Arm
from ..errors import InputError
from ..kernel import jacobians_batch

__all__ = ["BatchIK", "rotation_log", "IKResult"]


def rotation_log(R: np.ndarray) -> np.ndarray:
    """``log₃`` of a batch of rotations (N, 3, 3) → rotation vectors (N, 3) [rad].

    The axis from the skew part where the angle is below π − 1e-6; near π (where that part
    vanishes) from the diagonal, signs fixed by the off-diagonal terms."""
    R = np.asarray(R, dtype=float)
    tr = np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) * 0.5, -1.0, 1.0)
    theta = np.arccos(tr)
    w = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    s = np.sin(theta)
    small = theta < 1e-8
    factor = np.where(small, 0.5 + theta * theta / 12.0, theta / (2.0 * np.where(small, 1.0, s)))
    out = w * factor[:, None]
    near_pi = theta > np.pi - 1e-6
    for i in np.flatnonzero(near_pi):
        Ri = R[i]
        d = np.sqrt(np.maximum((np.diag(Ri) + 1.0) * 0.5, 0.0))
        k = int(np.argmax(d))
        axis = np.empty(3)
        axis[k] = d[k]
        for j in range(3):
            if j != k:
                axis[j] = (Ri[k, j] + Ri[j, k]) / (4.0 * d[k])
        if axis @ w[i] < 0:
            axis = -axis
        out[i] = theta[i] * axis / np.linalg.norm(axis)
    return out


class IKResult:
    """Outcome of :meth:`BatchIK.solve`: ``q`` (N, n), position/orientation errors (N,) [m, rad],
    ``converged`` (N,) bool, and the final kinematics ``J`` (N, 6, n), ``p`` (N, 3), ``R`` (N, 3, 3)."""

    __slots__ = ("q", "position_error", "orientation_error", "converged", "J", "p", "R")

    def __init__(self, q, position_error, orientation_error, converged, J, p, R) -> None:
        self.q, self.position_error, self.orientation_error = q, position_error, orientation_error
        self.converged, self.J, self.p, self.R = converged, J, p, R


class BatchIK:
    """Vectorised IK of ``arm``'s task frame (module doc).

    Args:
        arm: the arm (a serial chain of 1-DOF joints: the compiled kernel's domain).
        frame: task frame (default ``arm.end_frame``).
    """

    def __init__(self, arm: Arm, frame: str | None = None) -> None:
        self.arm = arm
        self.frame = frame or arm.end_frame
        self.kernel = arm.chain_kernel(arm.frame_id(self.frame))
        self.n = arm.nq
        self._axes = self._axis_chains()

    def _axis_chains(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Chains of E + 1 m·x_E and E + 1 m·y_E (module doc), or None if they do not check out."""
        chain = self.kernel.chain
        try:
            last = chain[-1]
            t, Rf = last[0:3].copy(), last[3:12].reshape(3, 3)
            out = []
            for axis in (0, 1):
                c = chain.copy()
                c[-1, 0:3] = t + Rf[:, axis]
                out.append(np.ascontiguousarray(c))
            Q = np.ascontiguousarray(np.random.default_rng(0).uniform(-3.0, 3.0, (4, self.n)))
            _, P, R = self._batched(Q, (out[0], out[1]))
            _, P1, R1 = self._rowwise(Q)
            if np.abs(P - P1).max() <= 1e-12 and np.abs(R - R1).max() <= 1e-12:
                return out[0], out[1]
        except (IndexError, ValueError):  # a chain layout other than the one documented in pnskit.kernel
            pass
        return None

    def _batched(self, Q: np.ndarray, axes: tuple[np.ndarray, np.ndarray]):
        J, P = jacobians_batch(Q, self.kernel.chain, False)
        Px = jacobians_batch(Q, axes[0], False)[1] - P
        Py = jacobians_batch(Q, axes[1], False)[1] - P
        R = np.empty((len(Q), 3, 3))
        R[:, :, 0] = Px
        R[:, :, 1] = Py
        R[:, :, 2] = np.cross(Px, Py)
        return J, P, R

    def kinematics(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(J (N, 6, n), p (N, 3), R (N, 3, 3))`` of the task frame for validated rows of ``Q``."""
        Q = np.ascontiguousarray(Q, dtype=np.float64)
        if self._axes is not None:
            return self._batched(Q, self._axes)
        return self._rowwise(Q)

    def _rowwise(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        N = len(Q)
        J = np.empty((N, 6, self.n))
        P = np.empty((N, 3))
        R = np.empty((N, 3, 3))
        kin = self.kernel.kinematics
        for i in range(N):
            J[i], P[i], R[i] = kin(np.ascontiguousarray(Q[i]))
        return J, P, R

    def errors(self, Q: np.ndarray, p_d: np.ndarray, R_d: np.ndarray):
        """``(e (N, 6), J, p, R)``: the pose error of the module doc at each row of ``Q``."""
        J, P, R = self.kinematics(Q)
        e = np.empty((len(Q), 6))
        e[:, :3] = p_d - P
        e[:, 3:] = rotation_log(R_d @ np.transpose(R, (0, 2, 1)))
        return e, J, P, R

    def solve(self, Q0: np.ndarray, p_d: np.ndarray, R_d: np.ndarray, q_pref: np.ndarray | None = None,
              iterations: int = 8, tol: float = 1e-10, max_step: float = 0.3, null_gain: float = 1.0) -> IKResult:
        """IK from the rows of ``Q0`` (N, n) toward the poses ``p_d`` (N, 3) | (3,), ``R_d`` (N, 3, 3) | (3, 3).

        Stops early once every row has ‖e_p‖ ≤ tol [m] and ‖e_R‖ ≤ tol [rad]; rows that have
        converged are not stepped further. ``q_pref`` (N, n): the null-space target (default
        the start rows)."""
        Q = np.array(Q0, dtype=float, copy=True)
        N = len(Q)
        p_d = np.broadcast_to(np.asarray(p_d, dtype=float), (N, 3))
        R_d = np.broadcast_to(np.asarray(R_d, dtype=float), (N, 3, 3))
        pref = Q.copy() if q_pref is None else np.asarray(q_pref, dtype=float)
        eye6 = np.eye(6)
        e, J, P, R = self.errors(Q, p_d, R_d)
        for _ in range(iterations):
            ep = np.linalg.norm(e[:, :3], axis=1)
            er = np.linalg.norm(e[:, 3:], axis=1)
            active = (ep > tol) | (er > tol)
            if not active.any():
                break
            idx = np.flatnonzero(active)
            Ja = J[idx]
            JJt = Ja @ np.transpose(Ja, (0, 2, 1))
            lam = 1e-18 * np.maximum(np.trace(JJt, axis1=1, axis2=2), 1e-300)
            A = JJt + lam[:, None, None] * eye6
            task = np.einsum("nji,nj->ni", Ja, np.linalg.solve(A, e[idx][..., None])[..., 0])
            off = null_gain * (pref[idx] - Q[idx])
            # (I − J⁺J) off = off − Jᵀ (JJᵀ)⁻¹ J off
            Joff = np.einsum("nij,nj->ni", Ja, off)
            null = off - np.einsum("nji,nj->ni", Ja, np.linalg.solve(A, Joff[..., None])[..., 0])
            dq = task + null
            big = np.abs(dq).max(axis=1)
            scale = np.where(big > max_step, max_step / np.maximum(big, 1e-300), 1.0)
            Q[idx] += dq * scale[:, None]
            self._update(Q, idx, p_d, R_d, e, J, P, R)
        return _result(Q, e, J, P, R, tol)

    def solve_within(self, Q0: np.ndarray, p_d: np.ndarray, R_d: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                     iterations: int = 30, tol: float = 1e-10, max_step: float = 0.3) -> IKResult:
        """IK from the rows of ``Q0`` (N, n), clipped into [``lower``, ``upper``] (n,) first, toward the poses
        ``p_d`` (N, 3) | (3,), ``R_d`` (N, 3, 3) | (3, 3), every iterate inside the limits: each Newton step
        is the box-constrained least-squares QP of the module doc, solved by proxsuite. No null-space
        preference (the box decides where the redundancy goes). ``converged`` as :meth:`solve`'s."""
        lower = np.asarray(lower, dtype=float).reshape(-1)
        upper = np.asarray(upper, dtype=float).reshape(-1)
        if lower.shape != (self.n,) or upper.shape != (self.n,) or not (lower <= upper).all():
            raise InputError(f"solve_within needs lower ≤ upper, both ({self.n},)")
        Q = np.clip(np.array(Q0, dtype=float, copy=True), lower, upper)
        N = len(Q)
        p_d = np.broadcast_to(np.asarray(p_d, dtype=float), (N, 3))
        R_d = np.broadcast_to(np.asarray(R_d, dtype=float), (N, 3, 3))
        e, J, P, R = self.errors(Q, p_d, R_d)
        qp = _BoxStepQP(self.n)
        for _ in range(iterations):
            ep = np.linalg.norm(e[:, :3], axis=1)
            er = np.linalg.norm(e[:, 3:], axis=1)
            active = np.flatnonzero((ep > tol) | (er > tol))
            if not active.size:
                break
            for i in active:
                lo = np.maximum(lower - Q[i], -max_step)
                hi = np.minimum(upper - Q[i], max_step)
                Q[i] = np.clip(Q[i] + qp.step(J[i], e[i], lo, hi), lower, upper)
            self._update(Q, active, p_d, R_d, e, J, P, R)
        return _result(Q, e, J, P, R, tol)

    def _update(self, Q, idx, p_d, R_d, e, J, P, R) -> None:
        """The pose error and kinematics of the rows ``idx`` of ``Q`` after a step, into ``e, J, P, R``."""
        e_a, J_a, P_a, R_a = self.errors(Q[idx], p_d[idx], R_d[idx])
        e[idx], J[idx], P[idx], R[idx] = e_a, J_a, P_a, R_a

    def null_space(self, J: np.ndarray) -> np.ndarray:
        """Orthonormal null-space bases (N, n, n − 6) of a batch of (N, 6, n) Jacobians (by SVD)."""
        _, _, Vt = np.linalg.svd(J)
        return np.transpose(Vt[:, 6:, :], (0, 2, 1))


def _result(Q, e, J, P, R, tol: float) -> IKResult:
    """The :class:`IKResult` of final rows: converged where both errors are within 10 × ``tol`` and q is finite."""
    ep = np.linalg.norm(e[:, :3], axis=1)
    er = np.linalg.norm(e[:, 3:], axis=1)
    ok = (ep <= max(tol, 1e-12) * 10) & (er <= max(tol, 1e-12) * 10) & np.isfinite(Q).all(axis=1)
    return IKResult(Q, ep, er, ok, J, P, R)


class _BoxStepQP:
    """The step QP of :meth:`BatchIK.solve_within` on proxsuite's dense ProxQP with box constraints:
    ``min ½ Δᵀ(JᵀJ + ρI)Δ − (Jᵀe)ᵀΔ`` s.t. ``lo ≤ Δ ≤ hi`` (module doc); Δ [rad | m] clipped into the box.
    A step ProxQP does not solve is 0 (the iterate stays; the row then does not converge)."""

    #: ProxQP's absolute KKT tolerance: the Newton iteration corrects a step's residual (the clip keeps the box).
    EPS_ABS = 1e-10

    def __init__(self, n: int) -> None:
        import proxsuite

        px = self._px = proxsuite.proxqp
        self.n = n
        qp = self._qp = px.dense.QP(n, 0, 0, True)  # one problem, re-initialised per step
        qp.settings.eps_abs = self.EPS_ABS
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = 1000
        qp.settings.initial_guess = px.InitialGuess.NO_INITIAL_GUESS

    def step(self, J: np.ndarray, e: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        H = J.T @ J
        H[np.diag_indices_from(H)] += 1e-12 * max(float(np.trace(H)), 1e-300)
        g = -(J.T @ e)
        if not (np.isfinite(H).all() and np.isfinite(g).all()):
            return np.zeros(self.n)
        px, qp = self._px, self._qp
        qp.init(H, g, None, None, None, None, None, lo, hi)
        qp.solve()
        x = np.asarray(qp.results.x, dtype=float)
        if qp.results.info.status != px.QPSolverOutput.PROXQP_SOLVED or not np.isfinite(x).all():
            return np.zeros(self.n)
        return np.clip(x, lo, hi)
