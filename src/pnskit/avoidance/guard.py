"""Conditioning guard: a lower bound on σ_min/σ_max as one inequality row (beyond the paper).

A joint-space distance to the map (eq. 9) does not bound the conditioning of
J: at d = d_circ = 0.1 rad from the manifolds of the RTR⁶ arm, σ_min/σ_max
goes down to about 10⁻³ = ε of eq. (12) (median 9·10⁻³; measured per manifold in
``benchmarks/bench_conditioning.py``), so keeping d ≥ d_circ still allows joint
speeds of ‖ẋ‖/σ_crit. The guard bounds the ratio itself,

    r(q) = σ_min(J(q)) / σ_max(J(q)) ≥ r_min,

with a first-order barrier on its rate of change (a discrete-time control
barrier function): inside the zone r < r_zone it adds the inequality row

    ∇r(q) · q̇ ≥ −γ (r − r_min),        γ = min(rate, 1/(2 dt)),

so r decays at most exponentially towards r_min and never crosses it to first
order; from below r_min (a start on a manifold) the row *demands* r to rise at
rate γ (r_min − r), with the speed along ∇r/‖∇r‖ capped (``max_escape_speed``,
0.1 rad/s): an escape at a bounded rate. The gradient is analytic,

    ∂r/∂q_k = (u_minᵀ ∂_kJ v_min · σ_max − σ_min · u_maxᵀ ∂_kJ v_max) / σ_max²,

with ∂_kJ from Pinocchio's kinematic Hessian (:func:`.manipulability.jacobian_derivatives`;
the tests compare it with central differences). The row is an inequality: it
costs no row budget while it is slack, and the solver meets it in the
envelope stage, before the task (which is time-scaled if it must give way).

Where r_min is a double singular value (σ_min of multiplicity 2) the gradient of
σ_min is not unique; the row then uses the singular pair LAPACK returns and the
solver re-evaluates every step. Where ‖∇r‖ vanishes (r has a stationary point)
no row is emitted.
"""

from __future__ import annotations

import numpy as np

from ..arm import Arm
from ..errors import InputError
from ..pns.constraint import Constraint, ConstraintRows
from ..state import ArmState
from .manipulability import jacobian_derivatives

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
        dt: control period [s] (caps γ at 1/(2 dt) so one step cannot overshoot).
    """

    name = "conditioning_guard"

    def __init__(self, arm: Arm, frame: str | None = None, ratio_min: float = DEFAULT_RATIO_MIN,
                 zone: float = 3.0, rate: float = 5.0, dt: float | None = None,
                 max_escape_speed: float = 0.1) -> None:
        if not (np.isfinite(ratio_min) and 0 < ratio_min < 1):
            raise InputError(f"ratio_min must be in (0, 1), got {ratio_min!r}")
        if not (np.isfinite(zone) and zone > 1):
            raise InputError(f"zone must be a factor > 1, got {zone!r}")
        if not (np.isfinite(rate) and rate > 0):
            raise InputError(f"rate must be a positive rate [1/s], got {rate!r}")
        if dt is not None and not (np.isfinite(dt) and dt > 0):
            raise InputError(f"dt must be a positive number of seconds, got {dt!r}")
        self.arm = arm
        self.frame = frame or arm.end_frame
        self._fid = arm.frame_id(self.frame)  # unknown frame: a clear error now, not mid-run
        self.ratio_min = float(ratio_min)
        self.zone = float(zone)
        self.rate = float(rate) if dt is None else min(float(rate), 0.5 / float(dt))
        if not (np.isfinite(max_escape_speed) and max_escape_speed > 0):
            raise InputError(f"max_escape_speed must be a positive speed [rad/s], got {max_escape_speed!r}")
        self.max_escape_speed = float(max_escape_speed)
        self._labels = ("guard:sigma_ratio",)

    def ratio_gradient(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """``(r, ∇r)`` at ``q`` (module doc)."""
        J, dJ = jacobian_derivatives(self.arm, q, self.frame)
        U, s, Vt = np.linalg.svd(J)
        p = min(J.shape) - 1
        g_min = np.einsum("i,kij,j->k", U[:, p], dJ, Vt[p])
        g_max = np.einsum("i,kij,j->k", U[:, 0], dJ, Vt[0])
        smax = float(s[0])
        r = float(s[p]) / smax
        return r, (g_min * smax - float(s[p]) * g_max) / (smax * smax)

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray) -> ConstraintRows | None:
        """``∇r · q̇ ≥ −γ (r − r_min)`` while ``r < zone · r_min``, else ``None``."""
        s = np.linalg.svd(self.arm.jacobian(q, self.frame), compute_uv=False)
        return self._rows(q, s)

    def evaluate(self, state: ArmState, qdot_unconstrained: np.ndarray) -> ConstraintRows | None:
        """:meth:`rows` at the step's state: σ(J) is the solver's own SVD when the frames agree
        (the common case), so the guard costs nothing away from its zone."""
        if state.frame_id == self._fid:
            return self._rows(state.q, state.singular_values)
        return self.rows(state.q, qdot_unconstrained)

    def _rows(self, q: np.ndarray, s: np.ndarray) -> ConstraintRows | None:
        if s[-1] >= self.zone * self.ratio_min * s[0]:
            return None
        r, grad = self.ratio_gradient(q)
        norm = float(np.linalg.norm(grad))
        if not np.isfinite(norm) or norm < 1e-12:
            return None
        depth = 1.0 - (r - self.ratio_min) / ((self.zone - 1.0) * self.ratio_min)
        return ConstraintRows(
            A=(grad / norm)[None, :],
            b=np.array([min(-self.rate * (r - self.ratio_min) / norm, self.max_escape_speed)]),
            urgency=np.array([depth]),
            labels=self._labels,
            inequality=True,
        )

    def __repr__(self) -> str:
        return f"ConditioningGuard(ratio_min={self.ratio_min}, zone={self.zone}, rate={self.rate})"
