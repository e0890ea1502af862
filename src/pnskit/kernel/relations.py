"""Distance to the four wrist relations of the RTR⁶ arm's complete map (eqs. 9–10), compiled.

The families W0, W90, WE0, WEπ (:mod:`pnskit.singularity.complete`) pin some joints (SH or EL,
and WT) and tie three others by one closed-form relation f = 0 of the angles
x = (SH, UA, EL, LA) [rad], with g = sin LA cos UA + sin UA cos EL cos LA:

* ``W0``  (code 0): f = g;
* ``W90`` (code 1): f = d3 g + d4 sin EL cos LA;
* ``WE0`` (code 2): f = d3 d5 sin UA sin(UA + LA) − d4 (d4 + d5) sin SH cos SH sin LA;
* ``WEπ`` (code 3): f = d3 d5 sin UA sin(UA − LA) − d4 (d4 − d5) sin SH cos SH sin LA

(d3, d4, d5 [m] from the model). No relation involves its family's pinned joints, so the
nearest point of a branch splits: the pins are snapped (exact, eq. 9 per pinned joint) and the
relation's free joints are moved onto f = 0 — the same free foot point for every branch of the
family, whose nearest branch is the one with the smallest pinned residual.

The free foot point (:func:`relation_distance_into`):

1. damped Gauss–Newton, p ← p − f ∇f/‖∇f‖² (the minimum-norm first-order correction), at most
   ``max_step`` rad a step and ``iters`` steps, stopping once |f| ≤ 10⁻¹³ Σ|terms of f| (the
   rounding level of f at p, not an absolute 10⁻¹⁵ that f's scale may never reach) or the
   step |f|/‖∇f‖ is below 10⁻¹⁵ rad; converged when |f| ≤ 10⁻¹² Σ|terms| or |f|/‖∇f‖ ≤ 10⁻¹² rad;
2. up to ``refine`` tangent corrections: with o = wrap(x − p) the offset from the foot point to
   the query, the step t = o − (o·∇f/‖∇f‖²)∇f along the relation's tangent plane toward x
   (scaled by Aitken's extrapolation of the corrections' linear convergence, ≤ ``max_step``),
   then step 1 back onto f = 0 (≤ 10 steps); kept if the distance decreases (else halved, at
   most 3 times, then the corrections stop), until ‖t‖ ≤ 10⁻¹⁰ rad. At the result x − p is
   normal to the family (first-order condition of a nearest point), so d = ‖wrap(q_foot − q)‖
   of eq. (9) is the distance to a locally nearest point of the family and the direction of
   eq. (10) is −∇d.

Every loop has a fixed cap: at most iters + 1 + 44 · refine evaluations of f (each a few sines)
per row, whatever the input; in practice 5–80.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Gauss–Newton stops once |f| ≤ this · Σ|terms of f| (rounding of f is ~1e-16 of its terms).
STOP_REL = 1e-13
#: A foot point counts as converged when |f| ≤ this · Σ|terms of f|.
OK_REL = 1e-12
#: Tangent corrections stop when the tangential part of the offset is below this [rad].
TANGENT_TOL = 1e-10
#: A tangent correction that brings the foot point no nearer is halved at most this many times.
HALVINGS = 3
#: Gauss–Newton steps back onto f = 0 after a tangent correction (≤ 0.25 rad away: 2–4 suffice).
REPROJECT_ITERS = 10
#: Gauss–Newton also stops once its step |f|/‖∇f‖ is below this [rad] (rounding of angles ~1).
MIN_STEP = 1e-15
#: ... and a foot point also counts as converged when |f|/‖∇f‖ ≤ this [rad].
OK_DIST = 1e-12


@njit(cache=True)
def _relation(code, d3, d4, d5, x, g):
    """f(x) and Σ|terms of f| of relation ``code`` at x = (SH, UA, EL, LA); ∇f into g (4,)."""
    if code <= 1:
        su = math.sin(x[1])
        cu = math.cos(x[1])
        se = math.sin(x[2])
        ce = math.cos(x[2])
        sl = math.sin(x[3])
        cl = math.cos(x[3])
        t1 = sl * cu
        t2 = su * ce * cl
        g[0] = 0.0
        g[1] = -sl * su + cu * ce * cl
        g[2] = -su * se * cl
        g[3] = cl * cu - su * ce * sl
        if code == 0:
            return t1 + t2, abs(t1) + abs(t2)
        t3 = d4 * se * cl
        g[1] *= d3
        g[2] = d3 * g[2] + d4 * ce * cl
        g[3] = d3 * g[3] - d4 * se * sl
        return d3 * (t1 + t2) + t3, d3 * (abs(t1) + abs(t2)) + abs(t3)
    sign = 1.0 if code == 2 else -1.0
    k = d4 * (d4 + sign * d5)
    c = d3 * d5
    u = x[1]
    l = x[3]
    su = math.sin(u)
    sul = math.sin(u + sign * l)
    cul = math.cos(u + sign * l)
    s2 = math.sin(2.0 * x[0])
    sl = math.sin(l)
    t1 = c * su * sul
    t2 = k * 0.5 * s2 * sl
    g[0] = -k * math.cos(2.0 * x[0]) * sl
    g[1] = c * (math.cos(u) * sul + su * cul)
    g[2] = 0.0
    g[3] = c * su * cul * sign - k * 0.5 * s2 * math.cos(l)
    return t1 - t2, abs(t1) + abs(t2)


@njit(cache=True)
def wrap(a):
    """a wrapped to [−π, π), rounded as numpy's ``(a + π) % 2π − π`` (``wrap_angle``)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def _free_norm(g, free):
    """‖∇f‖ over the free entries; zeroes the others in place."""
    n2 = 0.0
    for i in range(4):
        if not free[i]:
            g[i] = 0.0
        n2 += g[i] * g[i]
    return math.sqrt(n2)


@njit(cache=True)
def _onto(code, d3, d4, d5, p, free, iters, max_step, g, count):
    """Damped Gauss–Newton of the free entries of p (4,) onto f = 0 (module docstring, step 1);
    returns whether it converged. ``g`` (4,) is scratch and holds ∇f (free entries) at the
    returned p."""
    for _ in range(iters):
        count[0] += 1
        f, sc = _relation(code, d3, d4, d5, p, g)
        ng = _free_norm(g, free)
        # at f's rounding level, or the first-order distance |f|/‖∇f‖ below what q can resolve
        if abs(f) <= STOP_REL * sc or abs(f) <= MIN_STEP * ng:
            return True
        if not ng > 1e-150:
            break  # a stationary point of f off the relation: no first-order step
        h = f / (ng * ng)
        length = abs(f) / ng
        if length > max_step:
            h *= max_step / length
        for i in range(4):
            p[i] -= h * g[i]
    count[0] += 1
    f, sc = _relation(code, d3, d4, d5, p, g)
    ng = _free_norm(g, free)
    return abs(f) <= OK_REL * sc or abs(f) <= OK_DIST * ng


@njit(cache=True)
def _tangent_step(x, p, g, free, t):
    """t = o − (o·∇f/‖∇f‖²)∇f with o = wrap(x − p) on the free entries (0 elsewhere); returns
    (‖t‖, ‖o‖²)."""
    n2 = 0.0
    og = 0.0
    oo = 0.0
    for i in range(4):
        if free[i]:
            o = wrap(x[i] - p[i])
            t[i] = o
            n2 += g[i] * g[i]
            og += o * g[i]
            oo += o * o
        else:
            t[i] = 0.0
    c = og / n2 if n2 > 1e-300 else 0.0
    nt = 0.0
    for i in range(4):
        if free[i]:
            t[i] -= c * g[i]
            nt += t[i] * t[i]
    return math.sqrt(nt), oo


@njit(cache=True)
def _refine(code, d3, d4, d5, x, p, free, iters, max_step, refine, g, count):
    """Tangent corrections of the foot point p (on f = 0, ∇f in g) toward x (module docstring,
    step 2), in place.

    Plain, the corrections converge linearly with the ratio ρ ≈ −κd/(1 + κd) (κ the relation's
    curvature along t, d the distance: alternating on its convex side, monotone and slow near a
    focal point on its concave side); the step c·t with c = 1/(1 − ρ), ρ = t_k·t_{k−1}/‖t_{k−1}‖²
    (Aitken's extrapolation, c in [1/4, 4]) removes that ratio to first order. A correction that
    does not bring the foot point nearer is halved (at most :data:`HALVINGS` times)."""
    t = np.empty(4)
    tp = np.zeros(4)
    p2 = np.empty(4)
    g2 = np.empty(4)
    for it in range(refine):
        nt, oo = _tangent_step(x, p, g, free, t)
        if nt <= TANGENT_TOL:
            return
        c = 1.0
        if it > 0:
            tt = 0.0
            pp = 0.0
            for i in range(4):
                tt += t[i] * tp[i]
                pp += tp[i] * tp[i]
            rho = tt / pp if pp > 0.0 else 0.0
            c = min(4.0, max(0.25, 1.0 / (1.0 - rho))) if rho < 0.75 else 4.0
        tp[:] = t
        a = c if c * nt <= max_step else max_step / nt
        accepted = False
        for _h in range(HALVINGS + 1):
            for i in range(4):
                p2[i] = p[i] + a * t[i]
            if _onto(code, d3, d4, d5, p2, free, REPROJECT_ITERS, max_step, g2, count):
                oo2 = 0.0
                for i in range(4):
                    if free[i]:
                        o = wrap(x[i] - p2[i])
                        oo2 += o * o
                if oo2 < oo:
                    accepted = True
                    break
            a *= 0.5
        if not accepted:
            return
        p[:] = p2
        g[:] = g2


@njit(cache=True)
def relation_row(q, code, d3, d4, d5, ang, free, pin_idx, pin_val, nb, revolute, iters, max_step, refine, off,
                 count):
    """Distance of one configuration ``q`` (nq,) to a wrist family: writes ``off`` (nq,), returns
    (d, branch) (arguments as :func:`relation_distance_into`; ``nb`` branches of ``pin_val`` are
    read; f evaluations are counted in ``count[0]``)."""
    nq = q.shape[0]
    npin = pin_idx.shape[0]
    best = np.inf
    bb = 0
    for b in range(nb):
        acc = 0.0
        for j in range(npin):
            e = wrap(q[pin_idx[j]] - pin_val[b, j])
            acc += e * e
        if acc < best:
            best = acc
            bb = b
    for i in range(nq):
        off[i] = 0.0
    for j in range(npin):
        off[pin_idx[j]] = -wrap(q[pin_idx[j]] - pin_val[bb, j])
    x = np.empty(4)
    p = np.empty(4)
    g = np.empty(4)
    for i in range(4):
        x[i] = q[ang[i]] + off[ang[i]]  # pinned angles snapped (the relations do not use them)
        p[i] = x[i]
    if not _onto(code, d3, d4, d5, p, free, iters, max_step, g, count):
        return np.inf, bb
    if refine > 0:
        _refine(code, d3, d4, d5, x, p, free, iters, max_step, refine, g, count)
    for i in range(4):
        if free[i]:
            e = p[i] - x[i]
            off[ang[i]] = wrap(e) if revolute[ang[i]] else e
    acc = 0.0
    for i in range(nq):
        acc += off[i] * off[i]
    return math.sqrt(acc), bb


@njit(cache=True)
def relation_distance_into(Q, code, lengths, ang, free, pin_idx, pin_val, revolute, iters, max_step, refine,
                           d, off, branch):
    """Distance of eq. (9) from each row of ``Q`` (N, nq) to a wrist family (module docstring).

    Args:
        code: the relation, 0 W0, 1 W90, 2 WE0, 3 WEπ; ``lengths`` (3,) = (d3, d4, d5) [m].
        ang: (4,) int64, the indices of SH, UA, EL, LA in q; ``free`` (4,) bool, which of them
            the relation moves (its joints minus the pinned ones).
        pin_idx: (P,) int64 pinned joints; ``pin_val`` (B, P) their values per branch [rad].
        revolute: (nq,) bool (offsets of revolute joints are wrapped to [−π, π)).
        iters, max_step, refine: Gauss–Newton steps per projection, their length cap [rad] and
            the number of tangent corrections (0: the Gauss–Newton foot point alone).

    Writes d (N,) [rad] (inf where the projection did not converge), ``off`` (N, nq) =
    q_foot − q (wrapped on revolute joints; zero outside the family's joints) and ``branch``
    (N,) the nearest branch (the smallest pinned residual). Returns the number of evaluations
    of f it made (bounded: module docstring).
    """
    count = np.zeros(1, np.int64)
    for r in range(Q.shape[0]):
        d[r], branch[r] = relation_row(Q[r], code, lengths[0], lengths[1], lengths[2], ang, free, pin_idx, pin_val,
                                       pin_val.shape[0], revolute, iters, max_step, refine, off[r], count)
    return count[0]
