"""A faster way around: one via point moved into the joints that have time to spare.

The search and the shortening (:mod:`pnskit.plan.shorten`) minimise *length* in q, and the side on which the
path passes the map is the search's random choice. Where the detour runs through the joint that
sets the time — the one with the longest rest-to-rest time Tᵢ (:func:`~pnskit.plan.timing.rest_to_rest_bound`)
— the motion is slow although the path is short: on seeded pairs whose straight line crosses the
map, paths 1.3–2 × as long as the line took up to 1.9 × the rest-to-rest bound T₀ = maxᵢ Tᵢ, while a
single via point displaced only in the other joints brought most of them to ≈ 1.0 × T₀.

:func:`faster_detour` (after the shortening, before the spline and the timing):

1. the path's time T_path is estimated (:func:`~pnskit.plan.timing.estimate_duration`, the spline through its
   waypoints); if T_path ≤ (1 + :data:`GOOD`) T₀ the path stays;
2. the joints' *slack* σᵢ = 1 − Tᵢ/T₀ ∈ [0, 1] (0 for the joint that sets the time);
3. candidates w = q_a + λ (q_b − q_a) + ρ · (σ ⊙ u)/‖σ ⊙ u‖, u ~ N(0, I) and λ ~ U(0.1, 0.9) from
   ``seed``, at the radii ρ of :data:`RADII` [rad], :data:`PER_RADIUS` each (smallest first): w valid,
   and both segments q_a → w → q_b valid as the motion validator checks them
   (:func:`~pnskit.plan.shorten.segment_valid`; screened at :data:`SCREEN` × the step first);
4. of the first :data:`EVALUATIONS` valid candidates the one with the shortest estimated time
   replaces the path if it is faster by :data:`GAIN` (stop early once within (1 + GOOD) T₀).

The new path is a valid polyline like the old one; the spline through it is checked and refined
and timed exactly as before (:mod:`pnskit.plan.motion`). Deterministic for a seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .shorten import segment_valid
from .sphere_model import compiled_validity
from .timing import estimate_duration, rest_to_rest_times
from .validity import RATIO_MARGIN, ValidityChecker

__all__ = ["faster_detour", "Detour", "RADII", "PER_RADIUS", "EVALUATIONS", "GOOD", "GAIN", "SCREEN"]

#: Via-point displacements tried [rad], smallest first.
RADII = (0.1, 0.2, 0.4, 0.6, 0.8)
#: Random directions per radius.
PER_RADIUS = 12
#: Valid candidates whose time is estimated, at most.
EVALUATIONS = 4
#: A path within (1 + GOOD) × the rest-to-rest bound is left alone.
GOOD = 0.05
#: A candidate replaces the path only if its estimated time is below (1 − GAIN) × the path's.
GAIN = 0.02
#: Candidates' segments are screened at SCREEN × the motion resolution before the full check.
SCREEN = 8


@dataclass(frozen=True)
class Detour:
    """What :func:`faster_detour` did.

    Attributes:
        replaced: the path was replaced by q_a → via → q_b.
        bound: the rest-to-rest bound T₀ [s]; before, after: the estimated times of the path given and
            returned [s] (equal if not replaced).
        tried, valid: candidates generated and found valid.
    """

    replaced: bool
    bound: float
    before: float
    after: float
    tried: int = 0
    valid: int = 0

    def as_dict(self) -> dict:
        """The fields as JSON values (for ``Trajectory.info``)."""
        return {"replaced": self.replaced, "bound": self.bound, "before": self.before, "after": self.after,
                "tried": self.tried, "valid": self.valid}


def _chord(W: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))])


def _estimate(W: np.ndarray, v: np.ndarray, a: np.ndarray) -> float:
    keep = np.concatenate([[True], np.linalg.norm(np.diff(W, axis=0), axis=1) > 1e-12])
    P = W[keep]
    # ≥ 16 grid steps per knot interval: the estimate is coarse where the path turns within a few
    return estimate_duration(_chord(P), P, v, a, n=max(64, 16 * (len(P) - 1))) if len(P) >= 2 else 0.0


def faster_detour(W: np.ndarray, checker: ValidityChecker, resolution: float, velocity: np.ndarray,
                  acceleration: np.ndarray, *, seed: int = 0) -> tuple[np.ndarray, Detour]:
    """The valid polyline ``W`` (K, n), or a faster valid q_a → via → q_b (module doc), and what was done.

    Args:
        W: waypoints from q_a = W[0] to q_b = W[-1], each segment valid at ``resolution`` [rad].
        checker: the validity the segments are checked with (:func:`~pnskit.plan.shorten.segment_valid`).
        velocity, acceleration: (n,) joint limits (finite, > 0) [rad/s, rad/s²].
        seed: of the candidate directions.
    """
    W = np.asarray(W, dtype=float)
    v, a = np.asarray(velocity, dtype=float), np.asarray(acceleration, dtype=float)
    qa, qb = W[0], W[-1]
    times = rest_to_rest_times(qb - qa, v, a)  # raises InputError on limits that are not finite and > 0
    bound = float(times.max(initial=0.0))
    before = _estimate(W, v, a)
    if len(W) <= 2 or bound <= 0 or before <= (1.0 + GOOD) * bound:
        return W, Detour(False, bound, before, before)
    slack = 1.0 - times / bound
    rng = np.random.default_rng(seed)
    fast = compiled_validity(checker)
    best, best_t, tried, valid = None, before, 0, 0
    # every candidate drawn in the loop's order (the same stream as one at a time: a candidate's draws do not
    # depend on the verdicts before it), the probes of all of them checked in two compiled calls — the
    # verdicts of the one-by-one checks, ~100 Python calls fewer; the loop below stops where it stopped
    radius = np.repeat(np.asarray(RADII, dtype=float), PER_RADIUS)
    U = np.empty((len(radius), len(qa)))
    lam = np.empty(len(radius))
    for k in range(len(radius)):
        U[k] = slack * rng.normal(size=len(qa))
        lam[k] = rng.uniform(0.1, 0.9)
    norms = np.array([math.sqrt(float(u.dot(u))) for u in U])  # np.linalg.norm's arithmetic: the same bits
    keep = np.isfinite(norms) & (norms > 0)
    # the arm's own limits, not the checker's (they admit rounding): timing holds the arm's
    ws = np.clip(qa + lam[keep, None] * (qb - qa) + (radius[keep] / norms[keep])[:, None] * U[keep],
                 checker.arm.lower, checker.arm.upper)
    ok = _probes_valid(ws, qa, qb, checker, fast)
    for w, w_ok in zip(ws, ok, strict=True):
        tried += 1
        if not w_ok:
            continue
        # a screen at 8 × the step first (most failing candidates fail it at an eighth of the cost)
        if not all(segment_valid(checker, x, y, r) for r in (SCREEN * resolution, resolution)
                   for x, y in ((qa, w), (w, qb))):
            continue
        valid += 1
        C = np.array([qa, w, qb])
        t = _estimate(C, v, a)
        if t < best_t:
            best, best_t = C, t
        if valid >= EVALUATIONS or best_t <= (1.0 + GOOD) * bound:
            break
    if best is None or best_t > (1.0 - GAIN) * before:
        return W, Detour(False, bound, before, before, tried, valid)
    return best, Detour(True, bound, before, best_t, tried, valid)


#: Where a candidate via point w is probed before its segments are checked: w, then the middle, a quarter and
#: three quarters of q_a → w and of w → q_b (a few µs each; the ends q_a, q_b are valid against r_min itself,
#: not necessarily against the margin).
_PROBES = (0.5, 0.25, 0.75)


def _probes_valid(ws: np.ndarray, qa: np.ndarray, qb: np.ndarray, checker: ValidityChecker, fast) -> np.ndarray:
    """(M,) bool: each candidate ``ws[k]`` and its probes (:data:`_PROBES`) valid at ``RATIO_MARGIN`` · r_min
    — the candidates first, the probes of those that pass after, each set in one call on the compiled checks
    (``fast``; else :meth:`ValidityChecker.is_valid` one by one)."""
    def valid(X: np.ndarray) -> np.ndarray:
        if fast is not None:
            return fast.valid(X, floor=RATIO_MARGIN)
        return np.array([checker.is_valid(np.ascontiguousarray(x), floor=RATIO_MARGIN) for x in X], dtype=bool)

    ok = valid(ws) if len(ws) else np.zeros(0, dtype=bool)
    keep = np.flatnonzero(ok)
    if len(keep):
        W = ws[keep]
        probes = np.concatenate([x + f * (y - x) for f in _PROBES for x, y in ((qa, W), (W, qb))])
        ok[keep] = valid(probes).reshape(2 * len(_PROBES), len(keep)).all(axis=0)
    return ok
