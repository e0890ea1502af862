"""Collision avoidance as inequality rows of PNS (beyond the paper; mink's ``CollisionAvoidanceLimit``).

For every checked pair of a :class:`~pnskit.collision.CollisionModel` (self-collision and
obstacles) closer than the detection distance ``d_detect``, one row keeps the distance from
falling below ``d_min`` — a velocity damper (Faverjon & Tournassoud 1987), the discrete-time
barrier the conditioning guard uses:

    ∇d(q) · q̇ ≥ −γ (d − d_min),        γ = min(rate, 1/(2 dt)),

so d decays at most exponentially toward d_min and does not cross it to first order. From
below d_min (a start in contact with the margin) the row demands separation at
γ (d_min − d), capped at ``max_escape_speed`` along the row's unit normal. ``∇d`` is the
distance gradient through the witness points and the joint Jacobians
(:meth:`~pnskit.collision.CollisionModel.distance_gradients`; tested against central
differences). Rows are returned normalised (``A = ∇d/‖∇d‖``) as safety rows
(:class:`~pnskit.pns.constraint.Rows`): inequalities of the step QP, met before the task, which is
time-scaled if it must give way. The control period comes from the step (``state.dt``).
"""

from __future__ import annotations

import math

import numpy as np

from ..collision import CollisionModel
from ..errors import InputError
from ..pns.constraint import SAFETY, Constraint, Rows
from ..state import ArmState

__all__ = ["CollisionAvoidance", "DEFAULT_D_MIN", "DEFAULT_D_DETECT"]

#: [m] Distance the rows keep between every checked pair (on top of the bodies' own margin).
DEFAULT_D_MIN = 0.005
#: [m] Pairs closer than this get a row.
DEFAULT_D_DETECT = 0.08


class CollisionAvoidance(Constraint):
    """Constraint keeping every checked pair of ``collision`` at d ≥ ``d_min`` (module doc).

    Args:
        collision: the :class:`~pnskit.collision.CollisionModel` (its arm must be the solver's).
        d_min, d_detect: [m] the kept distance and the detection distance, 0 ≤ d_min < d_detect.
        rate: γ [1/s], capped at 1/(2 dt) by the step's control period.
        max_escape_speed: [m/s] cap on the separation speed demanded below d_min.
    """

    name = "collision"
    trusted = True  # rows built here, well formed by construction

    def __init__(self, collision: CollisionModel, d_min: float = DEFAULT_D_MIN, d_detect: float = DEFAULT_D_DETECT,
                 rate: float = 10.0, max_escape_speed: float = 0.05) -> None:
        if not isinstance(collision, CollisionModel):
            raise InputError(f"collision must be a pnskit CollisionModel, got {type(collision).__name__}")
        if not (math.isfinite(d_min) and math.isfinite(d_detect) and 0 <= d_min < d_detect):
            raise InputError(f"need 0 ≤ d_min < d_detect [m]; got d_min={d_min!r}, d_detect={d_detect!r}")
        if not (math.isfinite(rate) and rate > 0):
            raise InputError(f"rate must be a positive rate [1/s], got {rate!r}")
        if not (math.isfinite(max_escape_speed) and max_escape_speed > 0):
            raise InputError(f"max_escape_speed must be a positive speed [m/s], got {max_escape_speed!r}")
        self.collision = collision
        self.d_min = float(d_min)
        self.d_detect = float(d_detect)
        self.rate = float(rate)
        self.max_escape_speed = float(max_escape_speed)

    def evaluate(self, state: ArmState, qdot_unconstrained: np.ndarray) -> Rows | None:
        """:meth:`rows` at the step's state and period."""
        return self.rows(state.q, qdot_unconstrained, state.dt)

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray, dt: float | None = None) -> Rows | None:
        """``∇d · q̇ ≥ −γ (d − d_min)`` for the pairs with d < d_detect, normalised; ``None`` if there are
        none (``dt`` [s]: the control period, which caps γ at 1/(2 dt))."""
        idx, d, G = self.collision.distance_gradients(q, below=self.d_detect)
        if not len(idx):
            return None
        norm = np.linalg.norm(G, axis=1)
        keep = norm > 1e-9  # a pair whose distance no joint changes (to first order) cannot be steered
        if not keep.any():
            return None
        idx, d, G, norm = idx[keep], d[keep], G[keep], norm[keep]
        rate = self.rate if dt is None else min(self.rate, 0.5 / dt)
        b = np.minimum(-rate * (d - self.d_min), self.max_escape_speed) / norm
        labels = tuple(f"collision:{self.collision.pairs[k][0]}|{self.collision.pairs[k][1]}" for k in idx)
        return Rows.at_least(G / norm[:, None], b, labels, SAFETY)

    def __repr__(self) -> str:
        return (f"CollisionAvoidance({len(self.collision)} pairs, d_min={self.d_min}, d_detect={self.d_detect}, "
                f"rate={self.rate})")
