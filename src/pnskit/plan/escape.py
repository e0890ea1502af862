"""Leaving a start on the singular map, or inside the clearance margin, along monotone segments.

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
and test "separated by the singular map" on the escaped ends. Where no straight segment qualifies
(near an obstacle the directions along which σ rises lead into it), :func:`bent_escapes` gives a
chain of at most :data:`BENT_CHORDS` straight chords that meets the same conditions chord after
chord; the planners time each chord rest to rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..avoidance.manipulability import sigma_ratio_gradient
from .sphere_model import compiled_validity
from .validity import ValidityChecker

__all__ = ["Escape", "escapes", "bent_escapes", "self_motion_escapes", "needs_escape", "DEFAULT_ESCAPE_RADIUS",
           "ESCAPE_STEP", "ESCAPE_FLOOR", "ESCAPE_ROOM", "RANDOM_DIRECTIONS", "BENT_CHORDS", "BENT_BAND"]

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
        corners: (c, n) the chords' ends of a bent escape (:func:`bent_escapes`); None for a straight one.
    """

    q: np.ndarray
    direction: np.ndarray
    length: float
    ratio: np.ndarray
    distance: np.ndarray
    corners: np.ndarray | None = None

    @property
    def end(self) -> np.ndarray:
        return self.q[-1]

    @property
    def vertices(self) -> np.ndarray:
        """(c, n) the ends of the escape's straight chords, from the endpoint to the escaped
        configuration: the two ends of a straight escape, more for a bent one (:func:`bent_escapes`)."""
        return np.vstack([self.q[0], self.q[-1]]) if self.corners is None else self.corners


def needs_escape(checker: ValidityChecker, q: np.ndarray, floor: float = 1.0) -> tuple[bool, bool]:
    """``(below the singular floor (``floor`` × its bounds), inside the clearance margin)`` at ``q``."""
    singular = not bool(checker.conditioned(q[None, :], floor)[0])
    margin = checker.collision is not None and checker.clearance > 0 and checker.collision.in_collision(
        np.ascontiguousarray(q, dtype=float), checker.clearance)
    return singular, bool(margin)


def _directions(checker: ValidityChecker, q: np.ndarray, seed: int, extra: np.ndarray | None = None) -> np.ndarray:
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
    if extra is not None:
        cands += list(np.asarray(extra, dtype=float).reshape(-1, n))
    out: list[np.ndarray] = []
    for c in cands:
        norm = float(np.linalg.norm(c))
        if math.isfinite(norm) and norm > 1e-9:
            u = c / norm
            if all(float(u @ v) < 1.0 - 1e-9 for v in out):
                out.append(u)
    return np.array(out)


def escapes(checker: ValidityChecker, q0: np.ndarray, radius: float = DEFAULT_ESCAPE_RADIUS, *, seed: int = 0,
            limit: int = 8, floor: float = 1.0, directions: np.ndarray | None = None) -> list[Escape]:
    """Up to ``limit`` verified escape segments from ``q0`` (module doc), shortest first; ``[]`` if none.

    ``q0`` must be inside the limits and not in contact (the caller checks); for a valid ``q0``
    there is nothing to escape and this returns ``[]`` too. ``floor`` > 1: a ``q0`` that holds the
    singular criterion but not ``floor`` × its bounds (the band the search's motion checks exclude,
    :data:`~pnskit.plan.validity.RATIO_MARGIN`) is escaped as a singular one is (r never decreasing).
    ``directions``: (k, n) more directions to try (any length; normalised) after the module doc's."""
    q0 = np.ascontiguousarray(q0, dtype=float)
    singular, margin = needs_escape(checker, q0, floor)
    if not (singular or margin):
        return []
    D = _directions(checker, q0, seed, directions)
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


#: Most straight chords a bent escape is made of (the planners time each rest to rest).
BENT_CHORDS = 6
#: [m] Pairs closer than ``clearance`` + this constrain each step of a bent escape (∇d · u ≥ 0).
BENT_BAND = 0.01


def bent_escapes(checker: ValidityChecker, q0: np.ndarray, radius: float = DEFAULT_ESCAPE_RADIUS, *,
                 floor: float = 1.0) -> list[Escape]:
    """A bent escape from ``q0`` where no straight one exists: ``[]`` or one :class:`Escape` of at most
    :data:`BENT_CHORDS` straight chords (``corners``), each verified as a straight escape is (module doc).

    Near an obstacle the directions along which σ_min/σ_max rises lead into it (a goal a few mm
    above a table). The escape first traces the projected steepest ascent, steps of
    :data:`ESCAPE_STEP`,

        u = argmin ‖u − g‖²  s.t.  ∇d_k · u ≥ 0 for the pairs k closer than clearance + :data:`BENT_BAND`,
                                   u_i ≥ 0 (≤ 0) at a lower (upper) joint limit,

    with g = ∇r/‖∇r‖ (+ ∇d/‖∇d‖ of the closest pair inside the margin) — the projection onto a
    polyhedral cone, solved as the non-negative least squares of its dual (λ = argmin_{λ≥0}
    ‖Aᵀλ + g‖², u = g + Aᵀλ; scipy's NNLS) — until the escaped end's conditions hold; then it
    replaces the trace by the fewest straight chords between its samples that pass the straight
    escape's checks at :data:`ESCAPE_STEP` (r never decreasing from chord to chord, d as the module
    doc says). Total length ≤ ``radius`` (the trace's arc length bounds the chords')."""
    q0 = np.ascontiguousarray(q0, dtype=float)
    singular, margin = needs_escape(checker, q0, floor)
    if not (singular or margin):
        return []
    trace = _ascent(checker, q0, radius, singular, margin)
    if trace is None:
        return []
    chords = _chords(checker, trace, singular, margin)
    if chords is None:
        return []
    corners, parts = chords
    Q = np.vstack([parts[0][0][:1]] + [p[0][1:] for p in parts])  # each chord from its second sample on
    ratio = np.concatenate([parts[0][1][:1]] + [p[1][1:] for p in parts])
    dist = np.concatenate([parts[0][2][:1]] + [p[2][1:] for p in parts]) if margin else np.zeros(0)
    first = corners[1] - corners[0]
    length = float(np.linalg.norm(np.diff(corners, axis=0), axis=1).sum())
    return [Escape(Q, first / np.linalg.norm(first), length, ratio, dist, corners)]


def _free(checker: ValidityChecker, Q: np.ndarray) -> bool:
    """No pair closer than the clearance at any row of ``Q``: the compiled checks where they apply (coal on
    the pairs near contact only), else coal's collision query over every pair."""
    fast = compiled_validity(checker)
    if fast is not None:
        return bool(fast.collision_free(Q).all())
    assert checker.collision is not None
    return not any(checker.collision.in_collision(q, checker.clearance) for q in Q)


def _closest(checker: ValidityChecker, q: np.ndarray) -> float:
    """The smallest pair distance [m] at ``q``, capped at clearance + 2·ESCAPE_ROOM (as :class:`Escape`'s): pairs
    farther than that cannot be the closest one that matters, so only the nearer ones get coal's distance query.
    On the compiled checks the sphere model's distances of every pair (coal's to 1e-7 m,
    tests/test_sphere_collision.py): coal's broad phase alone, a Python pass over every pair's result, took ≈ 5 ms
    a sample on MBM Fetch's 3,200 pairs (a cage goal inside the margin: 900 samples, 5 s)."""
    below = checker.clearance + 2 * ESCAPE_ROOM
    fast = compiled_validity(checker)
    if fast is not None:
        return min(float(fast.model.min_distances(q[None, :])[0]), below)
    assert checker.collision is not None
    return min((w.distance for w in checker.collision.witnesses(q, below)), default=below)


def _near(checker: ValidityChecker, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(d (k,) [m], ∇d (k, n))`` of the pairs closer than clearance + :data:`BENT_BAND` at ``q`` (one coal
    query at one margin: it also decides d ≥ clearance, every other pair being farther than the band)."""
    if checker.collision is None:
        return np.zeros(0), np.zeros((0, len(q)))
    _, d, G = checker.collision.distance_gradients(q, below=checker.clearance + BENT_BAND)
    return d, G


def _ascent_direction(checker: ValidityChecker, q: np.ndarray, d: np.ndarray, G: np.ndarray, singular: bool,
                      margin: bool) -> np.ndarray | None:
    """The projected ascent direction u of :func:`bent_escapes` at ``q`` (unit), given the near pairs'
    ``(d, ∇d)`` there (:func:`_near`); None where it vanishes."""
    from scipy.optimize import nnls  # the fallback's own solver: only bent escapes need it

    n = len(q)
    g = np.zeros(n)
    if singular:
        _, gr = sigma_ratio_gradient(checker.kernel, q)
        norm = float(np.linalg.norm(gr))
        if not math.isfinite(norm) or norm < 1e-12:
            return None
        g += gr / norm
    if margin and len(d):
        gd = G[int(np.argmin(d))]
        norm = float(np.linalg.norm(gd))
        if math.isfinite(norm) and norm > 1e-12:
            g += gd / norm
    eye = np.eye(n)
    rows = list(G) + [eye[i] for i in np.flatnonzero(q - checker.lower < ESCAPE_STEP)]
    rows += [-eye[i] for i in np.flatnonzero(checker.upper - q < ESCAPE_STEP)]
    u = g
    if rows:
        A = np.array(rows)
        if not np.isfinite(A).all():
            return None
        try:
            lam, _ = nnls(A.T, -g)
        except RuntimeError:  # NNLS did not converge in its iterations: no direction here
            return None
        u = g + A.T @ lam
    norm = float(np.linalg.norm(u))
    return u / norm if math.isfinite(norm) and norm > 1e-9 else None


def _ascent(checker: ValidityChecker, q0: np.ndarray, radius: float, singular: bool,
            margin: bool) -> np.ndarray | None:
    """The trace of :func:`bent_escapes`: (m, n) samples from ``q0`` to an end that meets the escaped
    end's conditions, each sample checked (inside, r as required, d as required); None where it stops."""
    c = checker.clearance
    cap = c + 2 * ESCAPE_ROOM  # as _closest's
    level = ESCAPE_FLOOR if singular else 1.0
    Q = [q0]
    r_prev = float(checker.ratio(q0[None, :])[0])
    d, G = _near(checker, q0)
    d_prev = min(float(d.min()) if len(d) else cap, cap)
    for _ in range(int(radius / ESCAPE_STEP + 1e-9)):
        u = _ascent_direction(checker, Q[-1], d, G, singular, margin)
        if u is None:
            return None
        q = Q[-1] + ESCAPE_STEP * u
        if not bool(((q >= checker.lower) & (q <= checker.upper)).all()):
            return None
        r = float(checker.ratio(q[None, :])[0])
        if (r < r_prev) if singular else (r < checker.ratio_min):
            return None
        d, G = _near(checker, q)
        closest = min(float(d.min()) if len(d) else cap, cap)
        if (closest < d_prev) if margin else (closest < c):
            return None
        Q.append(q)
        r_prev, d_prev = r, closest
        if bool(checker.conditioned(q[None, :], level)[0]) and (not margin or closest >= c + ESCAPE_ROOM):
            return np.array(Q)
    return None


def _chord(checker: ValidityChecker, a: np.ndarray, b: np.ndarray, r_a: float, d_a: float, singular: bool,
           margin: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The straight chord from ``a`` to ``b`` sampled at ≤ :data:`ESCAPE_STEP`: ``(samples, r, d)`` where
    every sample passes the straight escape's checks continuing from ``(r_a, d_a)`` at ``a``, else None."""
    steps = max(1, math.ceil(float(np.linalg.norm(b - a)) / ESCAPE_STEP))
    S = a[None, :] + np.linspace(0.0, 1.0, steps + 1)[:, None] * (b - a)[None, :]
    if not bool(((S >= checker.lower) & (S <= checker.upper)).all()):
        return None
    r = checker.ratio(S)
    if singular:
        if r[0] < r_a or (np.diff(r) < 0.0).any():
            return None
    elif (r < checker.ratio_min).any():
        return None
    d = np.zeros(0)
    if checker.collision is not None:
        if margin:
            d = np.array([_closest(checker, q) for q in S])
            if d[0] < d_a or (np.diff(d) < 0.0).any():
                return None
        elif not _free(checker, S):
            return None
    return S, r, d


def _chords(checker: ValidityChecker, trace: np.ndarray, singular: bool,
            margin: bool) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] | None:
    """The fewest chords between the trace's samples, greedily (the farthest sample a chord from the
    last corner reaches, tried at 8 fractions of what is left), at most :data:`BENT_CHORDS`; None if more."""
    m = len(trace) - 1
    i, corners = 0, [trace[0]]
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    r_a = float(checker.ratio(trace[:1])[0])
    d_a = _closest(checker, trace[0]) if margin else math.inf
    while i < m:
        if len(parts) == BENT_CHORDS:
            return None
        left = m - i
        for j in sorted({i + max(1, (left * k) // 8) for k in range(8, 0, -1)}, reverse=True):
            found = _chord(checker, trace[i], trace[j], r_a, d_a, singular, margin)
            if found is not None:
                break
        else:
            return None
        parts.append(found)
        corners.append(trace[j])
        r_a = float(found[1][-1])
        d_a = float(found[2][-1]) if margin else math.inf
        i = j
    return np.array(corners), parts


def _distance_end(checker: ValidityChecker, samples: np.ndarray, k: int, margin: bool) -> tuple[int, np.ndarray]:
    """The first index ≥ ``k`` (where the singular criterion is met) at which the distance condition of
    the module doc is met, with the distances up to it; ``(−1, …)`` where it fails before."""
    cm = checker.collision
    if cm is None:
        return k, np.zeros(0)
    c = checker.clearance
    if not margin:  # d ≥ clearance all along: coal's collision query with that margin (cheaper)
        return (k if _free(checker, samples[:k + 1]) else -1), np.zeros(0)
    dist: list[float] = []
    for j, q in enumerate(samples):
        d = _closest(checker, q)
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
        d0 = _closest(checker, q0)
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
                    d = _closest(checker, q)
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
