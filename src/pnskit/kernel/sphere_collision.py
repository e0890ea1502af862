"""Compiled collision checks of an arm made of spheres: obstacles (box, cylinder, sphere) and itself.

The arm's collision bodies are spheres fixed to its joints (a spherized URDF, as MotionBenchMaker's
and VAMP's models are); their world centres come from the forward kinematics of the chain
(:func:`joint_frames_into`, the recursion of :func:`~pnskit.kernel.chain.fk_core`). Signed distances
[m] (negative: penetration), exact for these shapes:

* sphere (c, r) – sphere (p, a): ``‖c − p‖ − r − a``;
* sphere – box (centre p, rotation R, half extents h): with ``l = Rᵀ(c − p)`` and
  ``e = |l| − h``, ``‖max(e, 0)‖ + min(max_i e_i, 0) − r``;
* sphere – cylinder (radius a, half length b, axis R e_z): with ``ρ = ‖(l_x, l_y)‖``,
  ``e = (ρ − a, |l_z| − b)``, the same formula.

A pair is *in collision* when its distance is below the clearance (coal's collision query with
``security_margin = clearance``, :meth:`pnskit.collision.CollisionModel.in_collision`).
:func:`state_valid` adds the joint limits and the floor on σ_min/σ_max of the chain's Jacobian
(:func:`_well_conditioned`, a Cholesky test on J Jᵀ, decides most states; the SVD the rest);
:func:`motion_valid` checks a straight joint segment at a resolution in one call, endpoint first,
then by bisection (the coarse samples first: a colliding segment is found early);
:func:`motion_valid_bounded` gives the same verdict evaluating fewer states (a checked state proves its
neighbours on the edge by bounds on how fast the distances and J can change).

Layouts (float64 unless said): ``spheres`` (G, 5) ``[joint, cx, cy, cz, r]``, the centre in the
frame of pinocchio joint ``joint`` (0: the world) — the arm's spheres, then the bounding spheres of
the broad phase; ``obstacles`` (O, 16) ``[kind, p (3), R (9, row-major), a, b, c]`` with kind 0 box
(a, b, c half extents), 1 cylinder (a radius, b half length), 2 sphere (a radius); ``pairs`` (P, 2)
int64: ``(i, j)`` two spheres, or ``(i, G + k)`` sphere i and obstacle k; ``groups`` (see
:func:`_collides`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .chain import fk_core, fk_into, sincos_into
from .linalg import cholesky_shifted_into, gram_into, singular_values_into

#: ``kind`` codes of the obstacle layout.
BOX, CYLINDER, SPHERE = 0, 1, 2


@njit(cache=True)
def joint_frames_into(q, chain, F):
    """World placement of every joint frame of the chain: ``F[k] = [R (9, row-major), p (3)]`` of
    pinocchio joint k (``F[0]``: the world, identity); ``F`` is (nj + 1, 12)."""
    nj = chain.shape[0] - 1
    for i in range(12):
        F[0, i] = 0.0
    F[0, 0] = 1.0
    F[0, 4] = 1.0
    F[0, 8] = 1.0
    for k in range(nj):
        c_ = chain[k]
        P = F[k]
        tx = c_[0]
        ty = c_[1]
        tz = c_[2]
        ox = P[9] + P[0] * tx + P[1] * ty + P[2] * tz
        oy = P[10] + P[3] * tx + P[4] * ty + P[5] * tz
        oz = P[11] + P[6] * tx + P[7] * ty + P[8] * tz
        col = int(c_[34])
        revolute = c_[33] == 0.0
        cc = math.cos(q[col]) if revolute else 1.0
        ss = math.sin(q[col]) if revolute else 0.0
        px = ox
        py = oy
        pz = oz
        if not revolute:
            ax = P[0] * c_[3] + P[1] * c_[4] + P[2] * c_[5]
            ay = P[3] * c_[3] + P[4] * c_[4] + P[5] * c_[5]
            az = P[6] * c_[3] + P[7] * c_[4] + P[8] * c_[5]
            px = ox + ax * q[col]
            py = oy + ay * q[col]
            pz = oz + az * q[col]
        N = F[k + 1]
        for r in range(3):
            for c in range(3):
                # M = P0 + cos q · P1 + sin q · P2 (revolute; P1 = P2 = 0 for a prismatic joint's rows)
                m0 = c_[6 + c] + cc * c_[15 + c] + ss * c_[24 + c]
                m1 = c_[9 + c] + cc * c_[18 + c] + ss * c_[27 + c]
                m2 = c_[12 + c] + cc * c_[21 + c] + ss * c_[30 + c]
                N[3 * r + c] = P[3 * r] * m0 + P[3 * r + 1] * m1 + P[3 * r + 2] * m2
        N[9] = px
        N[10] = py
        N[11] = pz


@njit(cache=True)
def sphere_centres_into(q, chain, spheres, F, C):
    """World centres ``C`` (S, 3) [m] of the spheres at ``q`` (``F``: the joint-frame buffer)."""
    joint_frames_into(q, chain, F)
    for s in range(spheres.shape[0]):
        P = F[int(spheres[s, 0])]
        x = spheres[s, 1]
        y = spheres[s, 2]
        z = spheres[s, 3]
        C[s, 0] = P[9] + P[0] * x + P[1] * y + P[2] * z
        C[s, 1] = P[10] + P[3] * x + P[4] * y + P[5] * z
        C[s, 2] = P[11] + P[6] * x + P[7] * y + P[8] * z


@njit(cache=True, inline="always")
def sphere_obstacle_distance(cx, cy, cz, r, obstacles, k):
    """Signed distance [m] from the sphere (c, r) to obstacle row ``k`` (module doc)."""
    dx = cx - obstacles[k, 1]
    dy = cy - obstacles[k, 2]
    dz = cz - obstacles[k, 3]
    kind = int(obstacles[k, 0])
    if kind == SPHERE:
        return math.sqrt(dx * dx + dy * dy + dz * dz) - r - obstacles[k, 13]
    lx = obstacles[k, 4] * dx + obstacles[k, 7] * dy + obstacles[k, 10] * dz  # Rᵀ (c − p)
    ly = obstacles[k, 5] * dx + obstacles[k, 8] * dy + obstacles[k, 11] * dz
    lz = obstacles[k, 6] * dx + obstacles[k, 9] * dy + obstacles[k, 12] * dz
    if kind == BOX:
        ex = abs(lx) - obstacles[k, 13]
        ey = abs(ly) - obstacles[k, 14]
        ez = abs(lz) - obstacles[k, 15]
        ox = max(ex, 0.0)
        oy = max(ey, 0.0)
        oz = max(ez, 0.0)
        return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(ex, max(ey, ez)), 0.0) - r
    er = math.sqrt(lx * lx + ly * ly) - obstacles[k, 13]
    ez = abs(lz) - obstacles[k, 14]
    orr = max(er, 0.0)
    oz = max(ez, 0.0)
    return math.sqrt(orr * orr + oz * oz) + min(max(er, ez), 0.0) - r


@njit(cache=True, inline="always")
def _pair_distance(C, geom, obstacles, i, j):
    G = geom.shape[0]
    if j >= G:
        return sphere_obstacle_distance(C[i, 0], C[i, 1], C[i, 2], geom[i, 4], obstacles, j - G)
    dx = C[i, 0] - C[j, 0]
    dy = C[i, 1] - C[j, 1]
    dz = C[i, 2] - C[j, 2]
    return math.sqrt(dx * dx + dy * dy + dz * dz) - geom[i, 4] - geom[j, 4]


@njit(cache=True)
def pair_distances_into(C, geom, obstacles, pairs, out):
    """Signed distance [m] of every pair at the centres ``C`` into ``out`` (P,) (``(i, j)``,
    ``j ≥ len(geom)``: obstacle ``j − len(geom)``)."""
    for k in range(pairs.shape[0]):
        out[k] = _pair_distance(C, geom, obstacles, pairs[k, 0], pairs[k, 1])


@njit(cache=True)
def _collides(C, geom, obstacles, pairs, groups, clearance):
    """Any pair closer than ``clearance``. Broad phase in two levels: group ``g`` = pairs
    ``groups[g, 0] : groups[g, 1]``, all inside the bounding pair ``(groups[g, 2], groups[g, 3])``
    (a sphere enclosing every sphere of a link, or the obstacle): a bound at ≥ clearance clears the
    group; within a link–link group (pairs sorted by their first sphere), sphere i against the other
    link's bound clears i's pairs. The obstacle groups come first (the likelier hits)."""
    G = geom.shape[0]
    for g in range(groups.shape[0]):
        bi = groups[g, 2]
        bj = groups[g, 3]
        if _pair_distance(C, geom, obstacles, bi, bj) >= clearance:
            continue
        k = groups[g, 0]
        end = groups[g, 1]
        if bj >= G:
            for kk in range(k, end):
                if _pair_distance(C, geom, obstacles, pairs[kk, 0], pairs[kk, 1]) < clearance:
                    return True
            continue
        while k < end:
            i = pairs[k, 0]
            e = k + 1
            while e < end and pairs[e, 0] == i:
                e += 1
            if _pair_distance(C, geom, obstacles, i, bj) < clearance:
                for kk in range(k, e):
                    if _pair_distance(C, geom, obstacles, i, pairs[kk, 1]) < clearance:
                        return True
            k = e
    return False


@njit(cache=True, inline="always")
def _well_conditioned(J, floor):
    """A sufficient test of σ_min/σ_max ≥ floor for a wide J (6 × m, m ≥ 6): with G = J Jᵀ,
    λ_max(G) ≤ ‖G‖_F (= √Σλ², ≤ tr G), so G − floor² ‖G‖_F I positive definite (its Cholesky
    factorisation succeeds) gives σ_min² = λ_min(G) > floor² ‖G‖_F ≥ floor² σ_max². False: undecided (the
    SVD decides). (With tr G in place of ‖G‖_F, twice as many of a timed trajectory's samples near its
    smallest ratio were left to the SVD.)"""
    n = J.shape[0]
    if J.shape[1] < n:
        return False
    G = np.empty((n, n))
    fro2 = gram_into(J, G)  # a sum of squares: ≥ 0 (NaN fails the test below)
    return cholesky_shifted_into(G, floor * floor * math.sqrt(fro2), G)


@njit(cache=True)
def well_conditioned(J, floor):
    """:func:`_well_conditioned` callable from Python (tests, warmup)."""
    return _well_conditioned(J, floor)


@njit(cache=True)
def _state_ok(q, lower, upper, chain, jchain, spheres, obstacles, pairs, groups, clearance, ratio_floor, F, C, J,
              pos, rot, sv, cq, sq):
    for i in range(q.shape[0]):
        if not (lower[i] <= q[i] <= upper[i]):  # also False for NaN
            return False
    sphere_centres_into(q, chain, spheres, F, C)
    if _collides(C, spheres, obstacles, pairs, groups, clearance):
        return False
    if ratio_floor > 0.0:
        sincos_into(q, sq, cq)  # fk_into without its two allocations
        fk_core(q, cq, sq, jchain, J, pos, rot)
        if _well_conditioned(J, ratio_floor):
            return True
        singular_values_into(J, sv)
        if sv[sv.shape[0] - 1] < ratio_floor * sv[0]:
            return False
    return True


@njit(cache=True)
def state_valid(q, lower, upper, chain, jchain, spheres, obstacles, pairs, groups, clearance, ratio_floor):
    """Inside ``[lower, upper]``, no pair closer than ``clearance`` [m] (sphere centres from the
    joint frames of ``chain``), σ_min/σ_max ≥ ``ratio_floor`` (0: not checked) of the 6 × m
    Jacobian (eq. 1) of ``jchain`` (the task frame's chain)."""
    m = q.shape[0]
    F = np.empty((chain.shape[0], 12))
    C = np.empty((spheres.shape[0], 3))
    J = np.empty((6, m))
    sv = np.empty(min(6, m))
    return _state_ok(q, lower, upper, chain, jchain, spheres, obstacles, pairs, groups, clearance, ratio_floor, F, C, J,
                     np.empty(3), np.empty((3, 3)), sv, np.empty(m), np.empty(m))


@njit(cache=True)
def states_valid(Q, lower, upper, chain, jchain, spheres, obstacles, pairs, groups, clearance, ratio_floor, out):
    """:func:`state_valid` per row of ``Q`` (N, m) into ``out`` (N,) bool."""
    m = Q.shape[1]
    F = np.empty((chain.shape[0], 12))
    C = np.empty((spheres.shape[0], 3))
    J = np.empty((6, m))
    sv = np.empty(min(6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    cq = np.empty(m)
    sq = np.empty(m)
    for n in range(Q.shape[0]):
        out[n] = _state_ok(Q[n], lower, upper, chain, jchain, spheres, obstacles, pairs, groups, clearance,
                           ratio_floor, F, C, J, pos, rot, sv, cq, sq)


@njit(cache=True)
def min_distances(Q, chain, spheres, obstacles, pairs, out):
    """Smallest signed pair distance [m] per row of ``Q`` into ``out`` (N,) (``inf`` without pairs)."""
    F = np.empty((chain.shape[0], 12))
    C = np.empty((spheres.shape[0], 3))
    d = np.empty(pairs.shape[0])
    for n in range(Q.shape[0]):
        sphere_centres_into(Q[n], chain, spheres, F, C)
        pair_distances_into(C, spheres, obstacles, pairs, d)
        best = np.inf
        for k in range(d.shape[0]):
            if d[k] < best:
                best = d[k]
        out[n] = best


@njit(cache=True)
def near_pairs(Q, chain, spheres, obstacles, pairs, threshold, out):
    """``out[n, k]``: pair k closer than ``threshold`` [m] at row n of ``Q`` ((N, P) bool)."""
    F = np.empty((chain.shape[0], 12))
    C = np.empty((spheres.shape[0], 3))
    for n in range(Q.shape[0]):
        sphere_centres_into(Q[n], chain, spheres, F, C)
        for k in range(pairs.shape[0]):
            out[n, k] = _pair_distance(C, spheres, obstacles, pairs[k, 0], pairs[k, 1]) < threshold


@njit(cache=True, inline="always")
def _sample_count(q0, q1, step):
    """``n = max(1, ⌈‖q1 − q0‖ / step⌉)``, the samples of the straight segment q0 → q1 at spacing ≤ ``step``;
    0 for a non-finite segment or a step that is not > 0 (no division by it)."""
    dist = 0.0
    for i in range(q0.shape[0]):
        dist += (q1[i] - q0[i]) ** 2
    dist = math.sqrt(dist)
    if not math.isfinite(dist) or not step > 0.0:
        return 0
    return max(1, int(math.ceil(dist / step)))


@njit(cache=True)
def motion_valid(q0, q1, step, lower, upper, chain, jchain, spheres, obstacles, pairs, groups, clearance, ratio_floor,
                 end_floor):
    """The straight segment q0 → q1 (q0 assumed valid, as OMPL's motion validators do): its
    ``n = ⌈‖q1 − q0‖ / step⌉`` samples ``q0 + (j/n)(q1 − q0)``, j = 1 … n, all valid
    (:func:`state_valid`; the endpoint at ``end_floor``, the others at ``ratio_floor``). Order:
    the endpoint, then j by bisection (odd multiples of the largest power of two first)."""
    m = q0.shape[0]
    n = _sample_count(q0, q1, step)
    if n == 0:
        return False
    F = np.empty((chain.shape[0], 12))
    C = np.empty((spheres.shape[0], 3))
    J = np.empty((6, m))
    sv = np.empty(min(6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    cq = np.empty(m)
    sq = np.empty(m)
    q = np.empty(m)
    if not _state_ok(q1, lower, upper, chain, jchain, spheres, obstacles, pairs, groups, clearance, end_floor, F, C,
                     J, pos, rot, sv, cq, sq):
        return False
    stride = 1
    while stride * 2 < n:
        stride *= 2
    while stride >= 1:
        j = stride
        while j < n:
            if (j // stride) % 2 == 1:
                t = j / n
                for i in range(m):
                    q[i] = q0[i] + t * (q1[i] - q0[i])
                if not _state_ok(q, lower, upper, chain, jchain, spheres, obstacles, pairs, groups, clearance,
                                 ratio_floor, F, C, J, pos, rot, sv, cq, sq):
                    return False
            j += stride
        stride //= 2
    return True


@njit(cache=True)
def _mark_near(C, geom, obstacles, pairs, order, groups, threshold, skip, near):
    """``near[order[k]] = True`` for every grouped pair k closer than ``threshold`` [m], with the broad
    phase of :func:`_collides` (a bound at ≥ threshold: every pair of its group is at ≥ threshold, since
    a sphere inside a bound is no closer to anything than the bound — the distances are 1-Lipschitz in
    the centre), except the pairs ``skip[p]``; returns how many."""
    G = geom.shape[0]
    count = 0
    for g in range(groups.shape[0]):
        bi = groups[g, 2]
        bj = groups[g, 3]
        if _pair_distance(C, geom, obstacles, bi, bj) >= threshold:
            continue
        k = groups[g, 0]
        end = groups[g, 1]
        if bj >= G:
            for kk in range(k, end):
                if not skip[order[kk]] and _pair_distance(C, geom, obstacles, pairs[kk, 0], pairs[kk, 1]) < threshold:
                    near[order[kk]] = True
                    count += 1
            continue
        while k < end:
            i = pairs[k, 0]
            e = k + 1
            while e < end and pairs[e, 0] == i:
                e += 1
            if _pair_distance(C, geom, obstacles, i, bj) < threshold:
                for kk in range(k, e):
                    if not skip[order[kk]] and _pair_distance(C, geom, obstacles, i, pairs[kk, 1]) < threshold:
                        near[order[kk]] = True
                        count += 1
            k = e
    return count


@njit(cache=True)
def screen_states(Q, lower, upper, chain, jchain, spheres, obstacles, pairs, order, groups, threshold, ratio_floor,
                  skip, code, near):
    """Per row n of ``Q`` (N, m): ``code[n]`` 1 outside ``[lower, upper]``, else 2 where σ_min/σ_max <
    ``ratio_floor`` (0: not checked; the test of :func:`state_valid`), else 0; and for a code-0 row
    ``near[n, p]`` (zeroed by the caller) for every pair p (``order``: the grouped rows' indices in the
    collision model's order) closer than ``threshold`` [m] — the pairs an exact check must decide —
    but those of ``skip`` (P,) bool (proven far from contact everywhere in the box)."""
    m = Q.shape[1]
    F = np.empty((chain.shape[0], 12))
    C = np.empty((spheres.shape[0], 3))
    J = np.empty((6, m))
    sv = np.empty(min(6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    for n in range(Q.shape[0]):
        q = Q[n]
        code[n] = 0
        for i in range(m):
            if not (lower[i] <= q[i] <= upper[i]):  # also for NaN
                code[n] = 1
                break
        if code[n] != 0:
            continue
        if ratio_floor > 0.0:
            fk_into(q, jchain, J, pos, rot)
            if not _well_conditioned(J, ratio_floor):
                singular_values_into(J, sv)
                if sv[sv.shape[0] - 1] < ratio_floor * sv[0]:
                    code[n] = 2
                    continue
        sphere_centres_into(q, chain, spheres, F, C)
        _mark_near(C, spheres, obstacles, pairs, order, groups, threshold, skip, near[n])


@njit(cache=True)
def min_ratio(Q, jchain, stride):
    """min over the rows of ``Q`` (N, m) of σ_min/σ_max of the task Jacobian of ``jchain``, equal to the
    minimum of every row's SVD ratio (to rounding) at a fraction of the cost: the SVD at every
    ``stride``-th row gives a bound b; a row that passes :func:`_well_conditioned` at b has a ratio > b
    (it cannot be the minimum), the others get their SVD (and lower b)."""
    N = Q.shape[0]
    m = Q.shape[1]
    J = np.empty((6, m))
    sv = np.empty(min(6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    best = np.inf
    last = sv.shape[0] - 1
    for n in range(0, N, stride):
        fk_into(Q[n], jchain, J, pos, rot)
        singular_values_into(J, sv)
        r = sv[last] / max(sv[0], 1e-300)
        if r < best:
            best = r
    if not best > 0.0:  # 0 (nothing is lower) or NaN
        return best
    for n in range(N):
        if n % stride == 0:
            continue
        fk_into(Q[n], jchain, J, pos, rot)
        if _well_conditioned(J, best):
            continue
        singular_values_into(J, sv)
        r = sv[last] / max(sv[0], 1e-300)
        if r < best:
            best = r
    return best


@njit(cache=True)
def pair_minima(Q, chain, spheres, obstacles, pairs, out):
    """``out[k]`` = the smallest signed distance [m] of pair k over the rows of ``Q`` (N, m)."""
    F = np.empty((chain.shape[0], 12))
    C = np.empty((spheres.shape[0], 3))
    for k in range(pairs.shape[0]):
        out[k] = np.inf
    for n in range(Q.shape[0]):
        sphere_centres_into(Q[n], chain, spheres, F, C)
        for k in range(pairs.shape[0]):
            d = _pair_distance(C, spheres, obstacles, pairs[k, 0], pairs[k, 1])
            if d < out[k]:
                out[k] = d


#: [m] Slack kept below every proven distance of :func:`motion_valid_bounded` (rounding of the distances,
#: ~1e-15 m, is far below it).
COVER_GUARD = 1e-9


@njit(cache=True)
def sphere_rates_into(chain, spheres, lower, upper, out):
    """``out[s, l − 1]`` (G, nj): a bound on ``|∂c_s/∂q|`` along pinocchio joint l's coordinate over the joint
    box — ``|c_s − o_l|`` for a revolute joint l that carries sphere s (its centre turns about l's axis
    through the origin o_l), 1 for a prismatic one, 0 for a joint not between the world and the sphere —
    with ``|c_s − o_l| ≤ |c_local| + Σ_{m = l+1 … K} (|t_m| + |q_m| if m is prismatic)`` (K: the sphere's
    joint, t_m: joint m's placement translation; as :func:`~pnskit.plan.sphere_model.out_of_reach`)."""
    nj = chain.shape[0] - 1
    for s in range(spheres.shape[0]):
        for j in range(nj):
            out[s, j] = 0.0
        K = int(spheres[s, 0])
        r = math.sqrt(spheres[s, 1] ** 2 + spheres[s, 2] ** 2 + spheres[s, 3] ** 2)
        for j in range(min(K, nj), 0, -1):
            row = chain[j - 1]
            prismatic = row[33] != 0.0
            out[s, j - 1] = 1.0 if prismatic else r
            col = int(row[34])
            r += math.sqrt(row[0] ** 2 + row[1] ** 2 + row[2] ** 2)
            if prismatic:
                r += max(abs(lower[col]), abs(upper[col]))


@njit(cache=True)
def jacobian_rates_into(jchain, lower, upper, out):
    """``out[i]`` (m,): a bound on ``‖∂J/∂q_i‖_F`` over the joint box for the 6 × m Jacobian of eq. (1) of
    ``jchain`` (columns ``[â_l × (p_E − o_l); â_l]`` revolute, ``[â_l; 0]`` prismatic). For joint k:
    a column l > k turns with joint k (revolute; a prismatic k translates it: no change), ``‖∂col_l‖² ≤
    |p_E − o_l|² + 1`` (1 for a prismatic l); a revolute column l ≤ k changes with p_E only,
    ``‖â_l × ∂p_E/∂q_k‖ ≤ |p_E − o_k|`` (1 for a prismatic k); ``|p_E − o_l|`` bounded as in
    :func:`sphere_rates_into`. Along a straight edge ``‖J(t) − J(t')‖₂ ≤ ‖·‖_F ≤ |t − t'| Σ_i |Δq_i| out[i]``."""
    nj = jchain.shape[0] - 1
    for i in range(out.shape[0]):
        out[i] = 0.0
    reach = np.empty(nj)  # reach[l - 1]: |p_E − o_l|
    f = jchain[nj]
    r = math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)
    for j in range(nj, 0, -1):
        row = jchain[j - 1]
        reach[j - 1] = r
        r += math.sqrt(row[0] ** 2 + row[1] ** 2 + row[2] ** 2)
        if row[33] != 0.0:
            col = int(row[34])
            r += max(abs(lower[col]), abs(upper[col]))
    for k in range(1, nj + 1):
        pk = jchain[k - 1, 33] != 0.0
        acc = 0.0
        for j in range(1, nj + 1):
            pj = jchain[j - 1, 33] != 0.0
            if j > k:
                if not pk:
                    acc += 1.0 if pj else reach[j - 1] ** 2 + 1.0
            elif not pj:
                acc += 1.0 if pk else reach[k - 1] ** 2
        out[int(jchain[k - 1, 34])] = math.sqrt(acc)


@njit(cache=True, inline="always")
def _pair_rate(VP, geom, i, j):
    """Bound on the rate [m per unit t] of pair (i, j)'s distance along the edge: sphere i's own for an
    obstacle; for two spheres the motion of the one on the later joint in the frame of the other's joint
    (a rigid motion of both changes no distance)."""
    G = geom.shape[0]
    if j >= G:
        return VP[i, 0]
    a = int(geom[i, 0])
    b = int(geom[j, 0])
    if a == b:
        return 0.0
    return VP[j, a] if a < b else VP[i, b]


@njit(cache=True, inline="always")
def _cover(slack, rate):
    s = slack - COVER_GUARD
    if not s > 0.0:
        return 0.0
    return s / rate if rate > 0.0 else np.inf


@njit(cache=True)
def _collision_cover(C, geom, obstacles, pairs, groups, clearance, VP):
    """:func:`_collides` that also proves a neighbourhood: −1 where a pair is closer than ``clearance``; else
    ρ ≥ 0 such that no pair comes closer than it within |t − t₀| ≤ ρ along the edge (each distance moves at
    most at its :func:`_pair_rate`; a bound cleared at t₀ clears its group as long as it stays clear)."""
    G = geom.shape[0]
    rho = np.inf
    for g in range(groups.shape[0]):
        bi = groups[g, 2]
        bj = groups[g, 3]
        d = _pair_distance(C, geom, obstacles, bi, bj) - clearance
        if d >= 0.0:
            rho = min(rho, _cover(d, _pair_rate(VP, geom, bi, bj)))
            continue
        k = groups[g, 0]
        end = groups[g, 1]
        if bj >= G:
            for kk in range(k, end):
                i = pairs[kk, 0]
                d = _pair_distance(C, geom, obstacles, i, pairs[kk, 1]) - clearance
                if d < 0.0:
                    return -1.0
                rho = min(rho, _cover(d, VP[i, 0]))
            continue
        while k < end:
            i = pairs[k, 0]
            e = k + 1
            while e < end and pairs[e, 0] == i:
                e += 1
            d = _pair_distance(C, geom, obstacles, i, bj) - clearance
            if d >= 0.0:
                rho = min(rho, _cover(d, _pair_rate(VP, geom, i, bj)))
            else:
                for kk in range(k, e):
                    j = pairs[kk, 1]
                    d = _pair_distance(C, geom, obstacles, i, j) - clearance
                    if d < 0.0:
                        return -1.0
                    rho = min(rho, _cover(d, _pair_rate(VP, geom, i, j)))
            k = e
    return rho


@njit(cache=True)
def _margin_holds(J, floor, extra, G):
    """σ_min(J) ≥ floor · σ_max(J) + extra, proven by a Cholesky factorisation of J Jᵀ − s I with
    s = (floor · ‖J Jᵀ‖_F^½ + extra)² (σ_max² ≤ ‖J Jᵀ‖_F; as :func:`_well_conditioned`, which is extra = 0);
    False: not proven. ``G``: an (n, n) buffer."""
    if J.shape[1] < J.shape[0]:
        return False
    root = floor * math.sqrt(math.sqrt(gram_into(J, G))) + extra
    return cholesky_shifted_into(G, root * root * (1.0 + 1e-12) + 1e-300, np.empty_like(G))


@njit(cache=True)
def _lambda_min_estimate(G, L, x, y):
    """An estimate (from above: 1/‖G⁻¹x‖ for a unit x) of λ_min(G), three steps of inverse iteration on
    the Cholesky factor ``L`` of G; a guess to try, proven or not by
    :func:`~pnskit.kernel.linalg.cholesky_shifted_into`."""
    n = G.shape[0]
    for i in range(n):
        x[i] = 1.0 if i % 2 == 0 else -1.0
    x /= math.sqrt(n)
    norm = 1.0
    for _ in range(3):
        for i in range(n):  # L y = x
            acc = x[i]
            for k in range(i):
                acc -= L[i, k] * y[k]
            y[i] = acc / L[i, i]
        for i in range(n - 1, -1, -1):  # Lᵀ x = y
            acc = y[i]
            for k in range(i + 1, n):
                acc -= L[k, i] * x[k]
            x[i] = acc / L[i, i]
        norm = 0.0
        for i in range(n):
            norm += x[i] * x[i]
        norm = math.sqrt(norm)
        if not norm > 0.0:
            return 0.0
        x /= norm
    return 1.0 / norm


@njit(cache=True, inline="always")
def _change(r, lin, lin2, quad):
    """The proven bound on ‖J(t) − J(t₀)‖₂ at r samples from t₀: the better of ``lin`` · r (the box's rates)
    and ``lin2`` · r + ``quad`` · r² (the rate at t₀ and its bounded change, :func:`_jacobian_speed`)."""
    return min(lin * r, lin2 * r + quad * r * r)


@njit(cache=True)
def _sigma_cover(J, floor, own, lin, lin2, quad, cap, sv, B):
    """−1 where σ_min/σ_max < ``own`` at this state (the Cholesky test, else the SVD, as :func:`_state_ok`); else
    r ≥ 0: σ_min/σ_max ≥ ``floor`` is proven at every state within r samples along the edge, from
    σ_min ≥ floor · σ_max + (1 + floor) · δ(r), δ(r) ≥ ‖J(t) − J(t₀)‖₂ (:func:`_change`, per sample; Weyl's
    inequality, :func:`motion_valid_bounded`). r ≤ ``cap``, largest first from an estimate of λ_min(J Jᵀ).
    ``B``: (3, 6, 6) buffers."""
    n = J.shape[0]
    r = 0
    if J.shape[1] >= n and cap >= 1 and lin > 0.0:
        G = B[0]
        Lf = B[1]
        fro2 = gram_into(J, G)
        if cholesky_shifted_into(G, 0.0, Lf):
            lam = _lambda_min_estimate(G, Lf, B[2, 0], B[2, 1])
            base = floor * math.sqrt(math.sqrt(fro2))
            c = (math.sqrt(0.98 * lam) - base) / (1.0 + floor)  # the δ the estimate would allow
            if c > 0.0:
                guess = c / lin
                den = lin2 + math.sqrt(lin2 * lin2 + 4.0 * quad * c)  # the root of quad r² + lin2 r = c
                if den > 0.0:
                    guess = max(guess, 2.0 * c / den)
                r = int(min(guess, float(cap)))
            while r >= 1:
                root = base + (1.0 + floor) * _change(float(r), lin, lin2, quad)
                if cholesky_shifted_into(G, root * root * (1.0 + 1e-12) + 1e-300, Lf):
                    break
                r //= 2
    if r >= 1 and own <= floor:
        return r
    if own > 0.0 and not _well_conditioned(J, own):
        singular_values_into(J, sv)
        if sv[sv.shape[0] - 1] < own * sv[0]:
            return -1
    return r


@njit(cache=True)
def _jacobian_speed(J, jchain, q0, q1):
    """A bound [per unit t] on ‖dJ/dt‖_F at this state along q0 → q1 (Δq = q1 − q0), from J itself: column l
    changes by ``dcol_l/dt = ω_l × col_l + [â_l × v_l; 0]`` (revolute l; prismatic: the first term), ω_l =
    Σ_{revolute k < l} Δq_k â_k the rotation of the joints before l, v_l = Σ_{k ≥ l} Δq_k ∂_k p_E the motion
    of p_E by l and the joints after (J's linear columns), so ‖dJ/dt‖_F² ≤ Σ_l (|ω_l| |col_l| + |v_l|)²."""
    nj = jchain.shape[0] - 1
    wx = 0.0
    wy = 0.0
    wz = 0.0
    vx = 0.0
    vy = 0.0
    vz = 0.0
    for k in range(nj):  # v_1: every joint's share of p_E's motion
        col = int(jchain[k, 34])
        d = q1[col] - q0[col]
        vx += d * J[0, col]
        vy += d * J[1, col]
        vz += d * J[2, col]
    acc = 0.0
    for k in range(nj):
        col = int(jchain[k, 34])
        d = q1[col] - q0[col]
        c2 = 0.0
        for i in range(6):
            c2 += J[i, col] * J[i, col]
        a = math.sqrt((wx * wx + wy * wy + wz * wz) * c2)
        if jchain[k, 33] == 0.0:
            a += math.sqrt(vx * vx + vy * vy + vz * vz)
            wx += d * J[3, col]
            wy += d * J[4, col]
            wz += d * J[5, col]
        acc += a * a
        vx -= d * J[0, col]  # v_{l+1}
        vy -= d * J[1, col]
        vz -= d * J[2, col]
    return math.sqrt(acc)


@njit(cache=True)
def _jacobian_curvature(jchain, lower, upper, q0, q1):
    """A bound [per unit t²] on how fast :func:`_jacobian_speed`'s bound can grow along the edge: each term
    ``|ω_l| |col_l| + |v_l|`` changes at most at S² (3 C + 2 R') (S = Σ|Δq_i|, R ≥ |p_E − o_l| over the box as
    in :func:`jacobian_rates_into`, C = √(R² + 1) ≥ |col_l|, R' = max(R, 1) ≥ |∂_k p_E|; |dω_l/dt| ≤ S²,
    |dcol_l/dt| ≤ S C + S R', |dv_l/dt| ≤ S (S C + S R')), and the root of their squares' sum by √nj that."""
    nj = jchain.shape[0] - 1
    f = jchain[nj]
    r = math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)
    for j in range(nj, 0, -1):
        row = jchain[j - 1]
        if j > 1:
            r += math.sqrt(row[0] ** 2 + row[1] ** 2 + row[2] ** 2)
        if row[33] != 0.0:
            col = int(row[34])
            r += max(abs(lower[col]), abs(upper[col]))
    S = 0.0
    for i in range(q0.shape[0]):
        S += abs(q1[i] - q0[i])
    return math.sqrt(nj) * S * S * (3.0 * math.sqrt(r * r + 1.0) + 2.0 * max(r, 1.0))


@njit(cache=True)
def _edge_rates_into(q0, q1, chain, rates, jrates, VP):
    """``VP[s, a]`` = Σ_{l > a} |Δq_l| rates[s, l − 1] (sphere s's rate per unit t beyond joint a, for
    :func:`_pair_rate`) along q0 → q1; returns the Jacobian's rate Σ_i |Δq_i| jrates[i]."""
    nj = chain.shape[0] - 1
    for s in range(VP.shape[0]):
        acc = 0.0
        VP[s, nj] = 0.0
        for j in range(nj, 0, -1):
            col = int(chain[j - 1, 34])
            acc += abs(q1[col] - q0[col]) * rates[s, j - 1]
            VP[s, j - 1] = acc
    L = 0.0
    for i in range(q0.shape[0]):
        L += abs(q1[i] - q0[i]) * jrates[i]
    return L


@njit(cache=True)
def _inside(q0, q1, lower, upper):
    """Both ends inside the box by 1e-12 (the straight segment's rounded samples then are too)."""
    for i in range(q0.shape[0]):
        lo = lower[i] + 1e-12
        up = upper[i] - 1e-12
        if not (lo <= q0[i] <= up and lo <= q1[i] <= up):
            return False
    return True


@njit(cache=True, inline="always")
def _mark(flags, j, r, n):
    for jj in range(max(1, j - r), min(n, j + r) + 1):
        flags[jj] = True


@njit(cache=True)
def motion_valid_bounded(q0, q1, step, lower, upper, chain, jchain, spheres, obstacles, pairs, groups, clearance,
                         ratio_floor, end_floor, rates, jrates):
    """:func:`motion_valid`'s verdict (the same samples, the same tests) with fewer states evaluated: a state
    checked at t₀ also proves the samples within a radius of it, by the rates of :func:`sphere_rates_into`
    (``rates`` (G, nj)) and :func:`jacobian_rates_into` (``jrates`` (m,)) along this edge —

    * collision: every pair distance d(t) ≥ d(t₀) − ρ_pair |t − t₀| (1-Lipschitz in the centres), so the
      samples with |t − t₀| ≤ min (d − clearance)/ρ_pair are clear (:func:`_collision_cover`);
    * conditioning: ``‖J(t) − J(t₀)‖₂ ≤ L |t − t₀|`` with ``L = Σ_i |Δq_i| jrates[i]``, and by Weyl's
      inequality σ_min(t) ≥ σ_min(t₀) − L|t − t₀|, σ_max(t) ≤ σ_max(t₀) + L|t − t₀|: a state with
      σ_min ≥ f σ_max + (1 + f) L r (:func:`_sigma_cover`) proves the ratio ≥ f within |t − t₀| ≤ r;

    a sample proven both ways is not evaluated (nor one proven clear by its collision part). The limits: a
    straight segment between two states inside the box stays inside (the proofs hold in the box; an end
    within 1e-12 of the box's faces turns the proofs off). Order as :func:`motion_valid`: the endpoint,
    then bisection."""
    m = q0.shape[0]
    n = _sample_count(q0, q1, step)
    if n == 0:
        return False
    F = np.empty((chain.shape[0], 12))
    C = np.empty((spheres.shape[0], 3))
    J = np.empty((6, m))
    B = np.empty((3, 6, 6))
    sv = np.empty(min(6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    cq = np.empty(m)
    sq = np.empty(m)
    q = np.empty(m)
    VP = np.empty((spheres.shape[0], chain.shape[0]))
    per_sample = _edge_rates_into(q0, q1, chain, rates, jrates, VP) / n
    quad = 0.5 * _jacobian_curvature(jchain, lower, upper, q0, q1) / (n * n)
    cap = n if _inside(q0, q1, lower, upper) else 0
    clear = np.zeros(n + 1, dtype=np.bool_)  # proven collision-free
    cond = np.zeros(n + 1, dtype=np.bool_)  # proven conditioned at ratio_floor
    if not ratio_floor > 0.0:
        cond[:] = True
    stride = 1
    while stride * 2 < n:
        stride *= 2
    j = n
    while stride >= 1:
        if not (clear[j] and cond[j]):
            t = j / n
            for i in range(m):
                q[i] = q1[i] if j == n else q0[i] + t * (q1[i] - q0[i])
                if not (lower[i] <= q[i] <= upper[i]):  # also False for NaN
                    return False
            if not clear[j]:
                sphere_centres_into(q, chain, spheres, F, C)
                rho = _collision_cover(C, spheres, obstacles, pairs, groups, clearance, VP)
                if rho < 0.0:
                    return False
                _mark(clear, j, int(min(rho, 2.0) * n) if cap else 0, n)
            own = end_floor if j == n else ratio_floor
            if not cond[j] or (j == n and own > 0.0):
                sincos_into(q, sq, cq)
                fk_core(q, cq, sq, jchain, J, pos, rot)
                lin2 = _jacobian_speed(J, jchain, q0, q1) / n
                r = _sigma_cover(J, ratio_floor, own, per_sample, lin2, quad, cap, sv, B)
                if r < 0:
                    return False
                if ratio_floor > 0.0:
                    _mark(cond, j, r, n)
        # the next sample in bisection order: the odd multiples of the stride
        j = stride if j == n else j + 2 * stride
        while j >= n and stride >= 1:
            stride //= 2
            j = stride
    return True
