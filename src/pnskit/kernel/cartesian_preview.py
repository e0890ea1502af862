"""The Cartesian preview's prediction and its speed bound, compiled (:mod:`pnskit.control.preview`).

:func:`rollout_into` advances the predicted joint motion of a task-space reference at full path
speed by the closed-loop resolved-rate rule

    q_{j+1} = clip(q_j + h · J⁺_λ(q_j) ẋ_cmd,j),   ẋ_cmd,j = ẋ_j + K [p_j − p(q_j); log(R_j R(q_j)ᵀ)],

(the reference's feed-forward ẋ_j and target (p_j, R_j) at its sample j, its gain K [1/s]; J⁺_λ the
damped pseudo-inverse V diag(σ/(σ² + λ²)) Uᵀ = Jᵀ (J Jᵀ + λ² I)⁻¹ with λ = ``damping`` · σ_max, solved by
Cholesky on the 6 × 6 Gram matrix, σ_max² its largest eigenvalue by :func:`.batch.gram_extremes`: ≈ 2 µs a
sample against ≈ 5 µs by the SVD of J on the bundled arm, the same q̇ to rounding as λ ≥ 5·10⁻³ σ_max
bounds the system's condition by 4·10⁴), a few samples per call,
so that one prediction can be spread over several control ticks. :func:`bound_table_into` turns a
finished prediction into the speed bounds of the module doc of :mod:`pnskit.control.preview`, and
:func:`bound_at` reads them at a reference time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .batch import gram_extremes
from .chain import fk_into
from .linalg import cholesky_shifted_into, cholesky_solve_into, gram_into
from .rotation import log3_row_major

__all__ = ["bound_at", "bound_table_into", "rollout_into"]


@njit(cache=True)
def rollout_into(q, chain, P, R, X, g0, alpha, first, count, gain, h, damping, lower, upper, qd):
    """Predict samples ``first`` … ``first + count − 1`` (module doc): ``q`` (m,) is the predicted
    configuration at sample ``first`` and is advanced in place; row j of ``qd`` (n, m) becomes q̇_j
    [rad/s]. The reference is sampled on a grid of spacing ``h`` [s]: rows of ``P`` (·, 3) [m], ``R``
    (·, 3, 3) and ``X`` (·, 6) [m/s, rad/s]; sample j lies the fraction ``alpha`` ∈ [0, 1) of the way from
    grid row g0 + j to g0 + j + 1 (positions and twists interpolated linearly, the rotation along
    R_a exp(α log(R_aᵀ R_b))), so that a prediction starts at its exact time while the grid's samples
    serve every prediction. ``lower``/``upper`` (m,) the joint limits the prediction is
    clipped to. λ > 0 (``damping`` > 0 and σ_max > 0) keeps the system positive definite; where J = 0
    (or the factorisation fails: a NaN) the sample's q̇ is 0."""
    m = q.shape[0]
    J = np.empty((6, m))
    pos = np.empty(3)
    rot = np.empty((3, 3))
    G = np.empty((6, 6))
    L = np.empty((6, 6))
    work = np.empty(6)
    E = np.empty(9)
    xd = np.empty(6)
    y = np.empty(6)
    Rd = np.empty((3, 3))
    beta = 1.0 - alpha
    for j in range(first, first + count):
        g = g0 + j
        fk_into(q, chain, J, pos, rot)
        _rotation_between(R[g], R[g + 1], alpha, E, Rd)
        for a in range(3):
            xd[a] = beta * X[g, a] + alpha * X[g + 1, a] + gain * (beta * P[g, a] + alpha * P[g + 1, a] - pos[a])
            for b in range(3):
                E[3 * a + b] = Rd[a, 0] * rot[b, 0] + Rd[a, 1] * rot[b, 1] + Rd[a, 2] * rot[b, 2]
        w0, w1, w2 = log3_row_major(E)
        xd[3] = beta * X[g, 3] + alpha * X[g + 1, 3] + gain * w0
        xd[4] = beta * X[g, 4] + alpha * X[g + 1, 4] + gain * w1
        xd[5] = beta * X[g, 5] + alpha * X[g + 1, 5] + gain * w2
        gram_into(J, G)
        _, lam_max, _, _ = gram_extremes(G, L, work, 12, 1e-14)  # L, work: scratch
        lam2 = damping * damping * lam_max
        solved = lam2 > 0.0 and cholesky_shifted_into(G, -lam2, L)  # J Jᵀ + λ² I, positive definite
        if solved:
            cholesky_solve_into(L, xd, y)
        for r in range(m):
            acc = 0.0
            if solved:
                for k in range(6):
                    acc += J[k, r] * y[k]
            qd[j, r] = acc
            v = q[r] + h * acc
            q[r] = lower[r] if v < lower[r] else (upper[r] if v > upper[r] else v)


@njit(cache=True)
def _rotation_between(Ra, Rb, alpha, E, out):
    """``out`` = R_a exp(α log(R_aᵀ R_b)) (Rodrigues' formula; exactly R_a at α = 0); ``E`` (9,): scratch."""
    for a in range(3):
        for b in range(3):
            E[3 * a + b] = Ra[0, a] * Rb[0, b] + Ra[1, a] * Rb[1, b] + Ra[2, a] * Rb[2, b]
    w0, w1, w2 = log3_row_major(E)
    w0, w1, w2 = alpha * w0, alpha * w1, alpha * w2
    th2 = w0 * w0 + w1 * w1 + w2 * w2
    if th2 < 1e-16:  # sin θ/θ and (1 − cos θ)/θ² by their series
        c1, c2 = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        c1, c2 = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    # exp([w]×) = I + c1 [w]× + c2 [w]×², then out = R_a exp
    K = ((0.0, -w2, w1), (w2, 0.0, -w0), (-w1, w0, 0.0))
    for a in range(3):
        for b in range(3):
            k2 = K[a][0] * K[0][b] + K[a][1] * K[1][b] + K[a][2] * K[2][b]
            E[3 * a + b] = (1.0 if a == b else 0.0) + c1 * K[a][b] + c2 * k2
    for a in range(3):
        for b in range(3):
            out[a, b] = Ra[a, 0] * E[b] + Ra[a, 1] * E[3 + b] + Ra[a, 2] * E[6 + b]


@njit(cache=True)
def bound_table_into(qd, n, h, vlim, alim, braking, sb2):
    """The squared speed bounds s_b,j² of a prediction's first ``n`` samples of q̇ (rows of ``qd``) into
    ``sb2[:n − 1]`` (+∞ where nothing binds), and the path's braking rate a_s [1/s²] (returned; +∞ where
    the prediction does not move): s_b,j = min(min_i v_i/|q̇_j,i|, √((1 − κ) min_i a_i/|q̈_j,i|)) with
    q̈_j = (q̇_{j+1} − q̇_j)/h, and a_s = κ min_j min_i a_i/|q̇_j,i| (κ = ``braking``; module doc of
    :mod:`pnskit.control.preview`). Limits are positive (an unstated one is +∞)."""
    m = qd.shape[1]
    top = 0.0
    for j in range(n):
        for i in range(m):
            r = abs(qd[j, i]) / alim[i]
            if r > top:
                top = r
    for j in range(n - 1):
        speed = 0.0
        accel = 0.0
        for i in range(m):
            r = abs(qd[j, i]) / vlim[i]
            if r > speed:
                speed = r
            r = abs(qd[j + 1, i] - qd[j, i]) / h / alim[i]
            if r > accel:
                accel = r
        need2 = max(speed * speed, accel / (1.0 - braking))
        sb2[j] = 1.0 / need2 if need2 > 0.0 else math.inf
    return math.inf if top == 0.0 else braking / top


@njit(cache=True)
def bound_at(tau, tau0, h, n, sb2, a_s):
    """The path-speed bound at reference time ``tau`` [s] of a table of ``n`` entries at τ_j = ``tau0``
    + j h (:func:`bound_table_into`): min(1, min_{τ_j ≥ τ} √(s_b,j² + 2 a_s (τ_j − τ))), 1 where no
    entry lies ahead."""
    best = math.inf
    for j in range(n):
        dtau = tau0 + j * h - tau
        if dtau < 0.0:
            continue
        b2 = sb2[j] + 2.0 * a_s * dtau if dtau > 0.0 else sb2[j]
        if b2 < best:
            best = b2
    if best >= 1.0:
        return 1.0
    return math.sqrt(best)
