"""Distance to a numerically mapped singular family (eqs. 9–10): projection onto σ_min(J) = 0, compiled.

A family of a :class:`~pnskit.singularity.singular_map.SingularMap` pins some joints P to values
v (one value set per branch) and ties its *related* joints R by the rank condition
σ_min(J(q)) = 0 (J of the mapped, possibly reduced, chain; flat layout of :mod:`.chain`). The
foot point of a configuration q on a branch (:func:`rank_distance_into`):

1. **snap** the pins, q_P ← v (wrapped residuals: exact, eq. 9 per pinned joint);
2. **Gauss–Newton onto the rank condition**, moving R only. With J = U Σ Vᵀ (:func:`.linalg.svd_into`),
   k = min(6, n) − 1, u = U[:, k] and W = V[:, k:] (the right vectors of σ_min and of the
   null space of a wide J), F = WᵀJᵀu = (σ_min, 0, …) and D = ∂F/∂q_R has rows
   D_jr = uᵀ(∂J/∂q_r)w_j (:func:`.jacobian_derivative.bilinear_dj_into`). The step is the
   minimum-norm δq_R = −D⁺F truncated to the ``codim`` largest singular directions of D
   (the family's codimension within its pinned slice) and to those above 10⁻⁸ of the largest;
   at most ``max_step`` rad, at most ``iters`` steps. Success once σ_min ≤ 10⁻¹² σ_max (or
   ≤ 10⁻¹⁰ σ_max after the last step); failure when the first step alone is longer than
   ``bail`` [rad] (no foot point within reach), when σ_min/σ_max has not halved over 4 steps
   (stagnation: no zero nearby) or when D vanishes; a step below 10⁻¹⁰ rad ends it too
   (success iff σ_min ≤ 10⁻¹⁰ σ_max there);
3. **tangent corrections** (≤ ``refine``, one J + SVD each): with o = wrap(q_R − X_R) the
   offset from the iterate X, its tangential part t = o − N Nᵀo (N: the same ``codim`` normal
   directions of D as the step) plus the normal step of 2 — a Gauss–Newton step of the
   nearest-point problem, toward the nearest point of the family's linearisation at X
   (Aitken-damped where the iterates alternate; ``_refine``), ≤ ``max_step``; until
   ‖t‖ ≤ ``tangent_tol`` [rad] on the family. The nearest iterate that lies on the family
   (σ_min ≤ 10⁻¹² σ_max; the last one is brought back onto it by step 2) is the foot point.
   There the offset is normal to the family, the first-order condition of a nearest point:
   d = ‖wrap(q_foot − q)‖ is the distance to a locally nearest point (an upper bound of the
   global one) and d_S of eq. (10) is −∇d.

Steps 1–2 are the rules of the NumPy implementation (``_Kin.newton``, ``_min_norm_step``,
``MapFamily._onto``); step 3 replaces its corrections (a tangent step, then step 2 to
convergence, ~3 SVDs each, kept while the distance decreased) by the one-SVD steps above, and
its tangent plane removes only the ``codim`` normal directions that the step uses (NumPy removed
every row of D, so where the second row of a 7-joint arm's D is nearly but not exactly
dependent it also froze a tangent direction of the family). Measured against the NumPy
implementation: never farther by more than 3.3e-9 rad, nearer where its corrections stopped
early (up to 0.013 rad on xArm7).

**Several starts.** A projection from q alone finds *a* locally nearest point, and where the family folds
it can be far from the nearest one: on Z1 (its map's F2, a closed-form condition in three joints) the
projection from q reported 0.60–0.69 rad along an approach whose nearest point was 0.18–0.40 rad away,
until it jumped to the near part at 1.3 rad/s, too fast for the braking rows (d fell to 0.061 rad < 0.9
d_circ). Its first step was no better a guide: the first-order distance σ_min / ‖∇_R σ_min‖ exceeded the
true one up to 6× on Z1 and 16× on UR5 (seeded configurations within 0.5 rad). So with ``seed_radius`` ρ
> 0 every branch also looks from the 2R starts q ± ρ e_r (e_r the related joints' axes), each at the cost
of one evaluation: its first-order foot point (one uncapped Gauss–Newton step from the start). The
``SEED_PROJECTIONS`` starts whose first-order feet are nearest to q — among those nearer than
``SEED_GATE`` × the nearest distance so far and than twice the radius — are projected in full (the
tangent corrections aim at q), and the nearest foot point of all is kept: still an upper bound of the
true distance (every foot point is singular), never above the single start's, and a function of q alone.
Measured on seeded configurations 0.05–0.6 rad from members of the Z1, UR5, Panda and xArm7 maps whose
nearest singular point (a dense multi-start search) is within 0.27 rad: the single start reported > 0.3
rad (outside the avoidance zone) on 10 of 976, this search on 1 (xArm7)
(``benchmarks/bench_map_starts.py``). Z1's approach tasks (the one above and the 24 of ``approach_tasks``
seeds 0–7) keep d ≥ d_circ. The search costs the control loop's query about 30–40 µs more at its median
and 60–100 µs at its p99 (measured along the approach tasks' ticks: xArm7 F1 45 → 85 µs, Panda F1 39 → 70
µs at the median, from q alone → with the other starts). A pick whose Gauss–Newton foot point (before the
corrections) is not nearer than ``SEED_KEEP`` = 1.05 × the nearest distance so far is dropped there
(measured, not a bound): of the 871 picks of that measurement and of the Panda's and xArm7's approach
tasks, every one that ended nearer than the nearest so far was nearer already there (≤ 0.92 ×; the
corrections then gained up to 0.3 ×), while 90 % of the others were at ≥ 1.002 × and their corrections,
up to 13 evaluations, led back to the same point or to a farther one. Dropping them changed no distance
of the measurement by more than 6.1e-10 rad (nor its misses, 1 of 976).

**Tracking.** The control loop's query (:func:`tracked_distance_into`) is asked at a configuration a
control period from the last one, and repeats there what the last query did. It carries over, per branch,
the foot point X⁻ found for a q⁻: where ‖q − q⁻‖ ≤ ``TRACK_REACH`` the branch's projection starts at
q + wrap(X⁻ − q⁻) (that offset carried to q, on the family to second order), the tangent corrections
follow as above, and of the 2R + 1 starts (the 2R others and q itself) ``TRACK_SCREENS`` are screened a
query, the next ones in a rotation, picks projected as above (a start whose pick was projected for nothing,
not nearer, is left out of the rotation until q has moved ``FUTILE_REACH`` from where it was: the rotation
came back to such starts every few steps and paid a projection for nothing again). The nearest foot point of
each branch visited is carried on with its q; a run starts from nothing
(:meth:`pnskit.avoidance.SingularityDistance.forget`), and a branch with nothing within reach is
projected from q alone. Every answer is still the distance to a foot point on the family, an upper bound
of the true one; a nearer part that only another start reaches is found within ⌈(2R + 1) /
TRACK_SCREENS⌉ queries of the rotation instead of at once (or, where its start was projected for nothing
just before, once q has moved FUTILE_REACH), and kept from then on where the query from q
alone loses it again. Measured along seeded approach runs against :func:`rank_distance_into` on the same
configurations (cost, and where and how long the answers differ): ``benchmarks/bench_map_tracking.py``,
its table in the README.

Cost is bounded: per projection and branch at most 2 (iters + 1) + refine evaluations of J + SVD (in
practice 3–12). Per query (the count :func:`rank_distance_into` returns), p50 / p90 / max: on the
measurement's 1 800 configurations (radius 0.35) 14 / 21 / 47 (14 / 22 / 61 before picks were
dropped); along the Panda's two approach tasks of ``approach_tasks(seed=0)`` (every 5th of 6 000 ticks,
radius 0.5) its F1 (2 branches, 4 related joints) 15 / 24 / 33 (15 / 28 / 47 before), F2 11 / 11 / 13,
along the xArm7's its F1 (5 related joints) 18 / 19 / 21 (both unchanged; of the xArm7's 18 the
screening's 2R = 10, no start picked). An evaluation by the SVD of J costs ≈ 4–5 µs, 3.5 µs of it the SVD;
on 6- and 7-joint chains one where σ_min ≥ GRAM_RATIO σ_max is made from J Jᵀ instead (:func:`_gram_newton`,
≈ 2.4 µs, the same step to 10⁻⁸ relative): 72 % of the xArm7's evaluations along its approach tasks,
63 % and 56 % of the Panda's F1 and F2 (the screening's almost all; the ones that decide convergence stay
the SVD's), and the xArm7's F1 query fell from 87 to 70 µs at its median. On the 1 800 configurations of
the measurement the misses and the evaluation counts are unchanged; 1 081 distances moved, all but two by
≤ 2e-12 rad, one (xArm7) by 3.0e-11 rad and one (Panda F1) by 3.4e-7 rad. Branches are visited by
increasing pinned residual (a lower bound of their distance) and skipped once it reaches the
nearest distance found so far or the row's ``radius``; the first step's bail at
2 · min(best, radius) ends hopeless branches after one SVD; the other starts add 2R evaluations
and ``SEED_PROJECTIONS`` projections per branch. The SVD of J (n ≥ 6) is :func:`.linalg.svd6_into`:
:func:`.linalg.svd_into`'s numbers bit for bit, without allocation and only the columns V[:, k:]
that step 2 reads; a picked start's projection reuses its screening evaluation (the same point),
and the polish after the corrections the last correction's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .batch import gram_extremes
from .buffers import matrix_at, vector_at
from .chain import fk_into
from .jacobian_derivative import bilinear_dj_into
from .linalg import cholesky_shifted_into, cholesky_solve_into, gram_into, svd6_into, svd6_workspace, svd_into
from .relations import wrap

#: Of the other starts, those whose first-order foot is nearer than this × the nearest distance so far ...
SEED_GATE = 0.95
#: ... are projected, the nearest this many of them.
SEED_PROJECTIONS = 2
#: ... and a pick is dropped before its tangent corrections where its Gauss–Newton foot point is not nearer
#: than this × the nearest distance so far (module docstring, "Several starts": measured, not a bound).
SEED_KEEP = 1.05
#: The tracked query (:func:`tracked_distance_into`) carries a foot point over from a query at most this far
#: from q [rad] (a control period's motion is ≤ 3 mrad at 1 kHz on the arms here; farther: a query from q alone) ...
TRACK_REACH = 0.05
#: ... and screens this many of the 2R + 1 starts per query, in rotation (module docstring, "Tracking"); a start
#: whose pick was projected for nothing is not screened again until q has moved this far [rad].
TRACK_SCREENS = 2
FUTILE_REACH = 0.01
#: Directions of D whose singular value is below this fraction of the largest are dropped (rounding).
STEP_RCOND = 1e-8
#: Gauss–Newton succeeds once σ_min ≤ this · σ_max ...
RATIO_STOP = 1e-12
#: ... and a foot point counts as singular when σ_min ≤ this · σ_max (``FOOT_RATIO``).
RATIO_OK = 1e-10
#: A Gauss–Newton step shorter than this [rad] ends the iteration (converged, or stuck at a
#: non-zero stationary point of σ_min, which the old stagnation test caught 1–3 steps later).
STATIONARY_STEP = 1e-10
#: An evaluation on a 6- or 7-joint chain is first made from G = J Jᵀ (:func:`_gram_newton`) and kept where
#: σ_min ≥ this · σ_max (there G's accuracy suffices); nearer the family the SVD of J makes it.
GRAM_RATIO = 1e-6
#: The Gram evaluation's inverse iteration stops once its unit iterate moves by at most this (max-norm) ...
GRAM_TOL = 1e-10
#: ... and gives way to the SVD after this many iterations. Its shift is λ_min(G) less this × tr G (λ_min by
#: Laguerre's method, a lower bound; the gap keeps G − shift positive definite despite rounding).
GRAM_ITERS = 8
GRAM_SHIFT_GAP = 1e-10


@njit(cache=True)
def _newton(P, chain, rev, rel, codim, ws):
    """One evaluation of the rank condition at the mapped configuration ``P`` (module docstring,
    step 2): writes the truncated minimum-norm step into ``step`` (R,) and leaves the SVD of D
    in Ud, sd, Vd (for the tangent plane); returns (σ_min, σ_max, number of kept directions).
    Counts itself in ``count[0]``. On a 6- or 7-joint chain from J Jᵀ where σ_min ≥ GRAM_RATIO σ_max
    (:func:`_gram_newton`), else from the SVD of J."""
    ws[14][0] += 1
    n = P.shape[0]
    fk_into(P, chain, ws[0], ws[1], ws[2])
    if n == 6 or n == 7:
        ok, smin, smax, kept = _gram_newton(rel, codim, rev, ws, ws[16])
        if ok:
            return smin, smax, kept
    return _svd_newton(rel, codim, rev, ws)


@njit(cache=True)
def _svd_newton(rel, codim, rev, ws):
    """:func:`_newton` at the J in ``ws`` from its SVD (:func:`.linalg.svd6_into`, n ≥ 6, or
    :func:`.linalg.svd_into`)."""
    J, pos, rot, U, s, V, ucol, wcol, G, D, Ud, sd, Vd, step, count, sws, gws = ws
    n = J.shape[1]
    k = min(6, n) - 1
    if n >= 6:
        svd6_into(J, k, sws, U, s, V)  # svd_into's numbers; only the columns V[:, k:] are read below
    else:
        svd_into(J, True, U, s, V)
    m = n - k
    nr = rel.shape[0]
    for i in range(6):
        ucol[i] = U[i, k]
    for j in range(m):
        for i in range(n):
            wcol[i] = V[i, k + j]
        bilinear_dj_into(J, ucol, wcol, rev, G)
        for r in range(nr):
            D[j, r] = G[rel[r]]
    smin = s[k]
    return smin, s[0], _truncated_step(D, m, nr, codim, smin, Ud, sd, Vd, step)


@njit(cache=True)
def _truncated_step(D, m, nr, codim, smin, Ud, sd, Vd, step):
    """The step −D⁺F of step 2 into ``step`` along D's kept normal directions (:func:`_normal_directions`,
    whose SVD of D stays in Ud, sd, Vd; ``nr`` related joints); returns how many were kept."""
    kept = _normal_directions(D, m, codim, Ud, sd, Vd)
    for r in range(nr):
        step[r] = 0.0
    for i in range(kept):
        # −D⁺F along the kept directions: F = (σ_min, 0, …), so only Ud[0, i] enters
        c = Ud[0, i] * smin / sd[i]
        for r in range(nr):
            step[r] -= Vd[r, i] * c
    return kept


@njit(cache=True)
def _gram_workspace(n):
    """Scratch of :func:`_gram_newton`: G and its shifted and plain Cholesky factors (6 × 6), the
    iterates (6,) and the null vector (n,), views of one buffer."""
    f = np.zeros(108 + 12 + n)
    G, o = matrix_at(f, 0, 6, 6)
    L, o = matrix_at(f, o, 6, 6)
    M, o = matrix_at(f, o, 6, 6)
    x, o = vector_at(f, o, 6)
    y, o = vector_at(f, o, 6)
    e, o = vector_at(f, o, n)
    return G, L, M, x, y, e


@njit(cache=True)
def _inverse_iteration(L, U, k, x, y):
    """u into ``x``: inverse iteration with the factor ``L`` (L Lᵀ = G − shift I) from ``U[:, k]``
    ((1, …, 1)/√6 if zero), until the unit iterate moves by ≤ GRAM_TOL (max-norm, sign aligned);
    whether that happened within GRAM_ITERS. ``y``: scratch."""
    nrm = 0.0
    for i in range(6):
        x[i] = U[i, k]
        nrm += x[i] * x[i]
    if not 0.0 < nrm < math.inf:
        for i in range(6):
            x[i] = 1.0
        nrm = 6.0
    nrm = math.sqrt(nrm)
    for i in range(6):
        x[i] /= nrm
    for _it in range(GRAM_ITERS):
        cholesky_solve_into(L, x, y)
        ny = 0.0
        dot = 0.0
        for i in range(6):
            ny += y[i] * y[i]
            dot += y[i] * x[i]
        ny = math.sqrt(ny)
        if not 0.0 < ny < math.inf:
            return False
        sign = 1.0 if dot >= 0.0 else -1.0
        change = 0.0
        for i in range(6):
            yi = sign * y[i] / ny
            change = max(change, abs(yi - x[i]))
            x[i] = yi
        if change <= GRAM_TOL:
            return True
    return False


@njit(cache=True)
def _null_vector(J, M, V, e, y):
    """The null vector of a 6 × 7 J into ``e``: the null projector's column j, (I − Zᵀ Z) e_j with
    Z = M⁻¹J (M Mᵀ = J Jᵀ), at the j of its largest diagonal entry 1 − ‖Z_j‖² (≥ 1/7: the projector's
    trace is 1), then once more for the rounding, normalised; whether it is (false where rounding left
    that entry ≤ 0.1 or a norm not positive: the SVD serves). Z is kept in ``V``'s first 6 rows
    (scratch); ``y`` (6,): scratch."""
    n = J.shape[1]
    jbest = 0
    dbest = -1.0
    for c in range(n):
        acc = 0.0
        for i in range(6):
            z = J[i, c]
            for kk in range(i):
                z -= M[i, kk] * V[kk, c]
            z /= M[i, i]
            V[i, c] = z
            acc += z * z
        if 1.0 - acc > dbest:
            dbest = 1.0 - acc
            jbest = c
    if not dbest > 0.1:
        return False
    for c in range(n):
        e[c] = 0.0
    e[jbest] = 1.0
    for _rep in range(2):
        for i in range(6):
            acc = 0.0
            for c in range(n):
                acc += V[i, c] * e[c]
            y[i] = acc
        ne = 0.0
        for c in range(n):
            acc = 0.0
            for i in range(6):
                acc += V[i, c] * y[i]
            e[c] -= acc
            ne += e[c] * e[c]
        ne = math.sqrt(ne)
        if not 0.0 < ne < math.inf:
            return False
        for c in range(n):
            e[c] /= ne
    return True


@njit(cache=True)
def _gram_newton(rel, codim, rev, ws, gws):
    """:func:`_newton` at the J in ``ws`` (6 × n, n = 6 or 7) without its SVD; returns (ok, σ_min,
    σ_max, kept directions), ``ok`` false (and nothing written but scratch) where σ_min < GRAM_RATIO
    σ_max or G = J Jᵀ does not serve (then the SVD does).

    λ_min and λ_max of G by Laguerre's method on its tridiagonal form (:func:`.batch.gram_extremes`);
    u (J's left vector of σ_min) by inverse iteration on G − (λ_min − GRAM_SHIFT_GAP tr G) I from
    ``U[:, k]`` (the previous evaluation's, of the same query row; (1, …, 1)/√6 for its first: the
    shift makes the iteration's ratio ≈ 10⁻¹⁰ tr G / λ₂, so it ends in 1–3 iterations, once the
    iterate moves by ≤ GRAM_TOL; ``U[:, k]`` becomes u);
    σ_min = ‖Jᵀu‖ and v = Jᵀu/σ_min (the SVD's v); σ_max = √λ_max; on a 7-joint chain the null
    vector w = (I − J⁺J) e_j, j the largest diagonal entry of that projector (≥ 1/7), from the
    Cholesky factor of G, twice. D, its normal directions and the step are then :func:`_newton`'s:
    none depends on the vectors' signs.

    Why G suffices there: its λ_min has an absolute error ≈ ε λ_max, which near the family
    (σ_min → 0) is the SVD's whole relative accuracy, but u's error is ≈ ε λ_max / λ₂ and σ_min =
    ‖Jᵀu‖ is second order in it; measured at seeded points of the Z1, UR5, Panda and xArm7 maps
    the steps agree with the SVD's to 7e-9 relative, σ_min and σ_max to 4e-11
    (``tests/test_rank_projection.py`` checks them against numpy's SVD and central differences).
    At ≈ 2.4 µs on the xArm7 against ≈ 4.3 µs (the SVD of J is ≈ 3.5 µs of it), every evaluation
    away from the family is cheaper; the ones that decide convergence (σ_min ≤ RATIO_STOP σ_max)
    are the SVD's."""
    J = ws[0]
    U = ws[3]
    ucol = ws[6]
    wcol = ws[7]
    G_dj = ws[8]
    D = ws[9]
    Ud = ws[10]
    sd = ws[11]
    Vd = ws[12]
    step = ws[13]
    V = ws[5]
    G, L, M, x, y, e = gws
    n = J.shape[1]
    gram_into(J, G)
    lam_min, lam_max, tr, ok = gram_extremes(G, L, y, 12, 1e-14)  # L, y: scratch here
    if not ok or not lam_max > 0.0 or not lam_min >= GRAM_RATIO * GRAM_RATIO * lam_max:
        return False, 0.0, 0.0, 0  # (also NaN, and a J that is zero or overflowed: √, ÷ below need λ_max > 0)
    shift = lam_min - GRAM_SHIFT_GAP * tr
    if not shift > 0.0:
        shift = 0.0
    if not cholesky_shifted_into(G, shift, L):
        return False, 0.0, 0.0, 0
    k = 5
    if not _inverse_iteration(L, U, k, x, y):
        return False, 0.0, 0.0, 0
    smin2 = 0.0
    for c in range(n):
        acc = 0.0
        for r in range(6):
            acc += J[r, c] * x[r]
        wcol[c] = acc
        smin2 += acc * acc
    smin = math.sqrt(smin2)
    smax = math.sqrt(lam_max)
    if not smin >= GRAM_RATIO * smax:
        return False, 0.0, 0.0, 0
    m = n - k
    if m == 2 and not cholesky_shifted_into(G, 0.0, M):
        return False, 0.0, 0.0, 0
    for c in range(n):
        wcol[c] /= smin
    for i in range(6):
        ucol[i] = x[i]
        U[i, k] = x[i]  # the next evaluation's start
    nr = rel.shape[0]
    bilinear_dj_into(J, ucol, wcol, rev, G_dj)
    for r in range(nr):
        D[0, r] = G_dj[rel[r]]
    if m == 2:
        if not _null_vector(J, M, V, e, y):
            return False, 0.0, 0.0, 0
        bilinear_dj_into(J, ucol, e, rev, G_dj)
        for r in range(nr):
            D[1, r] = G_dj[rel[r]]
    return True, smin, smax, _truncated_step(D, m, nr, codim, smin, Ud, sd, Vd, step)


@njit(cache=True)
def _normal_directions(D, m, codim, Ud, sd, Vd):
    """The SVD D = Ud diag(sd) Vdᵀ of the m × R derivative, truncated: returns how many leading
    directions the step keeps (≤ ``codim``, singular values > STEP_RCOND of the largest).

    m = 1 (6-joint arms) and m = 2 (7-joint arms) in closed form, the 2 × 2 Gram matrix as the
    NumPy ``_min_norm_step`` did; larger m by :func:`.linalg.svd_into`."""
    nr = D.shape[1]
    if m == 1:
        n2 = 0.0
        for r in range(nr):
            n2 += D[0, r] * D[0, r]
        if not n2 > 0.0:
            return 0
        sd[0] = math.sqrt(n2)
        Ud[0, 0] = 1.0
        for r in range(nr):
            Vd[r, 0] = D[0, r] / sd[0]
        return 1
    if m == 2:
        a = 0.0
        b = 0.0
        c = 0.0
        for r in range(nr):
            a += D[0, r] * D[0, r]
            b += D[0, r] * D[1, r]
            c += D[1, r] * D[1, r]
        h = 0.5 * (a + c)
        rad = math.hypot(0.5 * (a - c), b)
        lam1 = h + rad
        lam2 = h - rad
        if not lam1 > 0.0:
            return 0
        # eigenvector of lam1: (b, lam1 − a) or (lam1 − c, b), the better conditioned one
        if abs(lam1 - a) >= abs(lam1 - c):
            e0 = b
            e1 = lam1 - a
        else:
            e0 = lam1 - c
            e1 = b
        ne = math.hypot(e0, e1)
        if ne == 0.0:
            e0 = 1.0
            e1 = 0.0
        else:
            e0 /= ne
            e1 /= ne
        Ud[0, 0] = e0
        Ud[1, 0] = e1
        Ud[0, 1] = -e1
        Ud[1, 1] = e0
        kept = 2 if codim >= 2 and nr >= 2 and lam2 > STEP_RCOND * STEP_RCOND * lam1 else 1
        for i in range(kept):
            lam = lam1 if i == 0 else lam2
            sd[i] = math.sqrt(lam)
            for r in range(nr):
                Vd[r, i] = (Ud[0, i] * D[0, r] + Ud[1, i] * D[1, r]) / sd[i]
        return kept
    svd_into(D, True, Ud, sd, Vd)
    kept = 0
    if sd[0] > 0.0:
        for i in range(min(codim, m, nr)):
            if i > 0 and not sd[i] > STEP_RCOND * sd[0]:
                break
            kept += 1
    return kept


@njit(cache=True)
def _length(x):
    """‖x‖₂."""
    acc = 0.0
    for i in range(x.shape[0]):
        acc += x[i] * x[i]
    return math.sqrt(acc)


@njit(cache=True)
def _onto(P, chain, rev, rel, codim, iters, max_step, bail, ws, hist, given_smin=-1.0, given_smax=0.0, given_kept=0):
    """Damped Gauss–Newton of ``P[rel]`` onto the rank condition (module docstring, step 2), in
    place; returns (converged, kept directions). ``ws`` holds the scratch of :func:`_newton`,
    evaluated at the returned P. With ``given_smin`` ≥ 0, ``ws`` already holds the evaluation at
    the initial P (its step and Vd) and (given_smin, given_smax, given_kept) its returns: the
    first one is not repeated."""
    step = ws[13]
    nr = rel.shape[0]
    for it in range(iters):
        if it == 0 and given_smin >= 0.0:
            smin, smax, kept = given_smin, given_smax, given_kept
        else:
            smin, smax, kept = _newton(P, chain, rev, rel, codim, ws)
        if smin <= RATIO_STOP * smax:
            return True, kept
        hist[it] = smin / smax
        if it >= 4 and hist[it] > 0.5 * hist[it - 4]:
            return False, kept  # stagnation: no zero of σ_min nearby
        length = _length(step)
        if length == 0.0 or (it == 0 and length > bail):
            return False, kept
        if length < STATIONARY_STEP:
            # the step has converged but σ_min has not: on the family iff σ_min is already at the
            # rounding level of a foot point (else a stationary point of σ_min, no zero nearby)
            return smin <= RATIO_OK * smax, kept
        a = 1.0 if length <= max_step else max_step / length
        for r in range(nr):
            P[rel[r]] += a * step[r]
    smin, smax, kept = _newton(P, chain, rev, rel, codim, ws)
    return smin <= RATIO_OK * smax, kept


@njit(cache=True)
def _offset2(target, P, rel, rev, o):
    """o = wrap(target_R − P_R) (wrapped on revolute joints); returns ‖o‖²."""
    acc = 0.0
    for r in range(rel.shape[0]):
        j = rel[r]
        e = target[j] - P[j]
        o[r] = wrap(e) if rev[j] else e
        acc += o[r] * o[r]
    return acc


@njit(cache=True)
def _tangent(o, Vd, kept, t):
    """t = o − N Nᵀo with N the first ``kept`` columns of Vd (orthonormal); returns ‖t‖."""
    nr = o.shape[0]
    for r in range(nr):
        t[r] = o[r]
    for i in range(kept):
        c = 0.0
        for r in range(nr):
            c += Vd[r, i] * o[r]
        for r in range(nr):
            t[r] -= c * Vd[r, i]
    return _length(t)


@njit(cache=True)
def _refine(P, target, chain, rev, rel, codim, iters, max_step, refine, tangent_tol, kept, ws, hist):
    """Tangent corrections of the foot point ``P`` toward ``target`` (module docstring, step 3), in
    place; ``ws`` must hold the rank condition at P (``kept`` normal directions).

    Each correction is one Gauss–Newton step of the nearest-point problem, toward the point of
    the family's linearisation at the iterate X nearest to the target: δ = c t + δ_normal,
    with t the tangential part of the offset and δ_normal the minimum-norm step onto
    σ_min = 0 (one SVD a correction). Plain (c = 1) this converges linearly with the ratio
    ρ ≈ −κd/(1 + κd) on the family's convex side (κ its curvature along t, d the distance):
    alternating, slowly where κd → 1; c = 1/(1 − ρ) there, ρ = t_k·t_{k−1}/‖t_{k−1}‖² < 0
    (Aitken's extrapolation, c ≥ 1/4), removes that ratio to first order. Monotone sequences
    (ρ ≥ 0) keep c = 1: extrapolating them overshot in the 3-D tangent spaces of 7-joint arms.
    The result is the nearest-to-target iterate that lies on the family (σ_min ≤ RATIO_STOP
    σ_max; the last iterate is first brought back onto it by step 2), P itself if none is
    nearer."""
    Vd = ws[12]
    step = ws[13]
    nr = rel.shape[0]
    o = np.empty(nr)
    t = np.empty(nr)
    tp = np.zeros(nr)
    X = P.copy()
    best = _offset2(target, P, rel, rev, o)
    on = True  # the rank condition at X holds to RATIO_STOP (X = P, from the Gauss–Newton phase)
    moved = False
    smin = 0.0
    smax = 0.0
    for it in range(refine):
        _offset2(target, X, rel, rev, o)
        nt = _tangent(o, Vd, kept, t)
        if nt <= tangent_tol and on:
            break
        c = 1.0
        if it > 0:
            tt = 0.0
            pp = 0.0
            for r in range(nr):
                tt += t[r] * tp[r]
                pp += tp[r] * tp[r]
            rho = tt / pp if pp > 0.0 else 0.0
            c = max(0.25, 1.0 / (1.0 - rho)) if rho < 0.0 else 1.0
        length = 0.0
        for r in range(nr):
            tp[r] = t[r]
            t[r] = c * t[r] + step[r]
            length += t[r] * t[r]
        length = math.sqrt(length)
        a = 1.0 if length <= max_step else max_step / length
        for r in range(nr):
            X[rel[r]] += a * t[r]
        smin, smax, kept = _newton(X, chain, rev, rel, codim, ws)
        on = smin <= RATIO_STOP * smax
        moved = True
        if on:
            oo = _offset2(target, X, rel, rev, o)
            if oo < best:
                best = oo
                P[:] = X
    if moved and not on:  # the last iterate: back onto the family (ws holds its evaluation), then compared too
        ok, _ = _onto(X, chain, rev, rel, codim, iters, max_step, np.inf, ws, hist, smin, smax, kept)
        if ok and _offset2(target, X, rel, rev, o) < best:
            P[:] = X


@njit(cache=True)
def _workspace(n, nr):
    """Scratch of :func:`_newton` for n mapped and nr related joints (see its arguments): views of one
    zeroed buffer (few allocations: the query is called every control tick)."""
    m = n - (min(6, n) - 1)
    a = max(m, 1)
    r = max(nr, 1)
    f = np.zeros(6 * n + 12 + 36 + min(6, n) + n * n + 6 + 2 * n + a * r + a * a + max(min(m, nr), 1) + r * r + r)
    J, o = matrix_at(f, 0, 6, n)
    pos, o = vector_at(f, o, 3)
    rot, o = matrix_at(f, o, 3, 3)
    U, o = matrix_at(f, o, 6, 6)
    s, o = vector_at(f, o, min(6, n))
    V, o = matrix_at(f, o, n, n)
    ucol, o = vector_at(f, o, 6)
    wcol, o = vector_at(f, o, n)
    G, o = vector_at(f, o, n)
    D, o = matrix_at(f, o, a, r)
    Ud, o = matrix_at(f, o, a, a)
    sd, o = vector_at(f, o, max(min(m, nr), 1))
    Vd, o = matrix_at(f, o, r, r)
    step, o = vector_at(f, o, r)
    return (J, pos, rot, U, s, V, ucol, wcol, G, D, Ud, sd, Vd, step, np.zeros(1, np.int64),
            svd6_workspace(max(n, 6)), _gram_workspace(n))


@njit(cache=True, inline="always")
def _start(q, b, keep, pin_red, combos, rel, seed_joint, seed_step, P):
    """A projection's start in ``P`` (mapped joints): q with branch ``b``'s pins snapped and, for
    ``seed_joint`` r ≥ 0 (and related joints), moved by ``seed_step`` [rad] along ``rel[r]``."""
    for i in range(keep.shape[0]):
        P[i] = q[keep[i]]
    for j in range(pin_red.shape[0]):
        i = pin_red[j]
        P[i] -= wrap(P[i] - combos[b, j])
    if seed_joint >= 0 and rel.shape[0] > 0:
        P[rel[seed_joint]] += seed_step


@njit(cache=True)
def _project(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, bail, refine, tangent_tol,
             P, ws, hist, seed_joint=-1, seed_step=0.0, given_smin=-1.0, given_smax=0.0, given_kept=0, drop=np.inf):
    """Foot point of full configuration ``q`` on branch ``b`` into ``P`` (mapped joints); returns
    whether it converged (module docstring, steps 1–3). With ``seed_joint`` r ≥ 0 the
    Gauss–Newton phase starts from the snapped q moved by ``seed_step`` [rad] along related joint
    ``rel[r]`` (a start of the multi-start search); the tangent corrections still aim at q. The
    ``given_*`` arguments: the start's evaluation is already in ``ws`` (:func:`_onto`). Also not
    converged where the Gauss–Newton foot point is ``drop`` [rad] or farther from q (a picked
    start that cannot win: dropped before its tangent corrections)."""
    n = keep.shape[0]
    _start(q, b, keep, pin_red, combos, rel, seed_joint, seed_step, P)
    if rel.shape[0] == 0:
        return True  # the pins alone were verified singular
    ok, kept = _onto(P, chain, rev, rel, codim, iters, max_step, bail, ws, hist, given_smin, given_smax, given_kept)
    if ok and drop < np.inf:
        acc = 0.0
        for i in range(n):
            e = P[i] - q[keep[i]]
            if rev[i]:
                e = wrap(e)
            acc += e * e
        if not math.sqrt(acc) < drop:
            return False
    if ok and refine > 0:
        target = np.empty(n)
        for i in range(n):
            target[i] = q[keep[i]]
        _refine(P, target, chain, rev, rel, codim, iters, max_step, refine, tangent_tol, kept, ws, hist)
    return ok


@njit(cache=True, inline="always")
def _seed_joint(k, nr):
    """The related joint (index into ``rel``) start ``k`` of :func:`_other_starts` moves, −1 for q itself (k = 2R)."""
    return k // 2 if k < 2 * nr else -1


@njit(cache=True, inline="always")
def _seed_step(k, nr, seed_radius):
    """Start ``k``'s move along its joint [rad]: +ρ for even k, −ρ for odd k, 0 for q itself (k = 2R)."""
    if k >= 2 * nr:
        return 0.0
    return seed_radius if k % 2 == 0 else -seed_radius


@njit(cache=True)
def _other_starts(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, refine, tangent_tol,
                  seed_radius, best, radius, lb, P, ws, hist, row, first=0, count=-1, skip=0):
    """The multi-start search on branch ``b`` (module docstring, "Several starts"): the first-order
    foot point (one Gauss–Newton step, uncapped) of each start q ± ``seed_radius`` e_r (starts 0 … 2R − 1:
    2r + 0 is +, 2r + 1 is − along ``rel[r]``; start 2R is q itself, snapped; ``count`` of them from ``first``
    on, cyclically over the 2R + 1; ``count`` < 0: the 2R others; the starts of bit mask ``skip`` not
    screened), then the
    whole projection from the SEED_PROJECTIONS starts whose first-order feet are nearest to q,
    of those nearer than SEED_GATE · ``best`` (the nearest distance so far) and than 2 ``radius``
    (as the first step's bail: a first-order foot beyond it is out of reach); a pick is dropped where
    its Gauss–Newton foot is not nearer than SEED_KEEP × the nearest so far. Returns the nearest
    converged foot point's distance [rad] (inf if none), its foot point in ``P`` and its offset in
    ``row``, and the bit mask of the picks projected for nothing (dropped, not converged or not nearer than
    ``best``)."""
    out = np.inf
    futile = 0
    lim = min(best, radius)
    if lb >= lim:
        return out, futile
    gate = min(SEED_GATE * best, 2.0 * radius)
    n = keep.shape[0]
    nr = rel.shape[0]
    Vd = ws[12]
    step = ws[13]
    keys = np.full(SEED_PROJECTIONS, np.inf)
    picks = np.full(SEED_PROJECTIONS, -1, np.int64)
    # the picks' evaluations at their starts (σ_min, σ_max, kept; step; Vd): their projections reuse them
    ev = np.empty((SEED_PROJECTIONS, 3))
    ev_step = np.empty((SEED_PROJECTIONS, step.shape[0]))
    ev_vd = np.empty((SEED_PROJECTIONS, Vd.shape[0], Vd.shape[1]))
    n_starts = 2 * nr + 1
    for kk in range(2 * nr if count < 0 else count):
        k = (first + kk) % n_starts
        if (skip >> k) & 1:
            continue
        _start(q, b, keep, pin_red, combos, rel, _seed_joint(k, nr), _seed_step(k, nr, seed_radius), P)
        smin, smax, kept = _newton(P, chain, rev, rel, codim, ws)
        if kept == 0:
            continue
        for r in range(nr):
            P[rel[r]] += step[r]
        e = _foot_distance(q, P, keep, rev, row)
        if not e < gate:
            continue
        j = SEED_PROJECTIONS - 1  # insert into the short list of the nearest first-order feet
        if not e < keys[j]:
            continue
        while j > 0 and e < keys[j - 1]:
            keys[j] = keys[j - 1]
            picks[j] = picks[j - 1]
            ev[j] = ev[j - 1]
            ev_step[j] = ev_step[j - 1]
            ev_vd[j] = ev_vd[j - 1]
            j -= 1
        keys[j] = e
        picks[j] = k
        ev[j, 0] = smin
        ev[j, 1] = smax
        ev[j, 2] = kept
        ev_step[j] = step
        ev_vd[j] = Vd
    X = np.empty(n)
    o = np.empty(row.shape[0])
    for j in range(SEED_PROJECTIONS):
        k = picks[j]
        if k < 0:
            break
        cap = min(lim, out)
        bail = 2.0 * cap if math.isfinite(cap) else np.inf
        step[:] = ev_step[j]
        Vd[:, :] = ev_vd[j]
        if _project(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, bail, refine, tangent_tol,
                    X, ws, hist, _seed_joint(k, nr), _seed_step(k, nr, seed_radius), ev[j, 0], ev[j, 1],
                    int(ev[j, 2]), SEED_KEEP * min(best, out)):
            dist = _foot_distance(q, X, keep, rev, o)
            if dist < out:
                out = dist
                P[:] = X
                row[:] = o
            if not dist < best:
                futile |= 1 << k
        else:
            futile |= 1 << k  # projected for nothing
    return out, futile


@njit(cache=True)
def _branch_order(q, keep, pin_red, combos, lb, order):
    """Pinned lower bound √Σ wrap(q_P − v)² per branch into ``lb``, branch indices by increasing
    bound (stable) into ``order``."""
    nb = combos.shape[0]
    for b in range(nb):
        acc = 0.0
        for j in range(pin_red.shape[0]):
            e = wrap(q[keep[pin_red[j]]] - combos[b, j])
            acc += e * e
        lb[b] = math.sqrt(acc)
        order[b] = b
    for i in range(1, nb):  # insertion sort: stable, nb ≤ a few
        v = order[i]
        j = i - 1
        while j >= 0 and lb[order[j]] > lb[v]:
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = v


@njit(cache=True)
def _foot_distance(q, P, keep, rev, off_row):
    """off_row[keep] = wrap(P − q[keep]) (zero elsewhere); returns its norm [rad]."""
    for i in range(off_row.shape[0]):
        off_row[i] = 0.0
    acc = 0.0
    for i in range(keep.shape[0]):
        e = P[i] - q[keep[i]]
        if rev[i]:
            e = wrap(e)
        off_row[keep[i]] = e
        acc += e * e
    return math.sqrt(acc)


@njit(cache=True)
def rank_distance_into(Q, radius, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, refine,
                       tangent_tol, seed_radius, only, d, off, branch, foot):
    """Distance of eq. (9) from each row of ``Q`` (N, nq) to one mapped family (module docstring).

    Args:
        radius: (N,) per-row search radius [rad]: branches whose pinned residual reaches
            min(nearest so far, radius) are skipped, and a branch bails out when its first
            Gauss–Newton step exceeds twice that (d = inf when nothing is within reach).
        chain: flat chain of the mapped arm; ``keep`` (n,) int64: the mapped joints' indices
            in q; ``rev`` (n,) bool: which mapped joints are revolute.
        pin_red: (P,) int64 pinned joints (mapped indices); ``combos`` (B, P) their values per
            branch [rad] (B ≥ 1; P may be 0).
        rel: (R,) int64 related joints (mapped indices); ``codim``: the family's codimension
            within its pinned slice.
        iters, max_step, refine, tangent_tol: Gauss–Newton steps per projection, their cap
            [rad], tangent corrections, their stopping tolerance [rad].
        seed_radius: [rad] > 0: the multi-start search (module docstring, "Several starts"):
            on each branch the starts q ± seed_radius along each related joint are screened by
            their first-order foot points, the most promising projected, and the nearest foot
            point of all is kept; 0: from q alone.
        only: −1 for the nearest branch; b ≥ 0 projects onto branch b alone from q (no radius,
            no bail, no other starts; the mapper's projection).

    Writes d (N,) [rad], ``off`` (N, nq) = q_foot − q (wrapped on revolute joints, zero outside
    the mapped joints), ``branch`` (N,) and ``foot`` (N, n), the foot point in mapped joints
    (with ``only`` ≥ 0 also when it did not converge; d is then inf). Returns the number of
    J + SVD evaluations it made (bounded: module docstring).
    """
    N = Q.shape[0]
    n = keep.shape[0]
    nb = combos.shape[0]
    ws = _workspace(n, rel.shape[0])
    hist = np.empty(max(iters, 1))
    lb = np.empty(nb)
    order = np.empty(nb, np.int64)
    P = np.empty(n)
    bufs = (P, np.empty(n), np.empty(off.shape[1]), np.empty(off.shape[1]), np.empty(0))  # as _cold_branch's
    U = ws[3]
    for i in range(N):
        q = Q[i]
        for r in range(6):  # the Gram evaluation's first start (its warm vector): each row's answer is its own
            U[r, 5] = 0.0
        d[i] = np.inf
        branch[i] = 0
        for c in range(off.shape[1]):
            off[i, c] = 0.0
        if only >= 0:
            ok = _project(q, only, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, np.inf, refine,
                          tangent_tol, P, ws, hist)
            foot[i] = P
            branch[i] = only
            if ok:
                d[i] = _foot_distance(q, P, keep, rev, off[i])
            continue
        _branch_order(q, keep, pin_red, combos, lb, order)
        best = np.inf
        for bi in range(nb):
            b = order[bi]
            lim = min(best, radius[i])
            if lb[b] >= lim:
                break
            d_b = _cold_branch(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, refine,
                               tangent_tol, seed_radius, best, radius[i], lim, lb[b], ws, hist, bufs)
            best = _keep_nearer(d_b, best, i, b, bufs[1], bufs[3], d, off, branch, foot)
    return ws[14][0]


def track_size(nq: int, n_branches: int, n: int) -> int:
    """Length of :func:`tracked_distance_into`'s ``track`` buffer for nq joints, a family of ``n_branches``
    branches on n mapped joints: per branch, whether it holds a foot point, the next start of its rotation,
    the foot point (n), the q it was found for (nq), the starts projected for nothing (a bit mask of the
    2R + 1) and the q of the first of them (nq)."""
    return n_branches * (n + 2 * nq + 3)


@njit(cache=True)
def tracked_distance_into(q, radius, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, refine,
                          tangent_tol, seed_radius, screens, track, off):
    """The control loop's distance of one configuration ``q`` (nq,) to one mapped family, tracked from the
    previous query of the same run (module docstring, "Tracking"); :func:`rank_distance_into`'s query of
    that row (arguments as there) where ``track`` holds nothing near ``q``.

    Per branch visited (as :func:`rank_distance_into`: by increasing pinned residual, until it reaches the
    nearest distance so far or ``radius``), with a foot point X⁻ found for a q⁻ with ‖q − q⁻‖ ≤ TRACK_REACH:
    the start q[keep] + wrap(X⁻ − q⁻[keep]) (that offset, carried to q; pins snapped), Gauss–Newton onto
    the family, the tangent corrections toward q; then ``screens`` of the 2R + 1 starts of
    :func:`_other_starts` (q ± ρ e_r and q itself), the next ones of a rotation over the run's queries,
    picked and projected as there (:func:`_tracked_branch`). A branch without one is projected from q and
    screened in full (:func:`_cold_branch`). The nearest converged foot point of each branch visited is
    kept in ``track`` (:func:`track_size`) with its q (a branch visited without one forgets its own; a
    branch not visited keeps what it had).

    Writes ``off`` (nq,) = q_foot − q of the nearest; returns (d [rad], its branch, J + SVD evaluations):
    d is the distance to a foot point on the family (an upper bound of the true distance, as
    :func:`rank_distance_into`'s), inf where none converged.
    """
    nq = q.shape[0]
    n = keep.shape[0]
    nb = combos.shape[0]
    nr = rel.shape[0]
    ws = _workspace(n, nr)
    hist = np.empty(max(iters, 1))
    lb = np.empty(nb)
    order = np.empty(nb, np.int64)
    bufs = (np.empty(n), np.empty(n), np.empty(nq), np.empty(nq), np.empty(n))  # P, its branch's foot, rows, target
    U = ws[3]
    for r in range(6):  # the Gram evaluation's first start: the answer depends on q and track alone
        U[r, 5] = 0.0
    for c in range(nq):
        off[c] = 0.0
    target = bufs[4]
    for i in range(n):
        target[i] = q[keep[i]]
    _branch_order(q, keep, pin_red, combos, lb, order)
    best = np.inf
    branch = 0
    for bi in range(nb):
        b = order[bi]
        o = b * (n + 2 * nq + 3)
        lim = min(best, radius)
        if lb[b] >= lim:
            break
        d_b = np.inf
        tracked = False
        if track[o] > 0.5 and nr > 0 and _within(q, track[o + 2 + n:o + 2 + n + nq], TRACK_REACH):
            tracked, d_b = _tracked_branch(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step,
                                           refine, tangent_tol, seed_radius, screens, best, radius, lb[b], track, o,
                                           ws, hist, bufs)
        if not tracked:
            d_b = _cold_branch(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, refine,
                               tangent_tol, seed_radius, best, radius, lim, lb[b], ws, hist, bufs)
            track[o + 1] = 0.0
        track[o] = 1.0 if d_b < np.inf else 0.0
        if d_b < np.inf:
            track[o + 2:o + 2 + n] = bufs[1]
            track[o + 2 + n:o + 2 + n + nq] = q
        if d_b < best:
            best = d_b
            branch = b
            off[:] = bufs[3]
    return best, branch, ws[14][0]


@njit(cache=True, inline="always")
def _within(q, q_prev, reach):
    """‖q − q⁻‖ ≤ reach."""
    acc = 0.0
    for j in range(q.shape[0]):
        e = q[j] - q_prev[j]
        acc += e * e
    return math.sqrt(acc) <= reach


@njit(cache=True)
def _tracked_branch(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, refine, tangent_tol,
                    seed_radius, screens, best, radius, lb, track, o, ws, hist, bufs):
    """Branch ``b`` of :func:`tracked_distance_into` from its foot point carried in ``track[o + 2:]``: whether
    the carried start converged onto the family, and the branch's nearest distance; its foot point and
    offset in ``bufs``' second and fourth arrays. Advances the branch's rotation (``track[o + 1]``). The
    starts whose picks were projected for nothing are not screened again until q has moved FUTILE_REACH from
    where the first of them was (the rotation came back to each every ⌈(2R + 1)/screens⌉ steps and projected
    it for nothing again: up to 22 evaluations a step on the Panda's F1)."""
    P, foot, row, row_b, target = bufs
    n = keep.shape[0]
    nq = q.shape[0]
    q0 = o + 2 + n  # the q the carried foot point was found for
    for i in range(n):  # its offset carried to q
        e = track[o + 2 + i] - track[q0 + keep[i]]
        P[i] = q[keep[i]] + (wrap(e) if rev[i] else e)
    for j in range(pin_red.shape[0]):
        i = pin_red[j]
        P[i] -= wrap(P[i] - combos[b, j])
    ok, kept = _onto(P, chain, rev, rel, codim, iters, max_step, np.inf, ws, hist)
    if not (ok and kept > 0):
        return False, np.inf
    if refine > 0:
        _refine(P, target, chain, rev, rel, codim, iters, max_step, refine, tangent_tol, kept, ws, hist)
    d_b = _foot_distance(q, P, keep, rev, row_b)
    foot[:] = P
    n_starts = 2 * rel.shape[0] + 1
    first = int(track[o + 1])
    fo = q0 + nq  # the starts projected for nothing (a bit mask) and where: not screened again near there
    skip = int(track[fo]) if _within(q, track[fo + 1:fo + 1 + nq], FUTILE_REACH) else 0
    dist, futile = _other_starts(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, refine,
                                 tangent_tol, seed_radius, min(best, d_b), radius, lb, P, ws, hist, row, first,
                                 min(screens, n_starts), skip)
    track[o + 1] = (first + screens) % n_starts
    if futile:
        if not skip:  # the mask's q: where its first start was projected for nothing
            track[fo + 1:fo + 1 + nq] = q
        track[fo] = skip | futile
    if dist < d_b:
        d_b = dist
        foot[:] = P
        for c in range(nq):
            row_b[c] = row[c]
    return True, d_b


@njit(cache=True)
def _cold_branch(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, refine, tangent_tol,
                 seed_radius, best, radius, lim, lb, ws, hist, bufs):
    """Branch ``b`` from q alone (:func:`rank_distance_into`'s visit of a branch, and :func:`tracked_distance_into`'s
    without a carried foot point): its nearest distance, the foot point and offset in ``bufs``' second and
    fourth arrays (the first and third: scratch)."""
    P, foot, row, row_b, _ = bufs
    d_b = np.inf
    bail = 2.0 * lim if math.isfinite(lim) else np.inf
    if _project(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, bail, refine, tangent_tol,
                P, ws, hist):
        d_b = _foot_distance(q, P, keep, rev, row_b)
        foot[:] = P
    if seed_radius > 0.0 and rel.shape[0] > 0:
        dist, _ = _other_starts(q, b, chain, keep, rev, pin_red, combos, rel, codim, iters, max_step, refine,
                             tangent_tol, seed_radius, min(best, d_b), radius, lb, P, ws, hist, row)
        if dist < d_b:
            d_b = dist
            foot[:] = P
            row_b[:] = row
    return d_b


@njit(cache=True, inline="always")
def _keep_nearer(dist, best, i, b, P, row, d, off, branch, foot):
    """Row i's answer becomes (dist, row, b, P) where dist < best; returns the nearest distance so far."""
    if not dist < best:
        return best
    d[i] = dist
    off[i] = row
    branch[i] = b
    foot[i] = P
    return dist
