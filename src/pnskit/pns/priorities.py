"""Prioritised solve inside the envelope: envelope > safety rows > task (beyond the paper).

PNS parameterises the joint velocity as ``q̇ = q̇_p + N t`` (eq. 13's handled
particular solution plus the null space). When that solution leaves the
envelope box ``lo ≤ q̇ ≤ hi`` (:mod:`.envelope`) or violates an inequality row
(``A_in q̇ ≥ b_in``: the conditioning guard, and the safety rows as bounds on
their safe side), the task gives way in two stages, the safety rows only after it:

1. **Time-scaling.** The commanded twist is scaled uniformly, ``ẋ → s ẋ`` with
   ``s ∈ [0, 1]`` (direction kept), i.e. ``q̇ = s q̇_p + N t``: the largest ``s``
   for which some ``t`` meets the box, the equality rows ``A q̇ = b`` and the
   inequality rows, by the exact linear programme ``max s`` in ``y = (s, t)``
   (:mod:`.small_lp`; scipy's HiGHS where the box has unbounded entries). At
   ``s < 1`` the feasible ``t`` is generically one point and is taken as it is;
   at ``s = 1`` ProxQP picks ``t`` by criterion (6) among the feasible ones.
2. **Least squares.** If no ``s ≥ 0`` is feasible (the null space through
   ``q̇ = 0`` misses the box, e.g. an acceleration limit forbids stopping at
   once, or the rows contradict the box), the whole joint space within the box:
   first with the rows hard and ``½ ‖Σ_mod V_pᵀ q̇ − U_pᵀ ẋ‖² + ½ δ ‖B q̇ − z_r‖²``
   (the handled task of eq. 13, whose minimisers are exactly ``q̇_p + N t``;
   ``δ = 1e-9``); where the rows cannot all hold in the box, lexicographically —
   (a) as close to the rows as the box allows, (b) the rows held at that level
   and the task in least squares in the freedom left. The reported scale is the
   one the result realises along the task, ``clip(cᵀ M q̇ / ‖c‖², 0, 1)`` with
   ``M q̇ = c`` the handled task.

The box is never given up: every returned q̇ is clipped into it at the end
(the QPs meet it to ~1e-12 already), so the envelope holds exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .envelope import EnvelopeBox
from .qp import NullSpaceQP
from .small_lp import solve_small_lp

__all__ = ["PrioritySolution", "solve_within_envelope"]

_BIG = 1e20
#: Weight of the criterion (6) in the least-squares stage (regularisation only).
CRITERION_WEIGHT = 1e-9


@dataclass(slots=True)
class PrioritySolution:
    """Result of :func:`solve_within_envelope`.

    Attributes:
        qdot: (m,) joint velocity inside the box.
        task_scale: ``s`` of the time-scaled task (1: full task; in least squares the
            scale the result realises along the task).
        status: ``"null_space"`` (s = 1, fixed in the null space; ``"null_space+lp"``
            when ProxQP missed and the LP's point is used), ``"scaled"``, ``"least_squares"``.
        iterations: ProxQP iterations spent.
        t: (k,) null-space coordinates (``None`` in least squares).
    """

    qdot: np.ndarray
    task_scale: float
    status: str
    iterations: int
    t: np.ndarray | None


def _tol(box: EnvelopeBox) -> float:
    finite = np.abs(np.concatenate([box.lower, box.upper]))
    finite = finite[np.isfinite(finite)]
    return 1e-9 * (1.0 + (float(finite.max()) if finite.size else 0.0))


def _feasible(qdot, box, A_eq, b_eq, A_in, b_in, tol) -> bool:
    if not box.contains(qdot, tol):
        return False
    if A_eq is not None and np.any(np.abs(A_eq @ qdot - b_eq) > tol * (1 + np.abs(b_eq))):
        return False
    if A_in is not None and np.any(A_in @ qdot < b_in - tol * (1 + np.abs(b_in))):
        return False
    return True


def solve_within_envelope(
    qp_: np.ndarray,
    N: np.ndarray,
    weights: np.ndarray,
    z_r: np.ndarray | None,
    box: EnvelopeBox,
    task_matrix: np.ndarray,
    task_target: np.ndarray,
    qp: NullSpaceQP,
    A_eq: np.ndarray | None = None,
    b_eq: np.ndarray | None = None,
    A_in: np.ndarray | None = None,
    b_in: np.ndarray | None = None,
    A_extra: np.ndarray | None = None,
    b_extra: np.ndarray | None = None,
) -> PrioritySolution:
    """q̇ inside ``box`` with the rows before the task and the task time-scaled (module doc).

    Args:
        qp_: (m,) handled particular solution ``q̇_p`` of the full task.
        N: (m, k) orthonormal null-space basis.
        weights: (m,) diagonal of B.
        z_r: (m,) motion preference of criterion (6), or ``None``.
        box: the envelope.
        task_matrix, task_target: the handled task ``M q̇ = c`` of the least-squares
            stage (``M = Σ_mod V_pᵀ``, ``c = U_pᵀ ẋ``).
        qp: the solver's reusable ProxQP pool.
        A_eq, b_eq: equality rows ``A q̇ = b`` (independent, at most k).
        A_in, b_in: inequality rows ``A_in q̇ ≥ b_in``.
        A_extra, b_extra: further equality rows that only the least-squares stage
            takes (hard rows that did not fit the null space).
    """
    m, k = N.shape
    tol = _tol(box)
    w2 = weights * weights
    zr = np.zeros(m) if z_r is None else z_r
    iters = 0
    # ---- the largest time-scale s: exact LP in y = (s, t), q̇ = X y
    X = np.column_stack([qp_, N])
    y = _max_scale(X, box, A_eq, b_eq, A_in, b_in, tol)
    if y is None:
        # ---- no s ≥ 0 works: rows, then the task, in least squares within the box
        qdot, it = _least_squares(box, task_matrix, task_target, weights, zr, qp, A_eq, b_eq, A_in, b_in,
                                  A_extra, b_extra, qp_)
        # The scale the least-squares q̇ realises along ẋ (handled task space): what the path advances by.
        cc = float(task_target @ task_target)
        s_eff = 0.0 if cc == 0.0 else min(max(float(task_target @ (task_matrix @ qdot)) / cc, 0.0), 1.0)
        return PrioritySolution(qdot, s_eff, "least_squares", iters + it, None)
    s = min(max(float(y[0]), 0.0), 1.0)
    if s < 1.0 - 1e-12 or not k:
        # At the largest s < 1 the feasible t is (generically) one point: the criterion has no say.
        return PrioritySolution(box.clip(X @ y), s, "scaled" if s < 1.0 - 1e-12 else "null_space", iters, y[1:])
    # ---- s = 1 is feasible: criterion (6) picks t among the feasible ones (ProxQP)
    H = (N.T * w2) @ N
    g = (N.T * w2) @ qp_ - N.T @ (weights * zr)
    C_rows, l_rows, u_rows = [N], [box.lower - qp_], [box.upper - qp_]
    if A_in is not None:
        C_rows.append(A_in @ N)
        l_rows.append(b_in - A_in @ qp_)
        u_rows.append(np.full(len(A_in), _BIG))
    A_t = None if A_eq is None else A_eq @ N
    b_t = None if A_eq is None else b_eq - A_eq @ qp_
    sol = qp.solve(H, g, A_t, b_t, np.vstack(C_rows), _finite(np.concatenate(l_rows)),
                   _finite(np.concatenate(u_rows)))
    iters += sol.iterations
    qdot = qp_ + N @ sol.t
    if not sol.infeasible and _feasible(qdot, box, A_eq, b_eq, A_in, b_in, tol):
        return PrioritySolution(box.clip(qdot), 1.0, "null_space", iters, sol.t)
    return PrioritySolution(box.clip(X @ y), 1.0, "null_space+lp", iters, y[1:])


def _max_scale(X, box, A_eq, b_eq, A_in, b_in, tol) -> np.ndarray | None:
    """``argmax s`` over ``y = (s, t)``: box, rows, ``0 ≤ s ≤ 1`` (:mod:`.small_lp`)."""
    if not (np.isfinite(box.lower).all() and np.isfinite(box.upper).all()):
        return _max_scale_lp(X, box, A_eq, b_eq, A_in, b_in)  # unbounded directions: HiGHS
    n = X.shape[1]
    e0 = np.zeros(n)
    e0[0] = 1.0
    G = [X, -X, e0[None, :], -e0[None, :]]
    h = [box.upper, -box.lower, np.ones(1), np.zeros(1)]
    if A_in is not None:
        G.append(-(A_in @ X))
        h.append(-b_in)
    return solve_small_lp(e0, np.vstack(G), np.concatenate(h),
                          None if A_eq is None else A_eq @ X, b_eq, tol=tol)


def _finite(v: np.ndarray) -> np.ndarray:
    return np.clip(v, -_BIG, _BIG)


def _max_scale_lp(X, box, A_eq, b_eq, A_in, b_in) -> np.ndarray | None:
    """The exact LP ``max s`` over ``y = (s, t)`` (HiGHS); ``None`` if infeasible."""
    from scipy.optimize import linprog

    n = X.shape[1]
    c = np.zeros(n)
    c[0] = -1.0
    A_ub, b_ub = [], []
    fin_hi, fin_lo = np.isfinite(box.upper), np.isfinite(box.lower)
    A_ub += [X[fin_hi], -X[fin_lo]]
    b_ub += [box.upper[fin_hi], -box.lower[fin_lo]]
    if A_in is not None:
        A_ub.append(-(A_in @ X))
        b_ub.append(-b_in)
    res = linprog(c, A_ub=np.vstack(A_ub), b_ub=np.concatenate(b_ub),
                  A_eq=None if A_eq is None else A_eq @ X, b_eq=b_eq,
                  bounds=[(0.0, 1.0)] + [(None, None)] * (n - 1), method="highs")
    return res.x if res.status == 0 else None


def _least_squares(box, M, c, weights, zr, qp, A_eq, b_eq, A_in, b_in, A_extra, b_extra, fallback):
    """Stage 3 of the module doc: rows then task in least squares, within the box.

    First with the rows as hard constraints (they usually fit the box once the task no longer
    has to: the task alone is then solved in least squares); if that is infeasible, rows and
    task are weighted (rows first)."""
    m = M.shape[1]
    H0 = M.T @ M + CRITERION_WEIGHT * np.diag(weights * weights)
    g0 = -(M.T @ c) - CRITERION_WEIGHT * (weights * zr)
    scale0 = max(1.0, float(np.abs(H0).max()))
    C_rows, lo_rows, up_rows = [np.eye(m)], [box.lower], [box.upper]
    if A_in is not None:
        C_rows.append(A_in)
        lo_rows.append(b_in)
        up_rows.append(np.full(len(b_in), _BIG))
    sol = qp.solve(H0 / scale0, g0 / scale0, A_eq, b_eq, np.vstack(C_rows), _finite(np.concatenate(lo_rows)),
                   _finite(np.concatenate(up_rows)))
    tol = _tol(box)
    if not sol.infeasible and np.isfinite(sol.t).all() and _feasible(sol.t, box, A_eq, b_eq, A_in, b_in, 1e3 * tol):
        return box.clip(sol.t), sol.iterations
    # The rows cannot all hold inside the box: lexicographic least squares. (a) As close to the
    # rows as the box allows (rows only, tiny regularisation); (b) the rows held at that level,
    # the task in least squares in the freedom that is left.
    it0 = sol.iterations
    rows_A = [a for a in (A_eq, A_extra) if a is not None]
    rows_b = [b for b in (b_eq, b_extra) if b is not None]
    Hr = CRITERION_WEIGHT * np.eye(m)
    gr = -CRITERION_WEIGHT * fallback
    if rows_A:
        A = np.vstack(rows_A)
        b = np.concatenate(rows_b)
        Hr = Hr + A.T @ A
        gr = gr - A.T @ b
    n_in = 0 if A_in is None else len(b_in)
    n = m + n_in
    Hx = np.zeros((n, n))
    Hx[:m, :m] = Hr
    gx = np.zeros(n)
    gx[:m] = gr
    if n_in:
        Hx[m:, m:] = np.eye(n_in)
    C = np.zeros((n + n_in, n))
    C[:n, :n] = np.eye(n)
    lo = np.concatenate([box.lower, np.zeros(n_in)])
    up = np.concatenate([box.upper, np.full(n_in, _BIG)])
    if n_in:
        C[n:, :m] = A_in
        C[n:, m:] = np.eye(n_in)
        lo = np.concatenate([lo, b_in])
        up = np.concatenate([up, np.full(n_in, _BIG)])
    scale = max(1.0, float(np.abs(Hx).max()))
    sol = qp.solve(Hx / scale, gx / scale, None, None, C, _finite(lo), _finite(up))
    it0 += sol.iterations
    if sol.infeasible or not np.isfinite(sol.t).all():
        return box.clip(fallback), it0
    q1 = box.clip(sol.t[:m])
    # (b) rows at the level (a) reached, task in least squares
    margin = 1e3 * tol
    A_eq2 = b_eq2 = None
    if rows_A:
        A_eq2, b_eq2 = A, A @ q1
    C2: list[np.ndarray] = [np.eye(m)]
    lo2, up2 = [box.lower], [box.upper]
    if n_in:
        C2.append(A_in)
        lo2.append(np.minimum(b_in, A_in @ q1) - margin)
        up2.append(np.full(n_in, _BIG))
    sol2 = qp.solve(H0 / scale0, g0 / scale0, A_eq2, b_eq2, np.vstack(C2), _finite(np.concatenate(lo2)),
                    _finite(np.concatenate(up2)))
    it0 += sol2.iterations
    if not sol2.infeasible and np.isfinite(sol2.t).all() and box.contains(sol2.t, 1e3 * tol):
        return box.clip(sol2.t), it0
    return q1, it0
