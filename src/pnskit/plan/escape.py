"""Leaving a start on the singular map, or inside the clearance margin, along a monotone segment.

Robots are parked in singular poses (the bundled arm's home pose lies on five families of
Table 1; UR5's elbow-straight pose on its elbow family) and sometimes closer to something than
the planners' ``clearance``. Such an endpoint q₀ — inside the joint limits and not in contact —
is not valid for the search (:class:`~pnskit.plan.validity.ValidityChecker`), so the planners
leave it first along a straight **escape segment**

    q(λ) = q₀ + λ d,   0 ≤ λ ≤ λ* ≤ ``radius``  (‖d‖ = 1, Euclidean in q [rad | m]),

chosen so that, at fine samples λ_k = k·:data:`ESCAPE_STEP` (and λ*):

* where q₀ is below the conditioning floor, r(λ) = σ_min/σ_max of J(q(λ)) never decreases
  (r(λ_{k+1}) ≥ r(λ_k)); otherwise r ≥ r_min all along;
* where q₀ is inside the margin, the smallest pair distance d(λ) never decreases; otherwise
  d ≥ ``clearance`` all along;
* every sample is inside the joint limits;
* the end q(λ*) is valid with room: the singular criterion at :data:`ESCAPE_FLOOR` × its floor
  (so that the search, which checks motions at ``RATIO_MARGIN`` × r_min, can leave it) and
  d ≥ clearance + :data:`ESCAPE_ROOM`.

The directions tried: ±∇r (:func:`~pnskit.avoidance.sigma_ratio_gradient`; ∇r is not
defined where σ_min is a multiple singular value, so others follow), ±∇d of the closest pair
(:meth:`~pnskit.collision.CollisionModel.distance_gradients`), ± each joint axis and
:data:`RANDOM_DIRECTIONS` seeded random unit vectors. :func:`escapes` returns the valid segments,
shortest first; the planners time a segment rest to rest (a straight line, so r and d are
monotone in time as in λ) and put it before the planned motion (reversed after it, at a goal),
and test "separated by the singular map" on the escaped ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..avoidance.manipulability import sigma_ratio_gradient
from .sphere_model import compiled_validity
from .validity import ValidityChecker

__all__ = ["Escape", "escapes", "self_motion_escapes", "needs_escape", "DEFAULT_ESCAPE_RADIUS", "ESCAPE_STEP",
           "ESCAPE_FLOOR", "ESCAPE_ROOM", "RANDOM_DIRECTIONS"]

#: [rad | m] Longest escape segment by default (``escape_radius`` of the planners).
DEFAULT_ESCAPE_RADIUS = 0.3
#: [rad | m] Spacing of the samples at which an escape is verified.
ESCAPE_STEP = 1e-3
#: Factor on the singular criterion's floor that the escaped end must reach.
ESCAPE_FLOOR = 1.5
#: [m] Distance beyond ``clearance`` that the escaped end of a start in the margin must reach.
ESCAPE_ROOM = 1e-3
#: Seeded random directions tried besides the gradients and the joint axes.
RANDOM_DIRECTIONS = 24
#: Samples per direction evaluated at a time (the directions that are done stop being evaluated).
ESCAPE_BLOCK = 32


@dataclass(frozen=True)
class Escape:
    """A verified escape segment (module doc).

    Attributes:
        q: (m, n) its fine samples, from the endpoint (row 0) to the escaped configuration (row −1).
        direction: (n,) the unit direction d.
        length: λ* [rad | m].
        ratio: (m,) σ_min/σ_max at the samples.
        distance: (m,) smallest pair distance [m] at the samples (capped at clearance + 2·ESCAPE_ROOM)
            where the start was inside the margin (empty otherwise: there every sample was checked
            d ≥ clearance by coal's collision query).
    """

    q: np.ndarray
    direction: np.ndarray
    length: float
    ratio: np.ndarray
    distance: np.ndarray

    @property
    def end(self) -> np.ndarray:
        return self.q[-1]


def needs_escape(checker: ValidityChecker, q: np.ndarray, floor: float = 1.0) -> tuple[bool, bool]:
    """``(below the singular floor (``floor`` × its bounds), inside the clearance margin)`` at ``q``."""
    singular = not bool(checker.conditioned(q[None, :], floor)[0])
    margin = checker.collision is not None and checker.clearance > 0 and checker.collision.in_collision(
        np.ascontiguousarray(q, dtype=float), checker.clearance)
    return singular, bool(margin)


def _directions(checker: ValidityChecker, q: np.ndarray, seed: int) -> np.ndarray:
    n = len(q)
    cands = []
    _, g = sigma_ratio_gradient(checker.kernel, np.ascontiguousarray(q, dtype=float))
    cands += [g, -g]
    if checker.collision is not None:
        _, d, G = checker.collision.distance_gradients(q, below=checker.clearance + ESCAPE_ROOM)
        if len(d):
            k = int(np.argmin(d))
            cands += [G[k], -G[k]]
    eye = np.eye(n)
    cands += list(eye) + list(-eye)
    cands += list(np.random.default_rng(seed).standard_normal((RANDOM_DIRECTIONS, n)))
    out: list[np.ndarray] = []
    for c in cands:
        norm = float(np.linalg.norm(c))
        if math.isfinite(norm) and norm > 1e-9:
            u = c / norm
            if all(float(u @ v) < 1.0 - 1e-9 for v in out):
                out.append(u)
    return np.array(out)


def escapes(checker: ValidityChecker, q0: np.ndarray, radius: float = DEFAULT_ESCAPE_RADIUS, *, seed: int = 0,
            limit: int = 8, floor: float = 1.0) -> list[Escape]:
    """Up to ``limit`` verified escape segments from ``q0`` (module doc), shortest first; ``[]`` if none.

    ``q0`` must be inside the limits and not in contact (the caller checks); for a valid ``q0``
    there is nothing to escape and this returns ``[]`` too. ``floor`` > 1: a ``q0`` that holds the
    singular criterion but not ``floor`` × its bounds (the band the search's motion checks exclude,
    :data:`~pnskit.plan.validity.RATIO_MARGIN`) is escaped as a singular one is (r never decreasing)."""
    q0 = np.ascontiguousarray(q0, dtype=float)
    singular, margin = needs_escape(checker, q0, floor)
    if not (singular or margin):
        return []
    D = _directions(checker, q0, seed)
    lam = np.arange(0.0, radius + 1e-12, ESCAPE_STEP)
    m, nd = len(lam), len(D)
    r = np.zeros((nd, m))
    prefix = np.zeros((nd, m), dtype=bool)  # every sample up to k is fine (inside, r as required)
    first = np.full(nd, -1)  # the first sample where the singular criterion is met with room
    alive = np.ones(nd, dtype=bool)
    at = 0
    # block by block, only the directions still alive: a direction whose prefix broke is done, and
    # (outside the margin, where only the samples up to the first hit matter) one that has its hit
    while at < m and alive.any():
        end = min(m, at + ESCAPE_BLOCK)
        idx = np.flatnonzero(alive)
        Qb = q0[None, None, :] + lam[None, at:end, None] * D[idx, None, :]  # (k, b, n)
        flat = Qb.reshape(-1, len(q0))
        inside = ((flat >= checker.lower) & (flat <= checker.upper)).all(axis=1).reshape(len(idx), end - at)
        rb = checker.ratio(flat).reshape(len(idx), end - at)
        r[idx, at:end] = rb
        if singular:
            before = rb[:, :1] if at == 0 else r[idx, at - 1:at]
            ok_r = np.diff(np.concatenate([before, rb], axis=1), axis=1) >= 0.0
        else:
            ok_r = rb >= checker.ratio_min
        ok = inside & ok_r
        if at > 0:
            ok[:, 0] &= prefix[idx, at - 1]
        pb = np.cumprod(ok, axis=1).astype(bool)
        prefix[idx, at:end] = pb
        level = ESCAPE_FLOOR if singular else 1.0
        if checker.singular == "ratio":  # the criterion is r itself (ValidityChecker.conditioned)
            target = rb >= level * checker.ratio_min
        else:
            target = checker.conditioned(flat, level).reshape(len(idx), end - at)
        for row, d in enumerate(idx):
            if first[d] < 0:
                hits = np.flatnonzero(pb[row] & target[row])
                if hits.size:
                    first[d] = at + int(hits[0])
        alive[idx] = pb[:, -1] & (margin | (first[idx] < 0))
        at = end
    found = [(int(first[i]), i) for i in range(nd) if first[i] >= 0]
    found.sort()
    out: list[Escape] = []
    for k, i in found:
        if len(out) >= limit:
            break
        last = int(np.flatnonzero(prefix[i])[-1])
        Qi = q0[None, :] + lam[:last + 1, None] * D[i][None, :]
        end, dist = _distance_end(checker, Qi, k, margin)
        if end >= 0:
            out.append(Escape(Qi[:end + 1].copy(), D[i].copy(), float(lam[end]), r[i, :end + 1].copy(), dist))
    out.sort(key=lambda e: e.length)
    return out


def _distance_end(checker: ValidityChecker, samples: np.ndarray, k: int, margin: bool) -> tuple[int, np.ndarray]:
    """The first index ≥ ``k`` (where the singular criterion is met) at which the distance condition of
    the module doc is met, with the distances up to it; ``(−1, …)`` where it fails before."""
    cm = checker.collision
    if cm is None:
        return k, np.zeros(0)
    c = checker.clearance
    if not margin:  # d ≥ clearance all along: coal's collision query with that margin (cheaper)
        fast = compiled_validity(checker)
        if fast is not None:  # coal on the pairs near contact only (CompiledValidity.collision_free)
            return (k if bool(fast.collision_free(samples[:k + 1]).all()) else -1), np.zeros(0)
        for q in samples[:k + 1]:
            if cm.in_collision(q, c):
                return -1, np.zeros(0)
        return k, np.zeros(0)
    dist: list[float] = []
    below = c + 2 * ESCAPE_ROOM  # pairs farther than this cannot be the closest one that matters
    for j, q in enumerate(samples):
        d = min((w.distance for w in cm.witnesses(q, below)), default=below)
        if dist and d < dist[-1]:
            return -1, np.array(dist)
        dist.append(d)
        if j >= k and d >= c + ESCAPE_ROOM:
            return j, np.array(dist)
    return -1, np.array(dist)


def self_motion_escapes(checker: ValidityChecker, ik, q0: np.ndarray, position: np.ndarray, rotation: np.ndarray,
                        radius: float = DEFAULT_ESCAPE_RADIUS, *, seed: int = 0, tol: float = 1e-10,
                        limit: int = 4) -> list[Escape]:
    """Escapes from ``q0`` that keep the task frame at its pose ``(position, rotation)`` (a self-motion;
    for :func:`~pnskit.plan.plan_path`'s ``q0``): the same conditions as :func:`escapes` at samples
    ≤ :data:`ESCAPE_STEP` apart on a curve, each sample IK (``ik``: a :class:`~pnskit.plan.ik.BatchIK`)
    from the previous one moved by the step along the curve's tangent, the first tangents the null
    space of J(q0) (its right singular vectors of zero singular value) ± and seeded combinations.
    ``length`` is the curve's length (Σ of the steps) ≤ ``radius``. ``[]`` where E's pose admits none
    (e.g. on the workspace boundary, where no self-motion leaves the positioning families)."""
    q0 = np.ascontiguousarray(q0, dtype=float)
    singular, margin = needs_escape(checker, q0)
    if not (singular or margin):
        return []
    J0 = checker.kernel.jacobian(q0)
    _, S, Vt = np.linalg.svd(J0)
    rank = int((S > 1e-9 * max(S[0], 1e-300)).sum())
    basis = Vt[rank:]
    if not len(basis):
        return []
    rng = np.random.default_rng(seed)
    D = np.vstack([basis, -basis, rng.standard_normal((8, len(basis))) @ basis])
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    B = len(D)
    cm, c = checker.collision, checker.clearance
    paths = [[q0] for _ in range(B)]
    ratios = [[float(checker.ratio(q0)[0])] for _ in range(B)]
    dists: list[list[float]] = [[] for _ in range(B)]
    if margin and cm is not None:
        d0 = min((w.distance for w in cm.witnesses(q0, c + 2 * ESCAPE_ROOM)), default=c + 2 * ESCAPE_ROOM)
        dists = [[d0] for _ in range(B)]
    length = np.zeros(B)
    alive = np.ones(B, dtype=bool)
    Q = np.repeat(q0[None, :], B, axis=0)
    out: list[Escape] = []
    while alive.any() and len(out) < limit:
        idx = np.flatnonzero(alive)
        target = Q[idx] + ESCAPE_STEP * D[idx]
        res = ik.solve(target, position, rotation, q_pref=target, iterations=12, tol=tol)
        r = checker.ratio(res.q)
        done = checker.conditioned(res.q, ESCAPE_FLOOR if singular else 1.0)
        for j, b in enumerate(idx):
            q = res.q[j]
            step = float(np.linalg.norm(q - Q[b]))
            ok = bool(res.converged[j]) and 0.2 * ESCAPE_STEP < step < 3 * ESCAPE_STEP
            ok = ok and length[b] + step <= radius and bool(((q >= checker.lower) & (q <= checker.upper)).all())
            ok = ok and (r[j] >= ratios[b][-1] if singular else r[j] >= checker.ratio_min)
            if ok and cm is not None:
                if margin:
                    d = min((w.distance for w in cm.witnesses(q, c + 2 * ESCAPE_ROOM)), default=c + 2 * ESCAPE_ROOM)
                    ok = d >= dists[b][-1]
                    if ok:
                        dists[b].append(d)
                        done[j] = done[j] and d >= c + ESCAPE_ROOM
                else:
                    ok = not cm.in_collision(q, c)
            if not ok:
                alive[b] = False
                continue
            D[b] = (q - Q[b]) / step
            Q[b] = q
            length[b] += step
            paths[b].append(q.copy())
            ratios[b].append(float(r[j]))
            if done[j]:
                alive[b] = False
                out.append(Escape(np.array(paths[b]), D[b].copy(), float(length[b]), np.array(ratios[b]),
                                  np.array(dists[b])))
    out.sort(key=lambda e: e.length)
    return out
