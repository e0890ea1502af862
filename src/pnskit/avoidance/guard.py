"""Conditioning guard: a lower bound on σ_min/σ_max as one braking-aware inequality row (beyond the paper).

A joint-space distance to the map (eq. 9) does not bound the conditioning of J: at
d = d_circ = 0.1 rad from the manifolds of the RTR⁶ arm, σ_min/σ_max goes down to about
10⁻³ = ε of eq. (12) (median 9·10⁻³; per manifold in ``benchmarks/bench_conditioning.py``), so
keeping d ≥ d_circ still allows joint speeds of ‖ẋ‖/σ_crit; and a map may miss parts of the
singular set (an arm's map from a finite search). The guard bounds the ratio itself,

    r(q) = σ_min(J(q)) / σ_max(J(q)) ≥ r_min,

on every arm, with or without a map. It is one inequality row on the unit gradient
ĝ = ∇r/‖∇r‖ (the speed along it in rad/s), with the first-order distance to the level set,
h = (r − r_min)/‖∇r‖ [rad]:

    ĝ · q̇ ≥ −min( γ h,  v_brake(h; a_g) ),    v_brake(h; a) = a (√(dt² + 2h/a) − dt),

* ``γ h`` — a discrete-time control barrier (γ = min(rate, 1/(2 dt))): r decays at most
  exponentially towards r_min;
* ``v_brake`` — the stopping bound of the envelope's position limits (:mod:`pnskit.pns.envelope`)
  along ĝ, with ``a_g = κ · min_i a_i/|ĝ_i|`` the share κ of the deceleration along ĝ that the
  joint acceleration limits allow: from an approach speed below it the arm can still stop before
  r_min at its acceleration limits, with the command held for dt (second order in the step; the
  first-order barrier alone asks for decelerations the envelope may refuse).

**Where the row is emitted.** The bound is an invariant only if it holds on *every* step: an arm
that meets it first where it already moves faster along −ĝ than the bound allows cannot brake in
time. So in a control step (the state carries the step's envelope box, ``state.box``) the row is
evaluated on every step and emitted wherever some command of the box could violate it,
``max_{box} (−ĝ·q̇) > −bound`` — whatever moves the arm there (measured on xArm7: the task's own
minimum-norm solution carried it 0.5–0.9 rad along −ĝ, at 1.3–1.6 rad/s, to the edge of the old
fixed zone r < 3 r_min, where the bound allowed 0.66–0.69 rad/s; the row was infeasible in the
acceleration box, the safety level relaxed, and σ_min/σ_max fell to 3–6·10⁻⁴). Where no command
of the box can violate the row it is left out, so it changes nothing there. The gradient then
comes from the step's own SVD of J (``state.singular_vectors``, :func:`pnskit.kernel.conditioning.guard_row_into`:
two O(m) passes, no kinematics). Without a box (a kinematic query, the paper's step) the row is
emitted in the zone r < zone·r_min.

**Below r_min** (a start there, or what a step's rounding and the curvature of r let slip) two
rows on ĝ: the *soft* escape (below the task: the null space leaves the map while the task
waits, E is not pushed off its path to do it), which asks r to rise at rate γ (r_min − r), with
the speed along ĝ capped (``max_escape_speed``, 0.1 rad/s); and, from floor·r_min up
(``floor``, 0.2: 10⁻³ by default), the *safety* row ĝ·q̇ ≥ 0 — no deeper, the bound the row above
r_min reaches at r = r_min — so that the task cannot take the arm further down while the soft
row waits (a ratchet, as the sphere's inside d_circ). Below floor·r_min (a start on the singular
set, where ĝ may not even be defined) the escape alone.

The row is a safety row of the step QP (:mod:`pnskit.pns.step_qp`): the task is time-scaled,
then left, before it is relaxed — the floor comes before the path. The gradient is analytic,

    ∂r/∂q_k = (u_minᵀ ∂_kJ v_min · σ_max − σ_min · u_maxᵀ ∂_kJ v_max) / σ_max²,

with ∂_kJ from the chain's geometric Jacobian derivative (:mod:`pnskit.kernel.jacobian_derivative`),
or Pinocchio's kinematic Hessian for a model that is not a serial chain
(:func:`.manipulability.jacobian_derivatives`; the tests compare both with central
differences). Where σ_min is a double singular value the gradient is not unique; the row uses the
pair the SVD returns and is re-evaluated every step. Where ‖∇r‖ vanishes (a stationary point of
r) no row is emitted.
"""

from __future__ import annotations

import math

import numpy as np

from ..arm import Arm
from ..errors import InputError, ModelError
from ..kernel import ChainKernel, sigma_ratio_gradient_into
from ..kernel.conditioning import (
    GUARD_ESCAPE,
    GUARD_NONE,
    GUARD_RATCHET_ESCAPE,
    GUARD_SAFETY,
    guard_bound,
    guard_kind,
    guard_row_into,
)
from ..kernel.jacobian_derivative import revolute_mask
from ..pns.constraint import SAFETY, SOFT, Constraint, Rows
from ..state import ArmState
from ..validation import fast_norm
from .manipulability import jacobian_derivatives

__all__ = ["ConditioningGuard", "DEFAULT_RATIO_MIN", "DEFAULT_RATIO_FLOOR"]

#: Default bound on σ_min/σ_max: 5ε of eq. (12) with ε = 1e-3, so the handling of
#: eq. (13) (σ < 2σ_crit) never needs to prop up a singular value above it.
DEFAULT_RATIO_MIN = 5e-3
#: Default ``floor``: the no-deeper safety row holds below r_min down to 0.2 r_min (10⁻³ by default).
DEFAULT_RATIO_FLOOR = 0.2

_EMPTY = np.zeros(0)
_UNBOUNDED = math.inf


class ConditioningGuard(Constraint):
    """Constraint keeping ``σ_min/σ_max ≥ ratio_min`` (module doc): one inequality row on ĝ.

    Args:
        arm: the arm.
        frame: task frame (default ``arm.end_frame``).
        ratio_min: the bound r_min on σ_min/σ_max (dimensionless, J in mixed m/rad units).
        zone: without an envelope box (a kinematic query, the paper's step) the row is evaluated
            while ``r < zone · ratio_min``; in a control step also beyond, wherever a command of the
            step's box could violate it (module doc).
        rate: γ of the barrier [1/s].
        max_escape_speed: cap [rad/s] on the speed along ∇r/‖∇r‖ the row demands below
            r_min (at an exact singularity ‖∇r‖ can be tiny and γ(r_min − r)/‖∇r‖ huge).
        braking: κ of the braking bound (module doc), ``None`` for the first-order barrier alone.
        floor: below r_min, the no-deeper safety row holds down to ``floor · ratio_min``
            (a fraction in [0, 1); the soft escape alone below it).

    The control period comes from the step (``state.dt``): γ is capped at 1/(2 dt) there.
    """

    name = "conditioning_guard"
    trusted = True  # rows built here, well formed by construction

    def __init__(self, arm: Arm, frame: str | None = None, ratio_min: float = DEFAULT_RATIO_MIN,
                 zone: float = 3.0, rate: float = 5.0, max_escape_speed: float = 0.1,
                 braking: float | None = 0.5, floor: float = DEFAULT_RATIO_FLOOR) -> None:
        if not (np.isfinite(ratio_min) and 0 < ratio_min < 1):
            raise InputError(f"ratio_min must be in (0, 1), got {ratio_min!r}")
        if not (np.isfinite(zone) and zone > 1):
            raise InputError(f"zone must be a factor > 1, got {zone!r}")
        if not (np.isfinite(rate) and rate > 0):
            raise InputError(f"rate must be a positive rate [1/s], got {rate!r}")
        if braking is not None and not (isinstance(braking, (int, float)) and 0.0 < float(braking) <= 1.0):
            raise InputError(f"braking must be a fraction in (0, 1] (or None), got {braking!r}")
        if not (isinstance(floor, (int, float)) and 0.0 <= float(floor) < 1.0):
            raise InputError(f"floor must be a fraction in [0, 1) of ratio_min, got {floor!r}")
        self.arm = arm
        self.frame = frame or arm.end_frame
        self._fid = arm.frame_id(self.frame)  # unknown frame: a clear error now, not mid-run
        self.ratio_min = float(ratio_min)
        self.zone = float(zone)
        self.rate = float(rate)
        self.braking = None if braking is None else float(braking)
        self.floor = float(floor)
        self._kappa = -1.0 if braking is None else float(braking)
        acc = np.asarray(arm.acceleration_limit, dtype=float)
        self._inv_acc = np.where(np.isfinite(acc) & (acc > 0), 1.0 / np.where(acc > 0, acc, 1.0), 0.0)
        if not (np.isfinite(max_escape_speed) and max_escape_speed > 0):
            raise InputError(f"max_escape_speed must be a positive speed [rad/s], got {max_escape_speed!r}")
        self.max_escape_speed = float(max_escape_speed)
        self._up = np.full(1, _UNBOUNDED)
        self._up.flags.writeable = False  # shared by the rows of every step: read-only
        try:
            self._chain: np.ndarray | None = ChainKernel.from_model(arm.model, self._fid).chain
        except ModelError:  # not a serial chain of 1-DOF joints
            self._chain = None
        self._revolute = None if self._chain is None else revolute_mask(self._chain, arm.nq)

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

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray, dt: float | None = None,
             box: tuple[np.ndarray, np.ndarray] | None = None) -> Rows | list[Rows] | None:
        """The rows of the module doc at ``q`` (``dt`` [s]: the control period, ``None``: the
        continuous bounds; ``box``: the step's envelope box ``(lower, upper)`` [rad/s], ``None``:
        the zone alone decides)."""
        s = np.linalg.svd(self.arm.jacobian(q, self.frame), compute_uv=False)
        return self._from_gradient(q, s, dt, box)

    def evaluate(self, state: ArmState, qdot_unconstrained: np.ndarray) -> Rows | list[Rows] | None:
        """The rows at the step's state and envelope box (``state.box``): σ(J) and its singular
        vectors are the solver's own SVD when the frames agree (the common case), so a step
        outside the zone pays two O(m) passes for the gradient and no kinematics."""
        if state.frame_id != self._fid:
            return self.rows(state.q, qdot_unconstrained, state.dt, state.box)
        s = state.singular_values
        box = state.box
        in_zone = bool(s[-1] < self.zone * self.ratio_min * s[0])
        if not in_zone and box is None:
            return None
        vectors = state.singular_vectors
        if vectors is None or self._revolute is None:
            return self._from_gradient(state.q, s, state.dt, box)
        lo, hi = (_EMPTY, _EMPTY) if box is None else box
        row = np.empty(self.arm.nq)
        out = np.empty(2)
        kind = guard_row_into(state.jacobian, vectors[0], s, vectors[1], self._revolute, lo, hi, box is not None,
                              in_zone, self.ratio_min, self.floor, self.rate, -1.0 if state.dt is None else state.dt,
                              self.max_escape_speed, self._kappa, self._inv_acc, row, out)
        return self._made(kind, row, float(out[0]))

    def bound(self, r: float, grad: np.ndarray, dt: float | None, norm: float | None = None) -> float:
        """The bound on ĝ·q̇ [rad/s] at ratio r with gradient ∇r (module doc): the safety row's above
        r_min, the soft escape row's below it (``norm``: ‖∇r‖ if known;
        :func:`pnskit.kernel.conditioning.guard_bound`)."""
        if norm is None:
            norm = fast_norm(grad)
        ghat = np.ascontiguousarray(grad, dtype=float) / norm
        return float(guard_bound(float(r), float(norm), ghat, self.ratio_min, self.rate,
                                 -1.0 if dt is None else float(dt), self.max_escape_speed, self._kappa,
                                 self._inv_acc))

    def _from_gradient(self, q: np.ndarray, s: np.ndarray, dt: float | None,
                       box: tuple[np.ndarray, np.ndarray] | None) -> Rows | list[Rows] | None:
        """The rows from :meth:`ratio_gradient` at q (no SVD of the step to share)."""
        in_zone = bool(s[-1] < self.zone * self.ratio_min * s[0])
        if not in_zone and box is None:
            return None
        r, grad = self.ratio_gradient(q)
        norm = fast_norm(grad)
        if not math.isfinite(norm) or norm < 1e-12:
            return None
        ghat = grad / norm
        b = self.bound(r, grad, dt, norm)
        lo, hi = (_EMPTY, _EMPTY) if box is None else box
        kind = guard_kind(r, b, ghat, lo, hi, box is not None, in_zone, self.ratio_min, self.floor)
        return self._made(kind, ghat, b)

    def _made(self, kind: int, ghat: np.ndarray, b: float) -> Rows | list[Rows] | None:
        """The :class:`~pnskit.pns.constraint.Rows` of a row kind
        (:func:`~pnskit.kernel.conditioning.guard_row_into`)."""
        if kind == GUARD_NONE:
            return None
        A = ghat.reshape(1, -1)
        if kind == GUARD_SAFETY:
            return Rows(A, np.array([b]), self._up, ("guard:sigma_ratio",), SAFETY)
        escape = Rows(A, np.array([b]), self._up, ("guard:escape",), SOFT)
        if kind == GUARD_ESCAPE:
            return escape
        assert kind == GUARD_RATCHET_ESCAPE
        return [Rows(A, np.zeros(1), self._up, ("guard:no_deeper",), SAFETY), escape]

    def __repr__(self) -> str:
        return (f"ConditioningGuard(ratio_min={self.ratio_min}, zone={self.zone}, rate={self.rate}, "
                f"braking={self.braking}, floor={self.floor})")
