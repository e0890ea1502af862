"""A preview of the path speed for references that give only poses and twists of E.

A :class:`~.reference.JointPath` knows its joint path and tabulates its own time-optimal scaling
(:meth:`~.reference.JointPath.preview_scale`). A task-space reference (a line, a circle, an opaque
reference exposing only ``target``/``twist``) knows none: the controller meets a stretch it cannot
follow at full speed only when it is there, and then relaxes the task (E leaves the path) instead
of having slowed down before. This module previews the Cartesian path ahead instead.

From the measured q and the reference time τ, the joint motion that follows the reference at full
path speed is predicted over a horizon H by the closed-loop resolved-rate rule at sample spacing h,

    q_{j+1} = q_j + h · J⁺_λ(q_j) ẋ_cmd(τ_j, q_j),   τ_j = τ + j h,

with ``ẋ_cmd`` the reference's own command (feed-forward + its gain × pose error, so the
prediction stays on the path) and ``J⁺_λ`` the damped pseudo-inverse (λ = ``damping`` · σ_max,
finite near a singularity). At path speed s the joint velocity is ``s q̇_j`` and (at constant s)
its acceleration ``s² q̈_j``, ``q̈_j ≈ (q̇_{j+1} − q̇_j)/h``: the limits allow

    s ≤ s_b,j = min( min_i v_i / |q̇_j,i| , √((1 − κ) min_i a_i / |q̈_j,i|) ),

and slowing the path at ṡ = −a_s, ``a_s = κ min_j min_i a_i / |q̇_j,i|`` (the share κ of the
acceleration limits), takes the reference distance ``(s² − s'²)/(2 a_s)``. So the speed now is
bounded by ``s ≤ min_j √(s_b,j² + 2 a_s (τ_j − τ))`` — the same rule as the joint path's preview,
on the predicted joints. The task is then *slowed* (the step's ``scale_max``), not relaxed: the
path is kept, the timing delayed.

The prediction costs ``H/h`` kinematics and small SVDs; it is refreshed every ``every`` ticks and
the bound evaluated at the current τ in between (a few µs). Where the bound is ≥ 1 the step gets
``scale_max = 1`` exactly, as without the preview.

The preview is opt-in (``Planner(..., preview=PreviewOptions())``): refreshed every 10 ticks its
bound moves in steps, and where it engages on task-space references the joint accelerations are
less smooth (Fig. 13's joint-limit line reaches |q̈| 7.2 rad/s² with it against < 2 without);
the JointPath preview, tabulated once, is unaffected.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..arm import Arm, enforced_limit
from ..errors import InputError, ModelError
from ..kernel import ChainKernel, small_svd
from .reference import Reference

__all__ = ["CartesianPreview", "PreviewOptions"]


@dataclass(frozen=True)
class PreviewOptions:
    """Options of the Cartesian preview (module doc).

    Attributes:
        horizon: H, reference seconds looked ahead.
        spacing: h, reference seconds between predicted samples.
        every: ticks between refreshes of the prediction.
        braking: κ, the share of the acceleration limits granted to slowing the path down.
        damping: λ/σ_max of the predicting pseudo-inverse.
    """

    horizon: float = 0.4
    spacing: float = 0.01
    every: int = 10
    braking: float = 0.5
    damping: float = 5e-3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.horizon) and self.horizon > 0.0):
            raise InputError(f"horizon must be a positive number of seconds, got {self.horizon!r}")
        if not (math.isfinite(self.spacing) and 0.0 < self.spacing <= self.horizon):
            raise InputError(f"spacing must be in (0, horizon], got {self.spacing!r}")
        if int(self.every) != self.every or self.every < 1:
            raise InputError(f"every must be a positive integer, got {self.every!r}")
        if not 0.0 < self.braking < 1.0:
            raise InputError(f"braking must be in (0, 1), got {self.braking!r}")
        if not (math.isfinite(self.damping) and self.damping > 0.0):
            raise InputError(f"damping must be positive, got {self.damping!r}")


class CartesianPreview:
    """The path-speed bound of a task-space reference ahead of τ (module doc), for one run."""

    def __init__(self, arm: Arm, reference: Reference, fid: int, options: PreviewOptions | None = None) -> None:
        self.arm = arm
        self.reference = reference
        self.options = options or PreviewOptions()
        try:
            ck = ChainKernel.from_model(arm.model, fid)
            self._kinematics: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]] = ck.kinematics
        except ModelError:
            def pinocchio(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
                J = arm.frame_jacobian(q, fid)
                M = arm.data.oMf[fid]
                return J, M.translation.copy(), M.rotation.copy()

            self._kinematics = pinocchio
        self._tau = np.zeros(0)  # the predicted samples' τ_j, s_b,j² and a_s
        self._sb2 = np.zeros(0)
        self._a_s = math.inf
        self._ticks = 0

    def scale(self, tau: float, q: np.ndarray) -> float:
        """The bound on the path speed at τ from the measured ``q``, in [0, 1]; the prediction is
        refreshed every ``options.every`` calls."""
        if self._ticks % self.options.every == 0:
            self._predict(tau, q)
        self._ticks += 1
        ahead = self._tau >= tau
        if not ahead.any():
            return 1.0
        dtau = self._tau[ahead] - tau
        b2 = self._sb2[ahead] + np.where(dtau > 0.0, 2.0 * self._a_s * dtau, 0.0)  # a_s may be ∞
        return min(1.0, math.sqrt(float(b2.min())))

    def _predict(self, tau0: float, q0: np.ndarray) -> None:
        """Predict the joint motion at full path speed over the horizon (module doc)."""
        o, arm, ref = self.options, self.arm, self.reference
        h = o.spacing
        n = max(2, int(math.ceil(min(o.horizon, ref.duration - tau0) / h)) + 1)
        taus = tau0 + h * np.arange(n)
        qd = np.zeros((n, arm.nq))
        q = np.array(q0, dtype=float)
        for j in range(n):
            J, p, R = self._kinematics(q)
            xd, _ = ref.command_at(float(taus[j]), p, R)
            U, s, V = small_svd(J)
            lam = o.damping * float(s[0])
            qd[j] = V[:, : len(s)] @ ((U.T @ xd) * (s / (s * s + lam * lam)))
            q = np.clip(q + h * qd[j], arm.lower, arm.upper)
        v, a = enforced_limit(arm.velocity_limit), enforced_limit(arm.acceleration_limit)  # unstated: none
        speed = np.max(np.abs(qd) / v, axis=1)  # 1/s_v,j
        qdd = np.abs(np.diff(qd, axis=0)) / h
        accel = np.max(qdd / a, axis=1)  # 1/s_a,j², j < n − 1
        need2 = speed[:-1] ** 2
        need2 = np.maximum(need2, accel / (1.0 - o.braking))
        with np.errstate(divide="ignore"):
            self._sb2 = np.where(need2 > 0.0, 1.0 / np.where(need2 > 0.0, need2, 1.0), np.inf)
        self._tau = taus[:-1]
        top = float(np.max(np.abs(qd) / a))  # 1 / min_j,i a_i/|q̇_j,i|
        self._a_s = math.inf if top == 0.0 else o.braking / top
