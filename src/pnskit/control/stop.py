"""The stop after a fault: a braking ramp from the last command, inside the envelope.

From the last command the plant accepted — the set-point ``q₀`` and the velocity ``v₀`` — the
ramp brakes on the path: every joint's velocity falls by the same fraction per tick,

    v_j = (1 − j/n) v₀,   q_j = q_{j−1} + v_j Δt,   j = 1 … n,

with ``n = ⌈max_i |v₀,i| / (a_i Δt)⌉`` ticks, so the joint that needs the longest brakes at its
acceleration limit ``a_i`` and the others proportionally less (the joint-space direction is kept:
E leaves along the tangent of its path and stops). Each step changes the velocity by
``|v₀,i|/n ≤ a_i Δt`` and never raises a speed, so the ramp keeps the speed and acceleration limits
whenever ``v₀`` kept the speed limits.

Speed limits: after a command over them (a baseline solver outside the envelope) the ramp starts from
``v₀`` scaled into the speed box, ``v₀ · min(1, min_i v_i/|v₀,i|)`` (the direction kept): a stop is
inside the speed limits from its first tick (that tick's change of velocity exceeds the acceleration
limit by what the last command exceeded the speed limit; a PseudoInverse run on the UR5 at 31× the
speed limit braked for 15.6 s at up to 14.9× before).

Position limits: a joint whose proportional ramp would end beyond its limit brakes alone at its own
limit ``a_i`` (``n_i = ⌈|v₀,i| / (a_i Δt)⌉`` ticks). Its distance, ``Δt v₀,i (n_i − 1)/2``, is below
the continuous braking distance ``v₀,i² / (2 a_i)`` that PNS's envelope keeps free ahead of every
set-point (:mod:`pnskit.pns.envelope`), so after an enveloped command this always fits. After a
command outside the envelope (a baseline solver) the set-points are clamped at the limit (or at
``q₀`` when it is already beyond it) — never commanded further out.
"""

from __future__ import annotations

import numpy as np

__all__ = ["braking_ramp"]

#: Relative slack on the tick count (a ratio |v₀|/(aΔt) that is a whole number up to rounding
#: gives that number, not one more).
_ROUND = 1e-12


def _ticks(v0: np.ndarray, acceleration_limit: np.ndarray, dt: float) -> np.ndarray:
    """Per joint, the ticks to brake from ``|v₀|`` at its acceleration limit (0 for a joint at rest)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(np.abs(v0) > 0, np.abs(v0) / (acceleration_limit * dt), 0.0)
    x = np.nan_to_num(x, nan=0.0, posinf=0.0)  # an infinite limit brakes in a tick
    return np.where(np.abs(v0) > 0, np.maximum(1, np.ceil(x * (1.0 - _ROUND))), 0).astype(np.int64)


def braking_ramp(q0, v0, dt: float, acceleration_limit, lower, upper,
                 velocity_limit=None) -> tuple[np.ndarray, np.ndarray]:
    """The set-points and velocities of the stop (module doc), one row per tick.

    Args:
        q0: (nq,) the last set-point accepted [rad | m]; v0: (nq,) its velocity [rad/s | m/s].
        dt: the control period [s].
        acceleration_limit: (nq,) a_i > 0 [rad/s² | m/s²] (``inf``: brakes in one tick).
        lower, upper: (nq,) the joint limits.
        velocity_limit: (nq,) v_i > 0 [rad/s | m/s] (``inf`` or ``None``: none): a ``v0`` over them is
            scaled into them first (module doc).

    Returns:
        ``(Q, V)``, each (n, nq): the set-point at the end of stop tick j and the velocity commanded
        for it; the last row is at rest. ``n = 0`` when ``v0`` is zero.
    """
    q0 = np.asarray(q0, dtype=float)
    v0 = np.asarray(v0, dtype=float)
    acc = np.asarray(acceleration_limit, dtype=float)
    if velocity_limit is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            over = np.abs(v0) / np.asarray(velocity_limit, dtype=float)
        worst = float(np.nanmax(over, initial=0.0))
        if worst > 1.0:  # only after a command outside the envelope
            v0 = v0 / worst
    nq = len(q0)
    own = _ticks(v0, acc, dt)
    n = int(own.max()) if nq else 0
    if n == 0:
        return np.zeros((0, nq)), np.zeros((0, nq))
    j = np.arange(1, n + 1, dtype=float)[:, None]
    frac = 1.0 - j / n  # (n, 1): the same fraction for every joint
    # each joint's end point under the proportional ramp: q0 + Δt v0 Σ(1 − j/n) = q0 + Δt v0 (n − 1)/2
    end = q0 + dt * v0 * (0.5 * (n - 1))
    lo = np.minimum(np.asarray(lower, dtype=float), q0)  # never commanded further out than q0
    hi = np.maximum(np.asarray(upper, dtype=float), q0)
    alone = (end < lo) | (end > hi)
    V = frac * v0
    if alone.any():
        own_frac = np.maximum(0.0, 1.0 - j / np.maximum(own, 1))  # (n, nq): each joint at its own limit
        V[:, alone] = own_frac[:, alone] * v0[alone]
    Q = np.empty((n, nq))
    q = q0.copy()
    for i in range(n):  # the planner's own integration, q ← q + Δt q̇, one tick at a time
        q = q + dt * V[i]
        Q[i] = q
    if ((Q < lo) | (Q > hi)).any():  # only after a command outside the envelope
        np.clip(Q, lo, hi, out=Q)
        V = np.diff(np.vstack([q0, Q]), axis=0) / dt
    return Q, V
