"""Joint-limit handling by equality constraints (paper, section 4, eq. 8, Figs. 12–13).

Each joint range ``[lower, upper]`` is padded by a safety zone of width ``w``:
the zone starts at ``q_l = lower + w`` and ``q_h = upper − w``. A joint needs a
constraint when condition (8) holds for its *unconstrained* velocity,

    (q̇_i < 0 ∧ q_i < q_l)  ∨  (q̇_i > 0 ∧ q_i > q_h),

i.e. it is inside a zone and moving towards the limit. Its velocity is then
scaled down by the quadratic ``s_i(q_i)`` of Fig. 12 and ensured by one
equality row of eq. (7), ``q̇_i = s_i(q_i) · q̇_i,unc``.

The scaling. With ``x = (q_i − lower)/w`` (lower zone) or ``x = (upper − q_i)/w``
(upper zone), clipped to [0, 1],

    s(x) = x (2 − x) = 1 − (1 − x)²,

so ``s = 1`` with zero slope at the zone start (``x = 1``: the row equals the
unconstrained solution there and ``ds/dt = 0``, so q̇ and q̈ are continuous
when the row switches on — the paper's "continuous joint acceleration") and
``s = 0`` at the limit (``x = 0``) with slope ``2/w``. Near the limit
``q̇_i ≈ 2 x q̇_i,unc``: the distance to the limit decays exponentially, the
joint never reaches the limit and comes to rest (Fig. 13). Beyond the limit
(``x < 0``, possible only if the start is outside) ``s = 0``: no further motion
outwards. The paper's figure shows only "a quadratic"; this is the one of the
two natural quadratics that gives the continuous acceleration the paper claims
(``s = x²`` would jump q̈ at the zone entry).

Urgency (for the ``m − n`` row budget): the depth into the zone, ``1 − x``.
The rows are level ``"hard"`` (:class:`~.constraint.Rows`): in the paper's step, when
more joints need a row than there are redundant DOF, the solver still enforces the
dropped ones by overriding their velocity, giving up task accuracy (reported); in a
control step each row is a bound on its joint (``q̇_i ≤ s_i q̇_i,unc`` toward the upper
limit, ``≥`` toward the lower), a tightening of the envelope box.

Discrete time (beyond the paper). Condition (8) and the scaling are stated in
continuous time. A controller integrating ``q ← q + q̇ dt`` can still step over
the limit when ``|q̇_unc|`` is large (near a singularity, ``‖q̇‖`` may reach
``‖ẋ‖/σ_crit``). In a step that knows its period (``state.dt``, set by the solver),
(8) is also tested on the predicted position ``q + dt q̇_unc`` (a joint about to
enter the zone in this step gets its row now), and the row's velocity is capped at
half the remaining distance per step, ``|q̇_i| ≤ ½ (distance to the limit)/dt``.
Below that speed (about ``w/(4 dt)``, 25 rad/s for w = 0.1 rad at 1 kHz) the cap is
inactive and the rows are exactly the paper's.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..arm import Arm
from ..errors import InputError
from ..state import ArmState
from .constraint import HARD, Constraint, Rows

__all__ = ["JointLimits", "quadratic_scaling"]


def quadratic_scaling(x) -> np.ndarray:
    """Fig. 12 scaling ``s(x) = x(2 − x)`` on ``x`` = normalised distance to the limit, clipped to [0, 1]."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    return x * (2.0 - x)


class JointLimits(Constraint):
    """Constraint (protocol :class:`~pnskit.pns.constraint.Constraint`) for the safety zones of eq. (8).

    Args:
        arm: the arm (limits from ``arm.lower``, ``arm.upper``).
        zone: safety-zone width ``w`` [rad, or m for prismatic joints], a
            scalar or one value per joint; clipped to half the range.
        joints: names of the guarded joints (default: all).
        lower, upper: override the limits (e.g. *virtual* limits that keep a
            singularity-free region, paper section 4).

    The control period comes from the step (``state.dt``, module doc).

    The rows are labelled ``"limit:<joint>:lower"`` / ``"limit:<joint>:upper"``.
    """

    name = "joint_limits"
    #: A physical limit: its rows hold even over the row budget (the task gives way).
    hard = True
    #: Ask the solver to re-test (8) on the constrained q̇ (rows of other joints can
    #: push this joint into its zone).
    recheck = True
    trusted = True  # rows built here, well formed by construction

    def __init__(
        self,
        arm: Arm,
        zone: float | Sequence[float] = 0.1,
        joints: Sequence[str] | None = None,
        lower: Sequence[float] | np.ndarray | None = None,
        upper: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        nq = arm.nq
        lo = np.array(arm.lower if lower is None else lower, dtype=float)
        hi = np.array(arm.upper if upper is None else upper, dtype=float)
        if lo.shape != (nq,) or hi.shape != (nq,):
            raise InputError(f"lower/upper must have shape ({nq},)")
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise InputError("joint limits must be finite")
        if np.any(hi <= lo):
            bad = [arm.joint_names[i] for i in np.flatnonzero(hi <= lo)]
            raise InputError(f"upper limit must exceed lower limit for joints {bad}")
        w = np.broadcast_to(np.asarray(zone, dtype=float), (nq,)).copy()
        if not np.isfinite(w).all() or np.any(w <= 0):
            raise InputError(f"zone must be positive and finite, got {zone!r}")
        w = np.minimum(w, 0.5 * (hi - lo))
        names = arm.joint_names if joints is None else tuple(joints)
        idx = np.array([arm.joint_index(j) for j in names], dtype=int)
        self.joint_names = tuple(arm.joint_names[i] for i in idx)
        self.indices = idx
        self.lower, self.upper, self.zone = lo[idx], hi[idx], w[idx]
        #: Zone starts q_l, q_h of eq. (8).
        self.zone_lower = self.lower + self.zone
        self.zone_upper = self.upper - self.zone
        self._nq = nq
        self._labels_lo = tuple(f"limit:{j}:lower" for j in self.joint_names)
        self._labels_hi = tuple(f"limit:{j}:upper" for j in self.joint_names)
        self._table = tuple(
            zip(
                idx.tolist(),
                self.zone_lower.tolist(),
                self.zone_upper.tolist(),
                self.lower.tolist(),
                self.upper.tolist(),
                self.zone.tolist(),
                strict=True,
            )
        )

    def scaling(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(s_lower, s_upper)``: Fig. 12's scaling for each guarded joint towards each limit."""
        qi = np.asarray(q, dtype=float)[self.indices]
        with np.errstate(over="ignore"):  # far outside the range: ±inf, clipped to 0 or 1
            return (
                quadratic_scaling((qi - self.lower) / self.zone),
                quadratic_scaling((self.upper - qi) / self.zone),
            )

    def condition(self, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Condition (8) per guarded joint, split as ``(towards_lower, towards_upper)``."""
        qi = q[self.indices]
        vi = qdot[self.indices]
        return (vi < 0) & (qi < self.zone_lower), (vi > 0) & (qi > self.zone_upper)

    def evaluate(self, state: ArmState, qdot_unconstrained: np.ndarray) -> Rows | None:
        """:meth:`rows` at the step's state and period."""
        return self.rows(state.q, qdot_unconstrained, state.dt)

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray, dt: float | None = None) -> Rows | None:
        """Rows ``q̇_i = s_i(q_i) q̇_i,unc`` for the joints where (8) holds, else ``None``: as the paper's
        equalities (with urgency) and, in a control step, the bound on the safe side.

        Evaluated in plain Python over the few joints (cheaper than numpy on 8
        entries; this runs every step). ``dt`` [s]: the control period (module doc).
        """
        ql = q.tolist()
        vl = qdot_unconstrained.tolist()
        hits = []
        for k, (i, zl, zh, lo, hi, w) in enumerate(self._table):
            qi, vi = ql[i], vl[i]
            qn = qi if dt is None else qi + dt * vi  # predicted position (discrete time)
            if vi < 0.0 and (qi < zl or qn < zl):
                dist = qi - lo
                lab = self._labels_lo[k]
                side = -1.0  # safe: q̇_i ≥ b (no faster toward the lower limit)
            elif vi > 0.0 and (qi > zh or qn > zh):
                dist = hi - qi
                lab = self._labels_hi[k]
                side = 1.0
            else:
                continue
            x = dist / w
            x = 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)  # beyond the limit: s = 0
            v = x * (2.0 - x) * vi
            if dt is not None:
                cap = 0.5 * max(dist, 0.0) / dt  # at most half the remaining distance per step
                v = max(-cap, min(cap, v))
            hits.append((i, v, 1.0 - x, lab, side))
        if not hits:
            return None
        k = len(hits)
        A = np.zeros((k, self._nq))
        lower = np.full(k, -np.inf)
        upper = np.full(k, np.inf)
        for r, (i, v, _, _, side) in enumerate(hits):
            A[r, i] = 1.0
            if side > 0:
                upper[r] = v  # toward the upper limit: no faster than s·q̇_unc
            else:
                lower[r] = v
        return Rows(A, lower, upper, tuple(h[3] for h in hits), HARD, np.array([h[2] for h in hits]))
