"""The step QP in the paper's coordinates (k + 1 variables), from Python, by any solver.

:mod:`pnskit.kernel.nullspace_qp` restricts the control step's QP (:mod:`.step_qp`, posed in
``y = (q̇, s)``) to the solutions of the task, ``q̇ = s q̇_p + N t`` (PNS, eq. 5; N the orthonormal
null-space basis of J from its SVD, as after eq. 13), where the task holds exactly: the box on q̇
and the rows (eq. 7 as inequalities) become general rows in ``z = (t, s)``, the objective is
criterion (6) with the speed term on that subspace, ``Tᵀ H T``. This module gives it

* :func:`reduce_step` — the reduced problem (:class:`ReducedProblem`) from what ``assemble_step``
  returns, for inspection and the library solvers;
* :func:`solve_step_nullspace` — the reduction and the compiled dual active-set solve in one call;
* :func:`solve_reduced` — one solve of a :class:`ReducedProblem` by the compiled method
  (``"active_set"``), proxsuite's dense ProxQP (``"proxqp"``), DAQP
  (``"daqp"``, its own API) or any qpsolvers backend by name (``via_qpsolvers=True``); every row is
  two-sided (``l ≤ C z ≤ u``), as those solvers take them;
* :class:`ReducedOutcome` — how it ended. :attr:`ReducedOutcome.INFEASIBLE` (and any outcome with
  :attr:`ReducedOutcome.fallback`) says the task cannot be held within the box and the hard and
  safety rows at any s ∈ [0, s_max]: the caller then solves the full q̇ problem, whose task rows it
  may relax (the compiled step does: :mod:`pnskit.kernel.control_step`).

Stages as in :mod:`.step_qp`: every row held; where that is infeasible, the soft rows relaxed (their
slack weights, the relaxed objective). The box and the hard and safety rows are never relaxed here.

Against today's q̇ problem. Where the task holds, the two differ only by today's task band
(``|J q̇ − s ẋ| ≤ TASK_TOLERANCE`` per row): today's optimum sits on the band's edge, using it to raise s;
with a zero band both give the same command (``tests/test_nullspace_qp.py``). The band also gives
today's problem room along a direction J has nearly lost (σ ≈ 0, the escape from a singular
configuration); here such a direction is free only when its σ ≤ ``rank_rtol``·σ_max (it then joins N):
the compiled step (:mod:`pnskit.kernel.control_step`) falls back there: it tries the reduced solve only where no
singular value was modified (rank J = 6 and the handled q̇_p is J⁺ẋ, the true task; the handled one would hold
``J q̇ = s J J_mod⁺ ẋ``, eq. 13's inaccuracy), and keeps the q̇ problem and its band near a singularity.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from ..errors import InputError, SolverError
from ..kernel.nullspace_qp import (
    NS_INFO_SIZE,
    nullspace_problem,
    reduce_objective,
    solve_nullspace_into,
    without_task_rows,
)
from ..kernel.qp import QP_INFEASIBLE, QP_ITERATION_CAP, QP_NOT_CONVEX, QP_OPTIMAL
from ..kernel.step_qp import solve_step_qp
from ..kernel.step_records import StepQPData

__all__ = ["ReducedOutcome", "ReducedProblem", "ReducedSolution", "reduce_step", "solve_reduced",
           "solve_step_nullspace",
           "DEFAULT_RANK_RTOL", "REDUCED_BACKENDS"]

#: Relative rank tolerance of J (σ_i > rtol·σ_max counts): numpy's ``matrix_rank`` rule for a 6 × 8 J.
DEFAULT_RANK_RTOL = 8 * float(np.finfo(float).eps)
#: Solvers :func:`solve_reduced` calls by their own API (others: ``via_qpsolvers=True``).
REDUCED_BACKENDS = ("active_set", "proxqp", "daqp")
_BIG = 1e20  # ProxQP's and DAQP's "no bound"


class ReducedOutcome(Enum):
    """How a solve of the reduced QP ended."""

    #: The task held, every row met.
    HELD = "held"
    #: The task held, the soft rows relaxed (the box, hard and safety rows met).
    SOFT_RELAXED = "soft_relaxed"
    #: Proven infeasible: no (t, s) meets the box and the hard and safety rows — fall back to the q̇ problem.
    INFEASIBLE = "infeasible"
    #: The solver stopped at its iteration cap.
    ITERATION_CAP = "iteration_cap"
    #: The reduced H is not (numerically) positive definite.
    NOT_CONVEX = "not_convex"
    #: A library found no solution without saying why.
    NO_SOLUTION = "no_solution"

    @property
    def fallback(self) -> bool:
        """No command from this solve: the caller solves the full q̇ problem."""
        return self not in (ReducedOutcome.HELD, ReducedOutcome.SOFT_RELAXED)


_OF_STATUS = {QP_INFEASIBLE: ReducedOutcome.INFEASIBLE, QP_ITERATION_CAP: ReducedOutcome.ITERATION_CAP,
              QP_NOT_CONVEX: ReducedOutcome.NOT_CONVEX}


@dataclass(frozen=True, slots=True)
class ReducedProblem:
    """The step QP on ``z = (t, s)`` (:func:`pnskit.kernel.nullspace_qp.nullspace_problem`).

    Attributes:
        T: (m + 1, k + 1) ``y = (q̇, s) = T z``. H, g: the objective on z (stage 0).
        H_relaxed, g_relaxed: the objective of the stage with the soft rows relaxed.
        lower, upper: (k + 1,) bounds on z (t free; 0 ≤ s ≤ s_max).
        A, l, u: the rows ``l ≤ A z ≤ u``: the m box rows, the hard and safety rows, then the soft rows.
        w_slack: (rows,) slack weight of each row when relaxed (0 for those never relaxed).
        fixed: rows ``< fixed`` are never relaxed (the box, hard and safety rows).
        rank: rank J (k = m − rank). J, xdot: the task, for the path error.
    """

    T: np.ndarray
    H: np.ndarray
    g: np.ndarray
    H_relaxed: np.ndarray
    g_relaxed: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    A: np.ndarray
    l: np.ndarray
    u: np.ndarray
    w_slack: np.ndarray
    fixed: int
    rank: int
    J: np.ndarray
    xdot: np.ndarray


@dataclass(frozen=True, slots=True)
class ReducedSolution:
    """A solve of the reduced QP.

    Attributes:
        qdot: (m,) ``s q̇_p + N t`` (``None`` where :attr:`ReducedOutcome.fallback`).
        task_scale: s. path_error: ‖J q̇ − s ẋ‖ (0 to rounding with q̇_p = J⁺ẋ; the handling's
            inaccuracy of eq. 13 with the handled q̇_p). z: (k + 1,) (t, s).
        outcome: :class:`ReducedOutcome`. iterations: the solver's (0 where it reports none).
        slack: the largest soft-row slack. backend: the solver's name.
    """

    qdot: np.ndarray | None
    task_scale: float
    path_error: float
    z: np.ndarray | None
    outcome: ReducedOutcome
    iterations: int
    slack: float
    backend: str


def _rank_rtol(rank_rtol: float | None) -> float:
    r = DEFAULT_RANK_RTOL if rank_rtol is None else rank_rtol
    if not (isinstance(r, float | int) and np.isfinite(r) and 0.0 < r < 1.0):
        raise InputError(f"rank_rtol must be a float in (0, 1), got {rank_rtol!r}")
    return float(r)


def reduce_step(J: np.ndarray, xdot: np.ndarray, qdot_p: np.ndarray, H: np.ndarray, g: np.ndarray,
                H_relaxed: np.ndarray, g_relaxed: np.ndarray, lower: np.ndarray, upper: np.ndarray, A: np.ndarray,
                l: np.ndarray, u: np.ndarray, w_slack: np.ndarray, n_hs: int, n_task: int,
                rank_rtol: float | None = None) -> ReducedProblem:
    """The reduced problem of ``assemble_step``'s step QP on y (its ``H, g, H_relaxed, g_relaxed, lo_y, hi_y,
    A_y, l_y, u_y, w_slack``; the hard and safety rows first (``n_hs``), then the ``n_task`` task rows —
    dropped, held exactly on the subspace — then the soft rows). ``qdot_p``: the handled particular
    solution, q̇_unc or J⁺ẋ (module doc of :mod:`pnskit.kernel.nullspace_qp`)."""
    rt = _rank_rtol(rank_rtol)
    m = J.shape[1]
    A_, l_, u_, w_ = without_task_rows(A, l, u, w_slack, int(n_hs), int(n_task))
    T, Hz, gz, lo_z, hi_z, A_z, l_z, u_z, rank = nullspace_problem(J, np.ascontiguousarray(qdot_p, dtype=float), H, g,
                                                                   lower, upper, A_, l_, u_, rt)
    Hr, gr = reduce_objective(T, H_relaxed, g_relaxed)
    w_z = np.zeros(len(l_z))
    w_z[m:] = w_
    return ReducedProblem(T, Hz, gz, Hr, gr, lo_z, hi_z, A_z, l_z, u_z, w_z, m + int(n_hs), int(rank), J, xdot)


def solve_reduced(problem: ReducedProblem, backend: str = "active_set", max_iter: int | None = None,
                  via_qpsolvers: bool = False) -> ReducedSolution:
    """Solve the reduced QP (module doc) by ``backend``: ``"active_set"`` (compiled,
    :func:`pnskit.kernel.step_qp.solve_step_qp` on the reduced arrays), ``"proxqp"`` (proxsuite's dense API),
    ``"daqp"`` (daqp's API), or with ``via_qpsolvers`` any solver qpsolvers has installed, by name.
    ``max_iter``: the iteration cap (default 4·(variables + 2·rows) for the active-set method, 4 × that for
    ProxQP; DAQP keeps its own)."""
    if max_iter is not None and not (isinstance(max_iter, int) and max_iter > 0):
        raise InputError(f"max_iter must be a positive integer, got {max_iter!r}")
    if via_qpsolvers:
        import qpsolvers

        if backend not in qpsolvers.available_solvers:
            raise InputError(f"qpsolvers has no installed solver {backend!r}; installed: "
                             f"{', '.join(qpsolvers.available_solvers)}")
    elif backend not in REDUCED_BACKENDS:
        raise InputError(f"reduced QP backend {backend!r} is not one of {', '.join(REDUCED_BACKENDS)} "
                         "(other solvers: via_qpsolvers=True)")
    elif backend == "active_set":
        return _active_set(problem, max_iter)
    name = f"{backend} (qpsolvers)" if via_qpsolvers else backend
    iters = 0
    for relax in (False, True):
        if relax and problem.fixed >= len(problem.l):
            break
        H, g, C, lo, hi, nz = _stage(problem, relax)
        x, it, outcome = _library(backend, via_qpsolvers, H, g, C, lo, hi, max_iter)
        iters += it
        if x is not None:
            slack = float(x[nz:].max(initial=0.0))
            return _lifted(problem, x[:nz], ReducedOutcome.SOFT_RELAXED if relax else ReducedOutcome.HELD, iters,
                           slack, name)
        if outcome is not ReducedOutcome.INFEASIBLE:
            return ReducedSolution(None, 0.0, 0.0, None, outcome, iters, 0.0, name)
    return ReducedSolution(None, 0.0, 0.0, None, ReducedOutcome.INFEASIBLE, iters, 0.0, name)


def solve_step_nullspace(J: np.ndarray, xdot: np.ndarray, qdot_p: np.ndarray, H: np.ndarray, g: np.ndarray,
                         H_relaxed: np.ndarray, g_relaxed: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                         A: np.ndarray, l: np.ndarray, u: np.ndarray, w_slack: np.ndarray, n_hs: int, n_task: int,
                         rank_rtol: float | None = None, max_iter: int | None = None) -> ReducedSolution:
    """:func:`reduce_step` and the compiled solve in one compiled call
    (:func:`pnskit.kernel.nullspace_qp.solve_nullspace_into`; arguments as :func:`reduce_step`)."""
    if max_iter is not None and not (isinstance(max_iter, int) and max_iter > 0):
        raise InputError(f"max_iter must be a positive integer, got {max_iter!r}")
    qdot = np.empty(J.shape[1])
    info = np.empty(NS_INFO_SIZE)
    solve_nullspace_into(J, xdot, np.ascontiguousarray(qdot_p, dtype=float), H, g, H_relaxed, g_relaxed, lower,
                         upper, A, l, u, w_slack, int(n_hs), int(n_task), _rank_rtol(rank_rtol), max_iter or 0,
                         qdot, info)
    return _from_info(qdot, info, None)


def _from_info(qdot: np.ndarray, info: np.ndarray, z: np.ndarray | None) -> ReducedSolution:
    status = int(info[0])
    if status != QP_OPTIMAL:
        return ReducedSolution(None, 0.0, 0.0, None, _OF_STATUS[status], int(info[1]), 0.0, "active_set")
    outcome = ReducedOutcome.SOFT_RELAXED if info[2] > 0 else ReducedOutcome.HELD
    return ReducedSolution(qdot, float(info[4]), float(info[5]), z, outcome, int(info[1]), float(info[3]),
                           "active_set")


def _active_set(p: ReducedProblem, max_iter: int | None) -> ReducedSolution:
    nz, r = p.T.shape[1], len(p.l)
    stages = np.array([r, p.fixed] if p.fixed < r else [r], np.int64)
    z, row_on = np.empty(nz), np.empty(r)
    rep = solve_step_qp(StepQPData(p.H, p.g, p.H_relaxed, p.g_relaxed, p.lower, p.upper, p.A, p.l, p.u, stages,
                                   p.w_slack), max_iter or 4 * (nz + 2 * r), z, row_on)
    y = p.T @ z
    q, s = y[:-1], float(y[-1])
    info = np.array([rep.status, rep.iterations, float(rep.relax_from < r), rep.slack, s,
                     float(np.linalg.norm(p.J @ q - s * p.xdot)), p.rank])
    return _from_info(q, info, z)


def _lifted(problem: ReducedProblem, z: np.ndarray, outcome: ReducedOutcome, iters: int, slack: float,
            name: str) -> ReducedSolution:
    y = problem.T @ z
    q, s = y[:-1], float(y[-1])
    path = float(np.linalg.norm(problem.J @ q - s * problem.xdot))
    return ReducedSolution(q, s, path, z, outcome, iters, slack, name)


def _stage(p: ReducedProblem, relax: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """``(H, g, C, lo, hi, nz)`` of ``lo ≤ C x ≤ hi`` on x = z (stage 0) or (z, σ) with one slack per soft row
    (``l ≤ a z + σ``, ``a z − σ ≤ u``, ``σ ≥ 0``); the bounds on z as rows; rows without a finite bound dropped."""
    nz = p.T.shape[1]
    bound_rows = np.eye(nz)
    if not relax:
        C = np.vstack([p.A, bound_rows])
        lo, hi = np.concatenate([p.l, p.lower]), np.concatenate([p.u, p.upper])
        H, g = p.H, p.g
    else:
        soft = np.arange(p.fixed, len(p.l))
        ns = len(soft)
        nv = nz + ns
        H = np.zeros((nv, nv))
        H[:nz, :nz] = p.H_relaxed
        H[nz:, nz:] = np.diag(p.w_slack[soft])
        g = np.concatenate([p.g_relaxed, np.zeros(ns)])
        E = np.eye(ns)
        C = np.vstack([np.hstack([p.A[: p.fixed], np.zeros((p.fixed, ns))]),
                       np.hstack([p.A[soft], E]), np.hstack([p.A[soft], -E]),
                       np.hstack([bound_rows, np.zeros((nz, ns))]), np.hstack([np.zeros((ns, nz)), E])])
        inf = np.full(ns, np.inf)
        lo = np.concatenate([p.l[: p.fixed], p.l[soft], -inf, p.lower, np.zeros(ns)])
        hi = np.concatenate([p.u[: p.fixed], inf, p.u[soft], p.upper, inf])
    keep = np.isfinite(lo) | np.isfinite(hi)
    return H, g, C[keep], lo[keep], hi[keep], nz


def _library(backend: str, via_qpsolvers: bool, H: np.ndarray, g: np.ndarray, C: np.ndarray, lo: np.ndarray,
             hi: np.ndarray, max_iter: int | None) -> tuple[np.ndarray | None, int, ReducedOutcome]:
    """One stage ``min ½xᵀHx + gᵀx, lo ≤ C x ≤ hi`` by a library: ``(x or None, iterations, outcome)``."""
    eq = lo == hi
    # the same problem in x = D x̃, D = diag(H_ii^(−1/2)) (H_ii > 0: H is positive definite), rows of unit
    # norm: measured, ProxQP reaches its cap on half as many recorded steps as unscaled (dividing the
    # objective by ‖D g‖∞ as well made it declare more feasible problems infeasible)
    d = 1.0 / np.sqrt(np.maximum(np.diag(H), 1e-300))
    Hs, gs, Cs = H * np.outer(d, d), g * d, C * d
    nrm = np.linalg.norm(Cs, axis=1)
    nrm = np.where(nrm > 0.0, nrm, 1.0)  # a zero row: 0 ∈ [lo, hi] holds or fails as it stands
    Cs, los, his = Cs / nrm[:, None], lo / nrm, hi / nrm
    try:
        if via_qpsolvers:
            x, it, outcome = _qpsolvers(backend, Hs, gs, Cs, los, his, eq, max_iter)
        elif backend == "proxqp":
            x, it, outcome = _proxqp(Hs, gs, Cs, los, his, eq, max_iter)
        else:
            x, it, outcome = _daqp(Hs, gs, Cs, los, his, eq, max_iter)
    except (ValueError, RuntimeError, ArithmeticError) as exc:  # a library's own failure: name it
        raise SolverError(f"reduced QP backend {backend!r} raised {type(exc).__name__}: {exc}") from exc
    return (None if x is None else x * d), it, outcome


def _finite(x: np.ndarray) -> np.ndarray | None:
    x = np.asarray(x, dtype=float)
    return x if np.isfinite(x).all() else None


def _proxqp(H, g, C, lo, hi, eq, max_iter):
    import proxsuite

    px = proxsuite.proxqp
    ineq = ~eq
    res = px.dense.solve(H, g, C[eq] if eq.any() else None, lo[eq] if eq.any() else None, C[ineq],
                         np.clip(lo[ineq], -_BIG, _BIG), np.clip(hi[ineq], -_BIG, _BIG), eps_abs=1e-9, eps_rel=0.0,
                         max_iter=max_iter or 4 * 4 * (H.shape[0] + 2 * len(lo)),
                         initial_guess=px.InitialGuess.NO_INITIAL_GUESS)
    st, it = res.info.status, int(res.info.iter)
    if st == px.QPSolverOutput.PROXQP_SOLVED:
        x = _finite(res.x)
        return x, it, ReducedOutcome.HELD if x is not None else ReducedOutcome.NO_SOLUTION
    if st == px.QPSolverOutput.PROXQP_MAX_ITER_REACHED:
        return None, it, ReducedOutcome.ITERATION_CAP
    if st == px.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE:  # its own verdict, not always right (bench_step_qp)
        return None, it, ReducedOutcome.INFEASIBLE
    return None, it, ReducedOutcome.NO_SOLUTION


#: DAQP's exit flags (daqp's ``types.h``): −1 primal infeasible, −4 iteration limit.
_DAQP_INFEASIBLE, _DAQP_ITERLIMIT = -1, -4


def _daqp(H, g, C, lo, hi, eq, max_iter):
    from ctypes import c_int

    import daqp  # type: ignore[import-not-found]

    sense = np.where(eq, 5, 0).astype(c_int)  # 5: an equality row (as qpsolvers' DAQP interface)
    kw = {} if max_iter is None else {"iter_limit": max_iter}
    x, _, flag, info = daqp.solve(np.ascontiguousarray(H), np.ascontiguousarray(g), np.ascontiguousarray(C),
                                  np.clip(hi, -1e30, 1e30), np.clip(lo, -1e30, 1e30), sense, **kw)
    it = int(info.get("iterations", 0))
    if flag > 0:
        xs = _finite(x)
        return xs, it, ReducedOutcome.HELD if xs is not None else ReducedOutcome.NO_SOLUTION
    if flag == _DAQP_INFEASIBLE:
        return None, it, ReducedOutcome.INFEASIBLE
    return None, it, ReducedOutcome.ITERATION_CAP if flag == _DAQP_ITERLIMIT else ReducedOutcome.NO_SOLUTION


def _qpsolvers(backend, H, g, C, lo, hi, eq, max_iter):
    import qpsolvers

    ineq = ~eq
    up, dn = ineq & np.isfinite(hi), ineq & np.isfinite(lo)
    G = np.vstack([C[up], -C[dn]])
    h = np.concatenate([hi[up], -lo[dn]])
    kw: dict = {}
    if backend == "proxqp":
        kw = {"eps_abs": 1e-9, "eps_rel": 0.0, "backend": "dense",
              "max_iter": max_iter or 4 * 4 * (H.shape[0] + 2 * len(lo))}
    elif backend == "daqp" and max_iter is not None:
        kw = {"iter_limit": max_iter}
    problem = qpsolvers.Problem(H, g, G if len(h) else None, h if len(h) else None,
                                C[eq] if eq.any() else None, lo[eq] if eq.any() else None)
    sol = qpsolvers.solve_problem(problem, solver=backend, **kw)
    info = sol.extras.get("info") if isinstance(sol.extras, dict) else None
    it = int(getattr(info, "iter", 0)) if info is not None else 0
    if sol.found and sol.x is not None:
        x = _finite(sol.x)
        return x, it, ReducedOutcome.HELD if x is not None else ReducedOutcome.NO_SOLUTION
    return None, it, ReducedOutcome.NO_SOLUTION
