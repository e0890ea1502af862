"""The physical envelope of a joint-velocity command: speed, acceleration and position limits.

Beyond the paper. Eq. (13) bounds ``‖q̇‖ ≤ 2‖ẋ‖/σ_crit``, a *mathematical* bound;
a real arm executes a set-point ``q̇`` held for one control period ``dt`` only if,
for every joint i,

    |q̇_i| ≤ v_i                                  (speed limit)
    |q̇_i − q̇_i,prev| ≤ a_i · dt                  (acceleration limit)
    lower_i ≤ q_i + q̇_i · dt ≤ upper_i           (position limit)

This module turns the three into one box ``lo ≤ q̇ ≤ hi`` per step
(:meth:`Envelope.box`). The position part is *viable*, not just one-step safe:
with an acceleration limit the box also keeps the braking distance,

    q_i + q̇_i dt + q̇_i² / (2 a_i) ≤ upper_i      ⇔
    q̇_i ≤ a_i (√(dt² + 2 (upper_i − q_i)/a_i) − dt),

(and symmetrically at the lower limit), so a joint can always stop in time.
This makes the box *invariant*: if the previous command lay in the previous
box and the arm integrated it (``q ← q + q̇_prev dt``), the new box contains
``max(q̇_prev − a dt, 0)`` (for ``q̇_prev ≥ 0``; the mirror otherwise), so it is never
empty. Proof sketch for the upper limit: with ``h = q̇_prev − a dt ≥ 0``,
``h dt + h²/(2a) = q̇_prev²/(2a) − a dt²/2 ≤ q̇_prev²/(2a)``, the braking distance
that the previous step kept free.

When the state is *not* consistent (a start outside the limits, a measured
velocity above the speed limit), the box would be empty. It is then repaired
by priority — position and speed first, acceleration gives way — and the box
reports ``consistent=False`` (never an exception mid-trajectory).

Limits that an arm does not state (non-finite or non-positive in its URDF)
leave that joint unbounded in that respect; ``Envelope.unbounded`` names them.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from ..arm import Arm
from ..errors import InputError
from ..kernel import envelope_box_into
from ..validation import as_vector

__all__ = ["Envelope", "EnvelopeBox"]


def _pair(position: object, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A ``(lower, upper)`` pair of position limits as two float arrays (InputError naming what it is not)."""
    if isinstance(position, (str, bytes)) or not isinstance(position, Collection) or len(position) != 2:
        size = f" of {len(position)}" if isinstance(position, Collection) else ""
        raise InputError(f"position limits must be True, False or a (lower, upper) pair of ({n},) arrays, "
                         f"got a {type(position).__name__}{size}")
    try:
        lo, hi = (np.array(x, dtype=float) for x in position)
    except (TypeError, ValueError) as exc:
        raise InputError(f"position limits must be two ({n},) arrays of numbers: {exc}") from None
    return lo, hi


@dataclass(frozen=True, slots=True)
class EnvelopeBox:
    """The admissible joint velocities of one step, ``lower ≤ q̇ ≤ upper`` [rad/s, m/s].

    Attributes:
        lower, upper: (nq,) bounds; ``lower ≤ upper`` always.
        consistent: False when the state was outside the envelope already and
            the box had to be repaired (acceleration gave way to speed/position).
    """

    lower: np.ndarray
    upper: np.ndarray
    consistent: bool = True

    def contains(self, qdot: np.ndarray, tol: float = 0.0) -> bool:
        """Whether ``lower − tol ≤ q̇ ≤ upper + tol`` for every joint."""
        return bool(np.all(qdot >= self.lower - tol) and np.all(qdot <= self.upper + tol))

    def clip(self, qdot: np.ndarray) -> np.ndarray:
        """``q̇`` clipped into the box (a new array)."""
        return np.minimum(np.maximum(qdot, self.lower), self.upper)


def _limit(value, default: np.ndarray, n: int, name: str, labels) -> np.ndarray | None:
    if value is False or value is None:
        return None
    arr = np.array(default, dtype=float) if value is True else as_vector(value, n, name, labels)
    if value is not True and np.any(arr <= 0):
        bad = [labels[i] for i in np.flatnonzero(arr <= 0)]
        raise InputError(f"{name} must be positive; not for {bad}")
    arr = np.where(np.isfinite(arr) & (arr > 0), arr, np.inf)
    return arr


class Envelope:
    """Speed, acceleration and position limits of an arm, as a box on q̇ per step.

    Args:
        arm: the arm (``arm.velocity_limit``, ``arm.acceleration_limit``,
            ``arm.lower``, ``arm.upper``).
        velocity: ``True`` (the arm's limits), ``False`` (none), or (nq,) limits [rad/s, m/s].
        acceleration: ``True``, ``False`` or (nq,) limits [rad/s², m/s²].
        position: ``True`` (the arm's range), ``False``, or a ``(lower, upper)`` pair.
    """

    def __init__(
        self,
        arm: Arm,
        velocity: bool | Sequence[float] = True,
        acceleration: bool | Sequence[float] = True,
        position: bool | tuple[Sequence[float], Sequence[float]] = True,
    ) -> None:
        n, labels = arm.nq, arm.joint_names
        self.nq = n
        self.joint_names = labels
        self.velocity = _limit(velocity, arm.velocity_limit, n, "velocity limits", labels)
        self.acceleration = _limit(acceleration, arm.acceleration_limit, n, "acceleration limits", labels)
        if position is False or position is None:
            self.lower = self.upper = None
        else:
            lo, hi = (arm.lower, arm.upper) if position is True else _pair(position, n)
            if lo.shape != (n,) or hi.shape != (n,) or np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
                raise InputError(f"position limits must be two ({n},) arrays without NaN")
            if np.any(hi < lo):
                bad = [labels[i] for i in np.flatnonzero(hi < lo)]
                raise InputError(f"upper position limit below the lower one for {bad}")
            self.lower, self.upper = lo, hi
        unbounded = []
        for what, arr in (("speed", self.velocity), ("acceleration", self.acceleration)):
            if arr is not None:
                unbounded += [f"{labels[i]} ({what})" for i in np.flatnonzero(~np.isfinite(arr))]
        #: Joints (and the limit) the arm does not state: unbounded in that respect.
        self.unbounded: tuple[str, ...] = tuple(unbounded)
        # Arguments of the compiled box (kernel.envelope_box_into): placeholders for absent limits.
        ones = np.ones(n)
        self._v = ones if self.velocity is None else np.ascontiguousarray(self.velocity)
        self._a = ones if self.acceleration is None else np.ascontiguousarray(self.acceleration)
        self._lower = -ones if self.lower is None else np.ascontiguousarray(self.lower)
        self._upper = ones if self.upper is None else np.ascontiguousarray(self.upper)
        self._no_prev = np.empty(0)

    @property
    def needs_time_step(self) -> bool:
        """Acceleration and position limits need the control period ``dt`` (and q̇_prev)."""
        return self.acceleration is not None or self.lower is not None

    @property
    def empty(self) -> bool:
        return self.velocity is None and self.acceleration is None and self.lower is None

    def box(self, q: np.ndarray, qdot_prev: np.ndarray | None = None, dt: float | None = None,
            scale: float = 1.0) -> EnvelopeBox:
        """The box ``lo ≤ q̇ ≤ hi`` at ``q`` after the command ``qdot_prev``, for a period ``dt``.

        Without ``dt`` only the speed limit applies. ``scale`` divides the bounds
        (the solver's huge-input path solves a problem scaled by ``1/scale``).
        """
        n = self.nq
        if dt is None:
            if self.velocity is None:
                lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
            else:
                lo, hi = -self.velocity, self.velocity.copy()
            consistent = True
        else:
            lo, hi = np.empty(n), np.empty(n)
            consistent = envelope_box_into(
                q, self._no_prev if qdot_prev is None else qdot_prev, float(dt),
                self._v, self._a, self._lower, self._upper,
                self.velocity is not None, self.acceleration is not None, self.lower is not None, lo, hi)
        if scale != 1.0:
            lo, hi = lo / scale, hi / scale
        return EnvelopeBox(lo, hi, consistent)

    def violation(self, q: np.ndarray, qdot: np.ndarray, qdot_prev: np.ndarray | None,
                  dt: float | None) -> dict[str, float]:
        """Largest excess of ``q̇`` over each limit, relative to the limit (0 when inside).

        Keys ``"speed"``, ``"acceleration"`` (both as a fraction of the limit) and
        ``"position"`` [rad | m beyond the range after ``q + q̇ dt``].
        """
        out = {"speed": 0.0, "acceleration": 0.0, "position": 0.0}
        if self.velocity is not None:
            out["speed"] = max(0.0, float(np.max(np.abs(qdot) / self.velocity - 1.0)))
        if dt is not None and self.acceleration is not None:
            p = np.zeros(self.nq) if qdot_prev is None else qdot_prev
            out["acceleration"] = max(0.0, float(np.max(np.abs(qdot - p) / (self.acceleration * dt) - 1.0)))
        if dt is not None and self.lower is not None and self.upper is not None:
            qn = q + qdot * dt
            out["position"] = max(0.0, float(np.max(qn - self.upper)), float(np.max(self.lower - qn)))
        return out

    def __repr__(self) -> str:
        parts = [name for name, v in (("speed", self.velocity), ("acceleration", self.acceleration),
                                      ("position", self.lower)) if v is not None]
        return f"Envelope({', '.join(parts) or 'none'})"
