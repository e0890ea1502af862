"""Conditioning guard: a lower bound on σ_min/σ_max as one braking-aware inequality row (beyond the paper).

A joint-space distance to the map (eq. 9) does not bound the conditioning of J: at
d = d_circ = 0.1 rad from the manifolds of the RTR⁶ arm, σ_min/σ_max goes down to about
10⁻³ = ε of eq. (12) (median 9·10⁻³; per manifold in ``benchmarks/bench_conditioning.py``), so
keeping d ≥ d_circ still allows joint speeds of ‖ẋ‖/σ_crit. The guard bounds the ratio itself,

    r(q) = σ_min(J(q)) / σ_max(J(q)) ≥ r_min,

on every arm, with or without a map. Inside the zone r < zone·r_min it adds one inequality row
on the unit gradient ĝ = ∇r/‖∇r‖ (the speed along it in rad/s), with the first-order distance
to the level set, h = (r − r_min)/‖∇r‖ [rad]:

    ĝ · q̇ ≥ −min( γ h,  v_brake(h; a_g) ),    v_brake(h; a) = a (√(dt² + 2h/a) − dt),

* ``γ h`` — a discrete-time control barrier (γ = min(rate, 1/(2 dt))): r decays at most
  exponentially towards r_min;
* ``v_brake`` — the stopping bound of the envelope's position limits (:mod:`pnskit.pns.envelope`)
  along ĝ, with ``a_g = κ · min_i a_i/|ĝ_i|`` the share κ of the deceleration along ĝ that the
  joint acceleration limits allow: from an approach speed below it the arm can still stop before
  r_min at its acceleration limits, with the command held for dt (second order in the step; the
  first-order barrier alone asks for decelerations the envelope may refuse).

From below r_min (a start on a manifold) the row is *soft* (below the task: the null space leaves
the map while the task waits, E is not pushed off its path to do it) and asks r to rise at rate
γ (r_min − r), with the speed along ĝ capped (``max_escape_speed``, 0.1 rad/s). The row
is a safety row of the step QP (:mod:`pnskit.pns.step_qp`): the task is time-scaled, then left,
before it is relaxed. The gradient is analytic,

    ∂r/∂q_k = (u_minᵀ ∂_kJ v_min · σ_max − σ_min · u_maxᵀ ∂_kJ v_max) / σ_max²,

with ∂_kJ from Pinocchio's kinematic Hessian (:func:`.manipulability.jacobian_derivatives`; the
tests compare it with central differences). Where σ_min is a double singular value the gradient
is not unique; the row uses the pair the SVD returns and is re-evaluated every step. Where ‖∇r‖
vanishes (a stationary point of r) no row is emitted.
"""

from __future__ import annotations

import math

import numpy as np

from ..arm import Arm
from ..errors import InputError, ModelError
from ..kernel import ChainKernel, sigma_ratio_gradient_into
from ..pns.constraint import SAFETY, SOFT, Constraint, Rows
from ..state import ArmState
from ..validation import fast_norm
from .manipulability import jacobian_derivatives
from .profiles import braking_speed

__all__ = ["ConditioningGuard", "DEFAULT_RATIO_MIN"]

#: Default bound on σ_min/σ_max: 5ε of eq. (12) with ε = 1e-3, so the handling of
#: eq. (13) (σ < 2σ_crit) never needs to prop up a singular value above it.
DEFAULT_RATIO_MIN = 5e-3


class ConditioningGuard(Constraint):
    """Constraint keeping ``σ_min/σ_max ≥ ratio_min`` (module doc): one inequality row.

    Args:
        arm: the arm.
        frame: task frame (default ``arm.end_frame``).
        ratio_min: the bound r_min on σ_min/σ_max (dimensionless, J in mixed m/rad units).
        zone: the row is evaluated while ``r < zone · ratio_min``.
        rate: γ of the barrier [1/s].
        max_escape_speed: cap [rad/s] on the speed along ∇r/‖∇r‖ the row demands below
            r_min (at an exact singularity ‖∇r‖ can be tiny and γ(r_min − r)/‖∇r‖ huge).
        braking: κ of the braking bound (module doc), ``None`` for the first-order barrier alone.

    The control period comes from the step (``state.dt``): γ is capped at 1/(2 dt) there.
    """

    name = "conditioning_guard"
    trusted = True  # rows built here, well formed by construction

    def __init__(self, arm: Arm, frame: str | None = None, ratio_min: float = DEFAULT_RATIO_MIN,
                 zone: float = 3.0, rate: float = 5.0, max_escape_speed: float = 0.1,
                 braking: float | None = 0.5) -> None:
        if not (np.isfinite(ratio_min) and 0 < ratio_min < 1):
            raise InputError(f"ratio_min must be in (0, 1), got {ratio_min!r}")
        if not (np.isfinite(zone) and zone > 1):
            raise InputError(f"zone must be a factor > 1, got {zone!r}")
        if not (np.isfinite(rate) and rate > 0):
            raise InputError(f"rate must be a positive rate [1/s], got {rate!r}")
        if braking is not None and not (isinstance(braking, (int, float)) and 0.0 < float(braking) <= 1.0):
            raise InputError(f"braking must be a fraction in (0, 1] (or None), got {braking!r}")
        self.arm = arm
        self.frame = frame or arm.end_frame
        self._fid = arm.frame_id(self.frame)  # unknown frame: a clear error now, not mid-run
        self.ratio_min = float(ratio_min)
        self.zone = float(zone)
        self.rate = float(rate)
        self.braking = None if braking is None else float(braking)
        acc = np.asarray(arm.acceleration_limit, dtype=float)
        self._inv_acc = np.where(np.isfinite(acc) & (acc > 0), 1.0 / np.where(acc > 0, acc, 1.0), 0.0)
        if not (np.isfinite(max_escape_speed) and max_escape_speed > 0):
            raise InputError(f"max_escape_speed must be a positive speed [rad/s], got {max_escape_speed!r}")
        self.max_escape_speed = float(max_escape_speed)
        self._labels = ("guard:sigma_ratio",)
        try:
            self._chain: np.ndarray | None = ChainKernel.from_model(arm.model, self._fid).chain
        except ModelError:  # not a serial chain of 1-DOF joints
            self._chain = None

    def ratio_gradient(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """``(r, ∇r)`` at ``q`` (module doc): one compiled call for a serial chain
        (:func:`pnskit.kernel.sigma_ratio_gradient_into`), Pinocchio's kinematic Hessian otherwise."""
        if self._chain is not None:
            grad = np.empty(self.arm.nq)
            r = sigma_ratio_gradient_into(np.ascontiguousarray(q, dtype=float), self._chain, grad)
            return float(r), grad
        J, dJ = jacobian_derivatives(self.arm, q, self.frame)
        U, s, Vt = np.linalg.svd(J)
        p = min(J.shape) - 1
        g_min = np.einsum("i,kij,j->k", U[:, p], dJ, Vt[p])
        g_max = np.einsum("i,kij,j->k", U[:, 0], dJ, Vt[0])
        smax = float(s[0])
        r = float(s[p]) / smax
        return r, (g_min * smax - float(s[p]) * g_max) / (smax * smax)

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray, dt: float | None = None) -> Rows | list[Rows] | None:
        """The row of the module doc while ``r < zone · r_min``, else ``None`` (``dt`` [s]: the
        control period; ``None``: the continuous bounds)."""
        s = np.linalg.svd(self.arm.jacobian(q, self.frame), compute_uv=False)
        return self._rows(q, s, dt)

    def evaluate(self, state: ArmState, qdot_unconstrained: np.ndarray) -> Rows | list[Rows] | None:
        """:meth:`rows` at the step's state: σ(J) is the solver's own SVD when the frames agree
        (the common case), so the guard costs nothing away from its zone."""
        if state.frame_id == self._fid:
            return self._rows(state.q, state.singular_values, state.dt)
        return self.rows(state.q, qdot_unconstrained, state.dt)

    def bound(self, r: float, grad: np.ndarray, dt: float | None, norm: float | None = None) -> float:
        """The bound on ĝ·q̇ [rad/s] at ratio r with gradient ∇r (module doc): the safety row's above
        r_min, the soft escape row's below it (``norm``: ‖∇r‖ if known)."""
        if norm is None:
            norm = fast_norm(grad)
        room = (r - self.ratio_min) / norm
        rate = self.rate if dt is None else min(self.rate, 0.5 / dt)
        if room <= 0.0:
            return min(-rate * room, self.max_escape_speed)
        allowed = rate * room
        if self.braking is not None:
            m = float(np.max(np.abs(grad / norm) * self._inv_acc))
            if m > 0.0:
                allowed = min(allowed, braking_speed(room, self.braking / m, dt))
        return -allowed

    def _rows(self, q: np.ndarray, s: np.ndarray, dt: float | None) -> Rows | list[Rows] | None:
        if s[-1] >= self.zone * self.ratio_min * s[0]:
            return None
        r, grad = self.ratio_gradient(q)
        norm = fast_norm(grad)
        if not math.isfinite(norm) or norm < 1e-12:
            return None
        A = (grad / norm).reshape(1, -1)
        b = np.array([self.bound(r, grad, dt, norm)])
        up = np.full(1, math.inf)
        if r >= self.ratio_min:
            return Rows(A, b, up, self._labels, SAFETY)
        return Rows(A, b, up, ("guard:escape",), SOFT)

    def __repr__(self) -> str:
        return (f"ConditioningGuard(ratio_min={self.ratio_min}, zone={self.zone}, rate={self.rate}, "
                f"braking={self.braking})")
