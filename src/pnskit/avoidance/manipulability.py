"""Manipulability gradient from Pinocchio's kinematic Hessian: avoidance for any arm without a map.

For an arm with no analytic singularity map, the repulsion of section 4 is
replaced by the gradient of a manipulability measure of the task Jacobian
J(q) (6 × m, linear rows first, world-aligned axes at the frame origin,
Pinocchio's LOCAL_WORLD_ALIGNED, eq. 1):

* ``log det(J Jᵀ)`` = 2 log S with Yoshikawa's S of eq. (3); smooth wherever J
  has full row rank, and ∂/∂q_k log det(J Jᵀ) = 2 tr((J Jᵀ)⁻¹ J (∂J/∂q_k)ᵀ);
* ``σ_min(J)``, for a simple smallest singular value with singular vectors
  (u, v):  ∂σ_min/∂q_k = uᵀ (∂J/∂q_k) v.

∂J/∂q_k comes from Pinocchio's analytic kinematic Hessian
(``computeJointKinematicHessians`` + ``getFrameKinematicHessian`` in
LOCAL_WORLD_ALIGNED), never from finite differences; the tests compare it
and both gradients with central differences. For a chain of 1-DOF joints it
is the Lie-bracket formula (column j, joint k before j: ∂J_j/∂q_k =
ad(J_k) J_j in the spatial frame), shifted to the frame origin.

Binding layout. In pin 4.1 the Python binding returns the (6, m, m) Eigen
tensor with its column-major buffer viewed as row-major. The true layout
``H[:, j, k] = ∂J_j/∂q_k`` is detected once per model from the structure of
the WORLD-frame Hessian (∂J_j/∂q_k = 0 for k ≥ j in the spatial frame) and
applied to every call, so a future binding fix cannot silently break it.

The preference. :class:`ManipulabilityGradient` pushes along the
*normalised* gradient ĝ = ∇m/‖∇m‖ of the chosen measure m, with the C¹
profile of :func:`~.profiles.repulsion` on σ_min:

    v_pref = gain · (1 − σ_min/σ_safe)² · ĝ   for σ_min < σ_safe, else 0   [rad/s],

σ_min in the units of J (mixed m/rad and rad/rad for a 6-D task). The
normalisation keeps the preference bounded by ``gain`` near the singularity,
where ‖∇ log det‖ grows like 1/σ_min.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import pinocchio as pin

from ..arm import Arm
from ..errors import InputError, ModelError
from ..kernel import ChainKernel, sigma_ratio_gradient_into
from ..pns.objective import Objective
from ..state import ArmState
from ..validation import as_configuration
from .profiles import repulsion

__all__ = [
    "sigma_ratio_gradient",
    "jacobian_derivatives",
    "log_det_gradient",
    "sigma_min_gradient",
    "manipulability_gradient",
    "ManipulabilityGradient",
]

_LAYOUT: dict[int, Literal["C", "F"]] = {}


def _hessian_layout(arm: Arm) -> Literal["C", "F"]:
    """'F' if the binding hands the tensor's column-major buffer as a C-ordered array, else 'C'."""
    key = id(arm.model)
    if key in _LAYOUT:
        return _LAYOUT[key]
    m, d = arm.model, arm.model.createData()
    q = np.clip(np.random.default_rng(0).uniform(-1, 1, arm.nq), arm.lower, arm.upper)
    pin.computeJointJacobians(m, d, q)
    pin.computeJointKinematicHessians(m, d, q)
    raw = np.array(pin.getJointKinematicHessian(m, d, m.njoints - 1, pin.WORLD))
    n = arm.nq
    upper = np.triu(np.ones((n, n), dtype=bool))  # k ≥ j: must be zero in WORLD
    scores: dict[Literal["C", "F"], float] = {}
    orders: tuple[Literal["C", "F"], ...] = ("C", "F")
    for order in orders:
        H = raw.reshape(-1).reshape((6, n, n), order=order)
        scores[order] = float(np.abs(H[:, upper]).max())
    layout = min(scores, key=scores.__getitem__)
    scale = float(np.abs(raw).max()) or 1.0
    if scores[layout] > 1e-12 * scale:  # neither reading has the spatial-Jacobian structure
        raise RuntimeError(f"cannot determine Pinocchio's kinematic-Hessian layout (scores {scores})")
    _LAYOUT[key] = layout
    return layout


def jacobian_derivatives(arm: Arm, q, frame: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """J(q) and its derivatives ∂J/∂q_k at a frame (analytic, from Pinocchio's kinematic Hessian).

    Args:
        arm: the arm.
        q: configuration (nq,).
        frame: frame name (default ``arm.end_frame``).

    Returns:
        ``(J, dJ)``: J (6, nq) in LOCAL_WORLD_ALIGNED (linear rows first, as
        :meth:`Arm.jacobian`), and dJ (nq, 6, nq) with ``dJ[k] = ∂J/∂q_k``.
    """
    q = as_configuration(q, arm.nq, arm.joint_names)
    fid = arm.frame_id(frame or arm.end_frame)
    layout = _hessian_layout(arm)
    m, d = arm.model, arm.data
    pin.computeJointJacobians(m, d, q)
    pin.computeJointKinematicHessians(m, d, q)
    pin.updateFramePlacements(m, d)
    J = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED).reshape(6, -1)
    raw = np.array(pin.getFrameKinematicHessian(m, d, fid, pin.LOCAL_WORLD_ALIGNED))
    H = raw.reshape(-1).reshape((6, arm.nq, arm.nq), order=layout)  # H[:, j, k] = ∂J_j/∂q_k
    return np.array(J), np.ascontiguousarray(H.transpose(2, 0, 1))


def sigma_ratio_gradient(arm_or_chain: Arm | ChainKernel, q, frame: str | None = None) -> tuple[float, np.ndarray]:
    """``(r, ∇r)``: r = σ_min(J)/σ_max(J) at ``q`` and its gradient [1/rad], one compiled call.

    ∂r/∂q_k = (u_minᵀ ∂_kJ v_min · σ_max − σ_min · u_maxᵀ ∂_kJ v_max) / σ_max² (the
    conditioning guard's formula, :mod:`.guard`), with ∂_kJ from J itself
    (:func:`pnskit.kernel.sigma_ratio_gradient_into`: chain kinematics, the compiled SVD
    and the geometric Jacobian derivative; no Pinocchio call, no allocation beyond ∇r).

    Args:
        arm_or_chain: an :class:`~pnskit.arm.Arm` (its compiled chain for ``frame`` is built
            and checked once, then cached on the arm) or a :class:`~pnskit.kernel.ChainKernel`
            (``frame`` is then ignored; ``q`` is not validated — the control loop's fast path).
        q: configuration (nq,) [rad, m].
        frame: task frame of the Arm (default ``arm.end_frame``).

    Returns:
        r (dimensionless, J in its mixed m/rad units) and ∇r (nq,). An arm that is not a serial
        chain of 1-DOF joints falls back to Pinocchio's kinematic Hessian
        (:func:`jacobian_derivatives`) and numpy's SVD, with the same result.
    """
    if isinstance(arm_or_chain, ChainKernel):
        grad = np.empty(arm_or_chain.m)
        return float(sigma_ratio_gradient_into(q, arm_or_chain.chain, grad)), grad
    arm = arm_or_chain
    q = as_configuration(q, arm.nq, arm.joint_names)
    frame = frame or arm.end_frame
    from ..singularity.batch import chain_kinematics

    try:
        chain = chain_kinematics(arm).kernel(frame).chain
    except ModelError:
        return _sigma_ratio_gradient_pinocchio(arm, q, frame)
    grad = np.empty(arm.nq)
    return float(sigma_ratio_gradient_into(np.ascontiguousarray(q, dtype=float), chain, grad)), grad


def _sigma_ratio_gradient_pinocchio(arm: Arm, q: np.ndarray, frame: str) -> tuple[float, np.ndarray]:
    """:func:`sigma_ratio_gradient` from Pinocchio's kinematic Hessian and numpy's SVD."""
    J, dJ = jacobian_derivatives(arm, q, frame)
    U, s, Vt = np.linalg.svd(J)
    p = min(J.shape) - 1
    g_min = np.einsum("i,kij,j->k", U[:, p], dJ, Vt[p])
    g_max = np.einsum("i,kij,j->k", U[:, 0], dJ, Vt[0])
    smax = float(s[0])
    if not smax > 0.0:
        return 0.0, np.zeros(arm.nq)
    return float(s[p]) / smax, (g_min * smax - float(s[p]) * g_max) / (smax * smax)


def log_det_gradient(J: np.ndarray, dJ: np.ndarray) -> tuple[float, np.ndarray]:
    """``(log det(J Jᵀ), ∇)`` with ∂_k = 2 tr((JJᵀ)⁻¹ J ∂_kJᵀ).

    Evaluated through the SVD J = U Σ Vᵀ (rows ≤ columns): (JJᵀ)⁻¹J = U Σ⁻¹ V_rᵀ
    = (J⁺)ᵀ and log det = 2 Σ log σ_i, which avoids squaring the condition
    number of J.

    Raises:
        InputError: J is (numerically) rank deficient, σ_min ≤ 1e-12 σ_max:
            log det(J Jᵀ) and its gradient are undefined there (use σ_min).
    """
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    if s[-1] <= 1e-12 * s[0]:
        raise InputError(
            f"J is rank deficient (σ_min/σ_max = {s[-1] / s[0]:.3g}): log det(J Jᵀ) and its gradient "
            "are undefined (use measure='sigma_min')"
        )
    X = (U / s) @ Vt  # (JJᵀ)⁻¹ J, (6, nq)
    grad = 2.0 * np.einsum("ij,kij->k", X, dJ)
    return float(2.0 * np.sum(np.log(s))), grad


def sigma_min_gradient(J: np.ndarray, dJ: np.ndarray) -> tuple[float, np.ndarray]:
    """``(σ_min, ∇σ_min)`` with ∂_k σ_min = uᵀ ∂_kJ v (valid where σ_min is simple)."""
    U, s, Vt = np.linalg.svd(J)
    r = min(J.shape) - 1
    u, v = U[:, r], Vt[r]
    return float(s[r]), np.einsum("i,kij,j->k", u, dJ, v)


def manipulability_gradient(arm: Arm, q, measure: str = "logdet", frame: str | None = None) -> tuple[float, np.ndarray]:
    """Value and analytic gradient of ``"logdet"`` (log det JJᵀ) or ``"sigma_min"`` at q."""
    if measure not in ("logdet", "sigma_min"):
        raise InputError(f"measure must be 'logdet' or 'sigma_min', got {measure!r}")
    J, dJ = jacobian_derivatives(arm, q, frame)
    return log_det_gradient(J, dJ) if measure == "logdet" else sigma_min_gradient(J, dJ)


class ManipulabilityGradient(Objective):
    """Joint-velocity preference up the manipulability gradient (any serial arm).

    Args:
        arm: the arm.
        measure: direction from ``"logdet"`` (default, smooth) or ``"sigma_min"``.
        sigma_safe: σ_min below which the preference acts (units of J); ``inf``
            for always on (plain gradient projection, eq. 5, with normalised h).
        gain: largest preferred speed [rad/s].
        frame: task frame (default ``arm.end_frame``).

    Exactly at a rank loss the log-det direction is undefined: the σ_min direction is used
    instead; if that gradient vanishes too the preference is zero. In a step, σ_min(J) and that
    case go to the step's diagnostics (``"manipulability_gradient.sigma_min"``,
    ``"manipulability_gradient.degenerate"``).
    """

    name = "manipulability_gradient"

    def __init__(
        self,
        arm: Arm,
        measure: str = "logdet",
        sigma_safe: float = 0.05,
        gain: float = 0.5,
        frame: str | None = None,
    ) -> None:
        if measure not in ("logdet", "sigma_min"):
            raise InputError(f"measure must be 'logdet' or 'sigma_min', got {measure!r}")
        if not (sigma_safe > 0) or math.isnan(sigma_safe):
            raise InputError(f"sigma_safe must be positive, got {sigma_safe!r}")
        if not (math.isfinite(gain) and gain > 0):
            raise InputError(f"gain must be a positive finite speed [rad/s], got {gain!r}")
        self.arm, self.measure, self.sigma_safe, self.gain = arm, measure, float(sigma_safe), float(gain)
        self.frame = frame or arm.end_frame
        arm.frame_id(self.frame)

    def __call__(self, q) -> np.ndarray:
        return self._preference(q)[0]

    def velocity(self, state: ArmState) -> np.ndarray:
        """The preference at the step's state, with σ_min(J) in the step's diagnostics."""
        v, smin, degenerate = self._preference(state.q)
        state.diagnostics["manipulability_gradient.sigma_min"] = smin
        if degenerate:
            state.diagnostics["manipulability_gradient.degenerate"] = True
        return v

    def _preference(self, q) -> tuple[np.ndarray, float, bool]:
        """``(preference, σ_min(J), degenerate)`` at q (class doc)."""
        J, dJ = jacobian_derivatives(self.arm, q, self.frame)
        s = np.linalg.svd(J, compute_uv=False)
        smin = float(s[-1])
        if smin >= self.sigma_safe:
            return np.zeros(self.arm.nq), smin, False
        mag = self.gain if math.isinf(self.sigma_safe) else float(repulsion(smin, self.sigma_safe, self.gain))
        g = None
        if self.measure == "logdet" and smin > 1e-12 * s[0]:
            g = log_det_gradient(J, dJ)[1]
        if g is None or not np.isfinite(g).all():
            g = sigma_min_gradient(J, dJ)[1]
        n = float(np.linalg.norm(g))
        if not math.isfinite(n) or n <= 1e-300:
            return np.zeros(self.arm.nq), smin, True
        return mag * g / n, smin, False

    def __repr__(self) -> str:
        return f"ManipulabilityGradient(measure={self.measure!r}, sigma_safe={self.sigma_safe}, gain={self.gain})"
