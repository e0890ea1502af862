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

The prediction costs ``H/h`` kinematics and 6 × 6 Cholesky solves. On a chain of 1-DOF joints it is
compiled (:mod:`pnskit.kernel.cartesian_preview`) and spread over the ticks, ⌈n/``every``⌉ samples a tick
(:class:`CartesianPreview`); the reference's target and twist are sampled once per run on a grid of
spacing h and interpolated to each prediction's own times. Measured on the bundled arm (a StraightLine
at 1 kHz, 2026-12-25): the preview's share of a tick p50 / p99 9.6 / 29 µs, where the Python prediction
refreshed in full every 10 ticks cost 1.2 ms on every tenth tick (141 µs a tick on average). Where the
bound is ≥ 1 the step gets ``scale_max = 1`` exactly, as without the preview.

The preview is opt-in (``Planner(..., preview=PreviewOptions())``). It predicts the joints by the damped
pseudo-inverse, which knows neither the controller's null-space motion nor its joint-limit rows: a joint
driven into its limit is predicted to stop there at once (the prediction is clipped), so the path is slowed
for an acceleration the controller does not need. On Fig. 13's joint-limit line (E 0.3 m down in 4 s) the
run then takes 13.5 s instead of 4.0 s (task scale down to 0.14) and its peak |q̈| rises from 3.0 to
7.3 rad/s²; the JointPath preview, tabulated once, is unaffected.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..arm import Arm, enforced_limit
from ..errors import InputError, ModelError
from ..kernel import ChainKernel, small_svd
from ..kernel.cartesian_preview import bound_at, bound_table_into, rollout_into
from .reference import Reference, StraightLine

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
    """The path-speed bound of a task-space reference ahead of τ (module doc), for one run.

    On a serial chain of 1-DOF joints (:class:`~pnskit.kernel.ChainKernel`) and a reference whose command is
    the standard ``twist + gain × pose error`` (:meth:`.Reference.command_at`, also :class:`.StraightLine`'s),
    the prediction is compiled (:mod:`pnskit.kernel.cartesian_preview`) and spread over the ticks: a
    prediction of n = ⌈H/h⌉ + 1 samples starts at the measured τ and q, advances ⌈n/``every``⌉ samples
    a tick, and when it ends its bounds replace the previous ones. The reference's target and twist are
    sampled once per run on the grid g h (≤ its duration), when a prediction first needs them (a window of
    2(n + 1) grid rows is kept: τ only advances), and interpolated to the prediction's times
    (:func:`~pnskit.kernel.cartesian_preview.rollout_into`). The first tick predicts in full. Otherwise
    (another chain, another command) the prediction is Python's, refreshed every ``every`` ticks."""

    def __init__(self, arm: Arm, reference: Reference, fid: int, options: PreviewOptions | None = None) -> None:
        self.arm = arm
        self.reference = reference
        self.options = o = options or PreviewOptions()
        self._vlim = enforced_limit(arm.velocity_limit)  # unstated: none
        self._alim = enforced_limit(arm.acceleration_limit)
        self._chain: np.ndarray | None = None
        try:
            ck = ChainKernel.from_model(arm.model, fid)
            self._kinematics: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]] = ck.kinematics
            if type(reference).command_at in (Reference.command_at, StraightLine.command_at):
                self._chain = np.ascontiguousarray(ck.chain)
        except ModelError:
            def pinocchio(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
                J = arm.frame_jacobian(q, fid)
                M = arm.data.oMf[fid]
                return J, M.translation.copy(), M.rotation.copy()

            self._kinematics = pinocchio
        self._table: tuple[float, int, np.ndarray, float] = (0.0, 0, np.zeros(0), math.inf)  # (τ₀, n, s_b², a_s)
        self._ticks = 0
        if self._chain is not None:
            h = o.spacing
            self._n = max(2, int(math.ceil(o.horizon / h)) + 1)
            self._per_tick = int(math.ceil(self._n / o.every))
            self._grid = int(math.floor(reference.duration / h)) + 4  # grid times g h up to beyond the end
            # the reference's samples kept: a window of grid rows from _base (τ only advances), not the whole run
            size = min(self._grid, 2 * (self._n + 1))
            self._base = 0
            self._P = np.zeros((size, 3))
            self._R = np.zeros((size, 3, 3))
            self._X = np.zeros((size, 6))
            self._sampled = np.zeros(size, dtype=bool)
            self._q = np.empty(arm.nq)
            self._qd = np.empty((self._n, arm.nq))
            self._lower = np.ascontiguousarray(arm.lower, dtype=float)
            self._upper = np.ascontiguousarray(arm.upper, dtype=float)
            self._g0 = 0  # the running prediction: its first grid index, length and samples done
            self._len = 0
            self._done = 0
            self._alpha = self._tau0 = 0.0  # its start τ₀ = (g0 + α) h

    def scale(self, tau: float, q: np.ndarray) -> float:
        """The bound on the path speed at τ from the measured ``q``, in [0, 1] (class doc: compiled and spread
        over the ticks; otherwise refreshed every ``options.every`` calls)."""
        if self._chain is None:
            if self._ticks % self.options.every == 0:
                self._predict(tau, q)
        else:
            if self._done >= self._len:  # none running: start one here
                self._start(tau, q)
            self._advance(self._len if self._ticks == 0 else self._per_tick)
        self._ticks += 1
        t0, n, sb2, a_s = self._table
        return bound_at(tau, t0, self.options.spacing, n, sb2, a_s)

    def _start(self, tau: float, q: np.ndarray) -> None:
        h = self.options.spacing
        grid = self._grid
        g0 = min(max(int(math.floor(tau / h)), 0), grid - 3)
        self._alpha = min(max(tau / h - g0, 0.0), 1.0)  # τ = (g0 + α) h
        self._tau0 = (g0 + self._alpha) * h
        n = max(2, int(math.ceil(min(self.options.horizon, self.reference.duration - tau) / h)) + 1)  # to the end
        self._g0, self._len, self._done = g0, min(n, grid - 1 - g0), 0
        self._q[:] = q
        size = len(self._sampled)
        if g0 < self._base or g0 + self._len + 1 > self._base + size:  # slide the window to start at g0
            keep = max(self._base + size - g0, 0) if g0 >= self._base else 0  # what it still holds
            for a in (self._P, self._R, self._X, self._sampled):
                a[:keep] = a[size - keep:].copy()
            self._sampled[keep:] = False
            self._base = g0

    def _advance(self, count: int) -> None:
        """``count`` more samples of the running prediction (its reference samples first); its table when done."""
        o = self.options
        count = min(count, self._len - self._done)
        lo, hi = self._g0 + self._done, self._g0 + self._done + count + 1  # each sample between two grid rows
        if not self._sampled[lo - self._base:hi - self._base].all():
            self._sample(lo, hi)
        rollout_into(self._q, self._chain, self._P, self._R, self._X, self._g0 - self._base, self._alpha, self._done,
                     count, float(self.reference.gain), o.spacing, o.damping, self._lower, self._upper, self._qd)
        self._done += count
        if self._done == self._len:
            sb2 = np.full(self._len, math.inf)
            a_s = bound_table_into(self._qd, self._len, o.spacing, self._vlim, self._alim, o.braking, sb2)
            self._table = (self._tau0, self._len - 1, sb2, a_s)

    def _sample(self, lo: int, hi: int) -> None:
        """The reference's target and twist at the grid times g h, g ∈ [lo, hi), not sampled yet (clamped to
        its duration), into the window's rows g − base."""
        ref, h = self.reference, self.options.spacing
        for g in range(lo, hi):
            w = g - self._base
            if self._sampled[w]:
                continue
            t = min(g * h, ref.duration)
            p, R = ref.target(t)
            self._P[w] = p
            self._R[w] = R
            self._X[w] = ref.twist(t)
            if not (np.isfinite(self._P[w]).all() and np.isfinite(self._R[w]).all() and np.isfinite(self._X[w]).all()):
                raise InputError(f"the reference's target or twist at τ = {t:.4f} s is not finite (the Cartesian "
                                 "preview samples it ahead)")
            self._sampled[w] = True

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
        sb2 = np.full(n, math.inf)
        a_s = bound_table_into(qd, n, h, self._vlim, self._alim, o.braking, sb2)
        self._table = (tau0, n - 1, sb2, a_s)
