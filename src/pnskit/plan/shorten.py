"""Shortening a found joint path toward the straight line (an elastic band between the search and the timing).

OMPL's search returns a valid polyline that its simplifier has reduced to few vertices, but those
vertices can lie far off the way (RRTConnect's samples are uniform in the joint box): on seeded
pairs whose straight line crosses the map, a single via point often made the motion 2–5 × longer
than the rest-to-rest bound of the straight line. :func:`shortened` pulls the path taut:

1. **subdivide**: a midpoint into every segment (while there are fewer than ``max_points``
   vertices);
2. **pull**: each interior vertex moves toward the midpoint of its neighbours, by the first of
   1, ½, ¼ of the way for which both adjacent segments stay valid (a Laplacian step: it shortens
   the polyline and stops where the map or an obstacle holds it);
3. **reduce**: a vertex whose neighbours see each other validly is removed;

``rounds`` times (step 2 up to ``sweeps`` times a round: a sweep after the first only where the one
before shortened the polyline by at least ``gain`` of its length). A segment is valid as OMPL's motion
validator checks it: samples ≤ ``resolution`` apart (Euclidean in q) inside the limits, σ_min/σ_max ≥
RATIO_MARGIN · r_min and no pair closer than the clearance (:class:`~pnskit.plan.validity.ValidityChecker`).
The ends never move, so every step keeps the path valid; the spline and timing checks that follow are unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from .sphere_model import compiled_validity
from .validity import RATIO_MARGIN, ValidityChecker

__all__ = ["shortened", "segment_valid", "SHORTEN_ROUNDS", "SHORTEN_POINTS", "SHORTEN_SWEEPS", "SHORTEN_GAIN"]

#: Rounds of subdivide–pull–reduce. On 42 MBM problems (6 per scene) 2 rounds took 0.43 s of CPU in all
#: against 0.73 s for 4, for motions 3 % shorter in duration in sum (97.1 s against 99.9 s; the spline and
#: the detour that follow decide the time more than the last few percent of length).
SHORTEN_ROUNDS = 2
#: Vertices beyond which no more midpoints are inserted.
SHORTEN_POINTS = 17
#: Pull sweeps (over every interior vertex) per round. On the same 42 problems 2 sweeps (3 before) took
#: 0.38 s against 0.49 s of CPU (median 7.6 ms against 10.2 ms), the motions' durations 97.18 s against
#: 97.10 s in sum.
SHORTEN_SWEEPS = 2
#: A sweep after the first is made only where the one before shortened the polyline by at least this fraction
#: of its length. On 70 MBM problems (10 per scene) 0.05 took 16 % less CPU in the shortening (median 5.8 ms
#: against 7.7 ms) than always 2 sweeps, the motions 0.4 % shorter in duration in sum (163.1 s against 163.7 s),
#: the paths 0.25 % longer (one sweep a round: 1.1 % longer, 0.2 % slower; 0.01: 0.1 % of the time saved).
SHORTEN_GAIN = 0.05


def segment_valid(checker: ValidityChecker, a: np.ndarray, b: np.ndarray, resolution: float) -> bool:
    """The straight motion a → b at samples ≤ ``resolution`` apart (the ends are not re-checked;
    on an arm of spheres the compiled edge check, which also checks b, against r_min itself)."""
    fast = compiled_validity(checker)
    if fast is not None:
        return fast.motion_valid(a, b, resolution, RATIO_MARGIN, end_floor=1.0)
    m = max(2, int(math.ceil(float(np.linalg.norm(b - a)) / resolution)) + 1)
    Q = a + np.linspace(0.0, 1.0, m)[1:-1, None] * (b - a)
    if not len(Q):
        return True
    if not ((Q >= checker.lower) & (Q <= checker.upper)).all():
        return False
    if not checker.conditioned(Q, RATIO_MARGIN).all():
        return False
    cm = checker.collision
    return cm is None or not any(cm.in_collision(q, checker.clearance) for q in Q)


def _length(P: list[np.ndarray]) -> float:
    return float(sum(np.linalg.norm(P[k] - P[k - 1]) for k in range(1, len(P))))


def shortened(W: np.ndarray, checker: ValidityChecker, resolution: float, rounds: int = SHORTEN_ROUNDS,
              max_points: int = SHORTEN_POINTS, sweeps: int = SHORTEN_SWEEPS,
              gain: float = SHORTEN_GAIN) -> np.ndarray:
    """The valid polyline ``W`` (K, n) pulled taut (module doc); the same ends.

    A segment's verdict is kept by its two ends' exact values: once the polyline settles, the sweeps
    ask the same segments again (on MBM problems 50–90 % of the checked samples were repeats); a pull that
    would not move its vertex (a midpoint just inserted: its target is itself) checks nothing."""
    P = [np.array(w, dtype=float) for w in W]
    seen: dict[tuple[bytes, bytes], bool] = {}

    def valid(a: np.ndarray, b: np.ndarray) -> bool:
        key = (a.tobytes(), b.tobytes())
        if key not in seen:
            seen[key] = segment_valid(checker, a, b, resolution)
        return seen[key]

    for _ in range(rounds):
        if len(P) < max_points:
            out = [P[0]]
            for i in range(1, len(P)):
                out += [0.5 * (P[i - 1] + P[i]), P[i]]
            P = out
        before = _length(P)
        for _sweep in range(sweeps):
            if _sweep and before - _length(P) < gain * before:
                break  # the last sweep gained less than `gain` of the length: the next would gain less
            before = _length(P)
            for k in range(1, len(P) - 1):
                target = 0.5 * (P[k - 1] + P[k + 1])
                for lam in (1.0, 0.5, 0.25):
                    w = P[k] + lam * (target - P[k])
                    if np.array_equal(w, P[k]):
                        break  # no move (a midpoint just inserted; then none for a smaller λ): valid or not, P stays
                    if valid(P[k - 1], w) and valid(w, P[k + 1]):
                        P[k] = w
                        break
        k = 1
        while k < len(P) - 1:
            if valid(P[k - 1], P[k + 1]):
                del P[k]
            else:
                k += 1
    return np.array(P)
