"""The control step's QP in the paper's coordinates: parameterised through the null space of J.

The step QP of :mod:`.control_step` is posed in ``y = (q̇, s)`` (m + 1 variables) with the task as a
band ``|J q̇ − s ẋ| ≤ tol``. PNS (the paper's Fig. 14 and the text after eq. 13) parameterises the
solutions of the task through the orthonormal null-space basis of J from its SVD instead. With the
task held,

    q̇ = s q̇_p + N t,    J N = 0,  Nᵀ N = I_k,  k = m − rank J,                     (PNS, eq. 5)

so ``J q̇ = s J q̇_p`` holds by construction (``= s ẋ`` when q̇_p = J⁺ẋ and J has full row rank; the
handled particular solution of eq. 13 gives ``J q̇ = s J J_mod⁺ ẋ``, the paper's trade-off). In
``z = (t, s)`` (k + 1 variables: 3 on an 8-joint arm, 2 on a 7-joint one) ``y = T z`` with

    T = [ N  q̇_p ]      ((m + 1) × (k + 1); q̇_p taken orthogonal to N: q̇_p ← q̇_p − N Nᵀ q̇_p,
        [ 0   1  ]       which leaves the set {s q̇_p + N t} unchanged),

and the step QP restricted to that subspace is

    min ½ zᵀ (Tᵀ H T) z + (Tᵀ g)ᵀ z                   criterion (6) + the speed term on the subspace
    s.t. lo_i ≤ T_i z ≤ hi_i       (i < m)            the box on q̇: general rows in (t, s)
         0 ≤ s ≤ s_max                                 the task scale: the one bound on z
         l_j ≤ (A_j T) z ≤ u_j                         the hard, safety and soft rows (eq. 7 as inequalities)

H, g are the step QP's own (``assemble_step``: ``½‖B q̇ − z_r‖²`` of eq. 6, the tracked joint path, the
speed weight ``½ W_s (1 − s)²``); the task rows and their slack weight drop out (the task is an
identity in z), so the weights left are B² (~1) and W_s (~10⁸ B²): no band, no weight of 10¹⁰–10²⁰.
Where the q̇ problem has no solution on the subspace (the box or the hard/safety rows exclude
every s ∈ [0, s_max], e.g. a start with q̇_prev ≠ 0 under acceleration limits, whose box excludes
the null space at s = 0 and the task direction at every s > 0), the compiled solve reports
:data:`~.qp.QP_INFEASIBLE` and the caller solves the full q̇ problem (with the task relaxed) instead.

N and q̇_p come from the SVD of J (:func:`.linalg.svd_into`): rank J = #{σ_i > rank_rtol·σ_max}; the
columns of V beyond the rank are N; J⁺ẋ (:func:`exact_particular`) divides by those σ_i only, each
> rank_rtol·σ_max ≥ 0, hence > 0 (σ_max = 0: rank 0, J⁺ẋ = 0, N = I). Directions with
0 < σ ≤ rank_rtol·σ_max join N: the task then holds to ``rank_rtol·σ_max·‖t‖``.
No other division here; those of :mod:`.qp` are guarded.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .linalg import svd_into
from .step_qp import solve_step_qp
from .step_records import QPReport, StepQPData

__all__ = ["null_space", "exact_particular", "nullspace_problem", "nullspace_problem_basis", "reduce_objective",
           "without_task_rows", "solve_nullspace_into", "solve_nullspace_basis_into", "solve_nullspace_step",
           "NS_INFO_SIZE"]

#: ``info`` of :func:`solve_nullspace_into`: status (:mod:`.qp`), iterations, relaxation (0 none, 1 the
#: soft rows), the largest slack, s, ‖J q̇ − s ẋ‖, rank J.
NS_INFO_SIZE = 7
_INF = math.inf


@njit(cache=True)
def null_space(J, rank_rtol):
    """``(U, σ, V, rank)`` of ``J = U diag(σ) Vᵀ`` (:func:`.linalg.svd_into`; V (m, m), **not** Vᵀ) and
    ``rank = #{σ_i > rank_rtol·σ_max}``: N = ``V[:, rank:]`` is an orthonormal basis of the null space."""
    n, m = J.shape
    U = np.empty((n, n))
    sv = np.empty(min(n, m))
    V = np.empty((m, m))
    svd_into(J, True, U, sv, V)
    thr = rank_rtol * sv[0] if sv.shape[0] > 0 else 0.0
    rank = 0
    for i in range(sv.shape[0]):
        if sv[i] > thr:
            rank += 1
    return U, sv, V, rank


@njit(cache=True)
def exact_particular(J, xdot, rank_rtol):
    """``J⁺ ẋ`` (m,) with the rank of :func:`null_space`: ``Σ_{i<rank} V_i (U_iᵀ ẋ)/σ_i`` (each σ_i > 0)."""
    n, m = J.shape
    U, sv, V, rank = null_space(J, rank_rtol)
    q = np.zeros(m)
    for i in range(rank):
        c = 0.0
        for r in range(n):
            c += U[r, i] * xdot[r]
        c /= sv[i]  # σ_i > rank_rtol·σ_max ≥ 0 (module doc)
        for r in range(m):
            q[r] += V[r, i] * c
    return q


@njit(cache=True)
def reduce_objective(T, H, g):
    """``(Tᵀ H T, Tᵀ g)``, symmetric by construction (the upper triangle mirrored)."""
    ny, nz = T.shape
    HT = np.zeros((ny, nz))
    for a in range(ny):
        for c in range(nz):
            acc = 0.0
            for b in range(ny):
                acc += H[a, b] * T[b, c]
            HT[a, c] = acc
    Hz = np.zeros((nz, nz))
    gz = np.zeros(nz)
    for a in range(nz):
        acc = 0.0
        for b in range(ny):
            acc += T[b, a] * g[b]
        gz[a] = acc
        for c in range(a, nz):
            acc = 0.0
            for b in range(ny):
                acc += T[b, a] * HT[b, c]
            Hz[a, c] = acc
            Hz[c, a] = acc
    return Hz, gz


@njit(cache=True)
def nullspace_problem(J, qdot_p, H, g, lo_y, hi_y, A_y, l_y, u_y, rank_rtol):
    """The step QP on ``y = (q̇, s)`` restricted to ``q̇ = s q̇_p + N t`` (module doc).

    Args:
        J: (n, m) the task Jacobian (N from its SVD). qdot_p: (m,) a particular solution (the handled
            q̇_p, q̇_unc or J⁺ẋ: only its part orthogonal to N counts).
        H, g: (m + 1, m + 1), (m + 1,) the objective on y (``assemble_step``).
        lo_y, hi_y: (m + 1,) the box on y (the tightened q̇ box; ``0 ≤ s ≤ s_max``).
        A_y, l_y, u_y: (r, m + 1), (r,), (r,) rows on y *without* the task rows (:func:`without_task_rows`).
        rank_rtol: relative rank tolerance (> 0) of :func:`null_space`.

    Returns:
        ``(T, Hz, gz, lo_z, hi_z, A_z, l_z, u_z, rank)``: y = T z; the objective on z; the bounds on z
        (t free, s as on y); the rows on z — the m box rows first, then ``A_y T`` in the given order.
    """
    _, _, V, rank = null_space(J, rank_rtol)
    return nullspace_problem_basis(V, rank, qdot_p, H, g, lo_y, hi_y, A_y, l_y, u_y)


@njit(cache=True)
def nullspace_problem_basis(V, rank, qdot_p, H, g, lo_y, hi_y, A_y, l_y, u_y):
    """:func:`nullspace_problem` with J's right singular vectors ``V`` (m, m) and rank given (N = ``V[:, rank:]``):
    for a caller that has the SVD already (the PNS core's, when no singular value is below the rank tolerance)."""
    m = V.shape[0]
    nz = m - rank + 1
    T = _lift(V, rank, qdot_p)
    Hz, gz = reduce_objective(T, H, g)
    lo_z = np.full(nz, -_INF)
    hi_z = np.full(nz, _INF)
    lo_z[nz - 1] = lo_y[m]
    hi_z[nz - 1] = hi_y[m]
    A_z, l_z, u_z = _reduced_rows(T, lo_y, hi_y, A_y, l_y, u_y)
    return T, Hz, gz, lo_z, hi_z, A_z, l_z, u_z, rank


@njit(cache=True)
def _lift(V, rank, qdot_p):
    """T (m + 1, k + 1) of y = (q̇, s) = T z, z = (t, s): N = ``V[:, rank:]`` and the particular
    solution's column, ``qdot_p`` with its part along N projected out (the same set of q̇), then s."""
    m = V.shape[0]
    k = m - rank
    T = np.zeros((m + 1, k + 1))
    for r in range(m):
        for c in range(k):
            T[r, c] = V[r, rank + c]
    qp = qdot_p.copy()
    for c in range(k):
        d = 0.0
        for r in range(m):
            d += V[r, rank + c] * qdot_p[r]
        for r in range(m):
            qp[r] -= d * V[r, rank + c]
    for r in range(m):
        T[r, k] = qp[r]
    T[m, k] = 1.0
    return T


@njit(cache=True)
def _reduced_rows(T, lo_y, hi_y, A_y, l_y, u_y):
    """The box on q̇ (rows [0, m)) and the rows ``l_y ≤ A_y y ≤ u_y`` as general rows in z:
    ``(A_z, l_z, u_z)`` with A_z = [T[:m]; A_y T]."""
    m = T.shape[0] - 1
    nz = T.shape[1]
    r = l_y.shape[0]
    A_z = np.zeros((m + r, nz))
    l_z = np.empty(m + r)
    u_z = np.empty(m + r)
    for i in range(m):
        for c in range(nz):
            A_z[i, c] = T[i, c]
        l_z[i] = lo_y[i]
        u_z[i] = hi_y[i]
    for j in range(r):
        for c in range(nz):
            acc = 0.0
            for b in range(m + 1):
                acc += A_y[j, b] * T[b, c]
            A_z[m + j, c] = acc
        l_z[m + j] = l_y[j]
        u_z[m + j] = u_y[j]
    return A_z, l_z, u_z


@njit(cache=True)
def without_task_rows(A_y, l_y, u_y, w_slack, n_hs, n_task):
    """``assemble_step``'s rows without its task rows ``[n_hs, n_hs + n_task)``: ``(A, l, u, w)``."""
    r = l_y.shape[0] - n_task
    A = np.empty((r, A_y.shape[1]))
    l = np.empty(r)
    u = np.empty(r)
    w = np.empty(r)
    for j in range(r):
        src = j if j < n_hs else j + n_task
        A[j] = A_y[src]
        l[j] = l_y[src]
        u[j] = u_y[src]
        w[j] = w_slack[src]
    return A, l, u, w


@njit(cache=True)
def solve_nullspace_into(J, xdot, qdot_p, H, g, H_rel, g_rel, lo_y, hi_y, A_y, l_y, u_y, w_slack, n_hs, n_task,
                         rank_rtol, max_iter, qdot, info):
    """:func:`solve_nullspace_basis_into` with N from the SVD of J (:func:`null_space`)."""
    _, _, V, rank = null_space(J, rank_rtol)
    solve_nullspace_basis_into(J, xdot, V, rank, qdot_p, H, g, H_rel, g_rel, lo_y, hi_y, A_y, l_y, u_y, w_slack, n_hs,
                               n_task, max_iter, qdot, info)


@njit(cache=True)
def solve_nullspace_step(qp, n_hs, n_task, V, rank, qdot_p, max_iter, y, row_on):
    """The step QP ``qp`` (:class:`~.step_records.StepQPData` of ``assemble_step``: the hard and safety rows
    first (``n_hs``), the ``n_task`` task rows, the soft rows) restricted to ``q̇ = s q̇_p + N t``
    (N = ``V[:, rank:]``) and solved by the dual active-set method, written back in the q̇ problem's terms.

    Stage 0 holds every row; where it is infeasible, stage 1 relaxes the soft rows (their slack weights,
    the objective ``H_relaxed, g_relaxed``). The box and the hard and safety rows are never relaxed: where
    stage 1 is infeasible too the status is :data:`~.qp.QP_INFEASIBLE` (the task cannot be held; the
    caller solves the q̇ problem).

    Outputs: ``y`` (m + 1,) = (s q̇_p + N t, s) (not clamped: it meets the box to the solver's rounding,
    ~1e-12 relative); ``row_on`` (rows of ``qp``,) 1.0 where a row binds (the reduced solve's rows
    ``[m, m + n_hs)`` and ``[m + n_hs, …)`` mapped past the task rows; the task rows, held as an identity:
    1.0). Returns the :class:`~.step_records.QPReport` with ``relax_from`` in ``qp``'s rows (all of them:
    nothing relaxed; ``n_hs + n_task``: the soft rows relaxed). ``max_iter ≤ 0``: 4·(variables + 2·rows)."""
    m = V.shape[0]
    A, l, u, w = without_task_rows(qp.A, qp.l, qp.u, qp.w_slack, n_hs, n_task)
    T, Hz, gz, lo_z, hi_z, A_z, l_z, u_z, rank = nullspace_problem_basis(V, rank, qdot_p, qp.H, qp.g, qp.lower,
                                                                         qp.upper, A, l, u)
    Hr, gr = reduce_objective(T, qp.H_relaxed, qp.g_relaxed)
    nz = T.shape[1]
    n_rows = l_z.shape[0]
    w_z = np.zeros(n_rows)
    for j in range(l.shape[0]):
        w_z[m + j] = w[j]
    fixed = m + n_hs  # rows never relaxed: the box rows, the hard and safety rows
    stages = np.array([n_rows, fixed], np.int64)[: (2 if fixed < n_rows else 1)]
    z = np.empty(nz)
    on_z = np.empty(n_rows)
    cap = max_iter if max_iter > 0 else 4 * (nz + 2 * n_rows)
    rep = solve_step_qp(StepQPData(Hz, gz, Hr, gr, lo_z, hi_z, A_z, l_z, u_z, stages, w_z), cap, z, on_z)
    for r in range(m + 1):
        acc = 0.0
        for c in range(nz):
            acc += T[r, c] * z[c]
        y[r] = acc
    r_y = qp.l.shape[0]
    for j in range(r_y):
        if j < n_hs:
            row_on[j] = on_z[m + j]
        elif j < n_hs + n_task:
            row_on[j] = 1.0 if rep.status == 0 else 0.0
        else:
            row_on[j] = on_z[m + j - n_task]
    relax_from = r_y if rep.relax_from >= n_rows else n_hs + n_task
    return QPReport(rep.status, rep.iterations, relax_from, rep.slack)


@njit(cache=True)
def solve_nullspace_basis_into(J, xdot, V, rank, qdot_p, H, g, H_rel, g_rel, lo_y, hi_y, A_y, l_y, u_y, w_slack,
                               n_hs, n_task, max_iter, qdot, info):
    """Reduce (:func:`nullspace_problem`) and solve by the dual active-set method (:mod:`.qp`), in one call.

    ``A_y … w_slack`` are ``assemble_step``'s rows with their slack weights, the task rows at
    ``[n_hs, n_hs + n_task)`` (dropped: held exactly on the subspace), the hard and safety rows before,
    the soft rows after. Stage 0 holds every row; where it is infeasible, stage 1 relaxes the soft rows
    (slack weights ``w_slack``, objective ``H_rel, g_rel`` as in :mod:`.step_qp`). The box and the hard
    and safety rows are never relaxed: where stage 1 is infeasible too, ``info[0]`` is
    :data:`~.qp.QP_INFEASIBLE` — the task cannot be held, the caller falls back to the full q̇ problem.

    Outputs: ``qdot`` (m,) = ``s q̇_p + N t`` (not clamped: it meets the box to the solver's rounding,
    ~1e-12 relative), ``info`` (:data:`NS_INFO_SIZE`,): status, iterations, relaxation (0 or 1), the
    largest slack, s, ‖J q̇ − s ẋ‖, rank J. ``max_iter ≤ 0``: 4·(variables + 2·rows). ``V`` (m, m), ``rank``:
    J's right singular vectors and rank (N = ``V[:, rank:]``; :func:`solve_nullspace_into` computes them)."""
    m = J.shape[1]
    qp = StepQPData(H, g, H_rel, g_rel, lo_y, hi_y, A_y, l_y, u_y, np.zeros(1, np.int64), w_slack)
    y = np.empty(m + 1)
    row_on = np.empty(l_y.shape[0])
    rep = solve_nullspace_step(qp, n_hs, n_task, V, rank, qdot_p, max_iter, y, row_on)
    for r in range(m):
        qdot[r] = y[r]
    s = y[m]
    path = 0.0
    for i in range(J.shape[0]):
        e = -s * xdot[i]
        for c in range(m):
            e += J[i, c] * qdot[c]
        path += e * e
    info[0] = rep.status
    info[1] = rep.iterations
    info[2] = 1.0 if rep.relax_from < l_y.shape[0] else 0.0
    info[3] = rep.slack
    info[4] = s
    info[5] = math.sqrt(path)
    info[6] = rank
