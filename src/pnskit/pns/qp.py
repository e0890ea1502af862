"""The null-space QP of PNS (paper, eqs. 6–7) on proxsuite's dense ProxQP.

With ``q̇ = q̇_p + N t`` (``N`` orthonormal, ``k = m − p`` columns) the
criterion (6) ``½‖B q̇ − z_r‖²`` becomes, up to a constant,

    min_t  ½ tᵀ H t + gᵀ t,   H = Nᵀ BᵀB N  (k × k, SPD),   g = Nᵀ Bᵀ (B q̇_p − z_r),

subject to the equality rows of eq. (7), written here as ``A_t t = b_t`` (a
row ``a q̇ = β`` on the joint velocity becomes ``(a N) t = β − a q̇_p``), and,
beyond the paper, optional inequality rows ``l ≤ C t ≤ u`` (velocity boxes
``−v_max ≤ q̇_p + N t ≤ v_max`` give ``C = N``).

:class:`NullSpaceQP` keeps one ``proxsuite.proxqp.dense.QP`` per problem
shape ``(k, n_eq, n_in)`` (an object is re-initialised only when the shape
changes, i.e. it is created once per shape and then only updated) and
warm-starts each from its previous result. Without any row the problem has
the closed form ``H t = −g``, solved explicitly for k ≤ 2 (Cramer's rule on the
SPD H), by a Cholesky solve (LAPACK ``dposv``) for larger k — or ``t = −g`` when
``H = I`` (``B = I``) — instead of calling the QP solver.

Another QP backend can be chosen for the general case (rows present):
``NullSpaceQP(backend="daqp")`` — any solver name in ``qpsolvers.available_solvers``
— solves each problem through ``qpsolvers.solve_problem`` (one call per problem,
no reuse; ``backend_options`` are passed to the solver). The default
``backend="proxsuite"`` is the reused, warm-started dense ProxQP above, which is
what the per-step timings of the README measure.

Infeasibility: the equality rows handed in are linearly independent and at
most ``k`` (the solver selects them), so equalities alone are always
feasible; only their combination with inequality rows can be infeasible.
:meth:`NullSpaceQP.solve` then reports ``infeasible=True`` and returns the
equality-only solution (policy "equalities first", see the solver).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import proxsuite
import scipy.linalg.lapack as _lapack

from ..errors import InputError, SolverError

__all__ = ["QPSolution", "NullSpaceQP", "solve_unconstrained", "DEFAULT_BACKEND", "available_backends"]

#: The default backend: proxsuite's dense ProxQP, one object per problem shape, warm-started.
DEFAULT_BACKEND = "proxsuite"

_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_INFEASIBLE = (
    proxsuite.proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE,
    proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE,
)


@dataclass(slots=True)
class QPSolution:
    """Result of one null-space QP.

    Attributes:
        t: (k,) null-space coordinates.
        status: ``"closed_form"``, ``"proxqp"`` (solved) or ``"proxqp:<status>"``;
            with a qpsolvers backend ``"qpsolvers:<name>"`` (solved) or
            ``"qpsolvers:<name>:not_solved->…"``.
        iterations: ProxQP iterations (0 for the closed form and qpsolvers backends).
        infeasible: the equality and inequality rows could not hold together;
            ``t`` then solves the equality-only problem.
    """

    t: np.ndarray
    status: str
    iterations: int = 0
    infeasible: bool = False


def solve_unconstrained(H: np.ndarray, g: np.ndarray, identity: bool = False) -> np.ndarray:
    """Minimiser of ``½ tᵀHt + gᵀt`` for SPD ``H``: ``t = −H⁻¹ g`` (``−g`` if ``identity``)."""
    if identity:
        return -g
    k = g.shape[0]
    if k == 0:
        return g.copy()
    if k <= 2:
        # Explicit inverse of an SPD 1×1 / 2×2 (Cramer): ~10× cheaper than a LAPACK
        # call through f2py at this size; falls through when not clearly SPD.
        h = H.tolist()
        gl = g.tolist()
        if k == 1 and h[0][0] > 0.0:
            return np.array([-gl[0] / h[0][0]])
        if k == 2:
            a, b, d = h[0][0], h[0][1], h[1][1]
            det = a * d - b * b
            if a > 0.0 and det > 1e-12 * a * d:
                return np.array([(b * gl[1] - d * gl[0]) / det, (b * gl[0] - a * gl[1]) / det])
    _, x, info = _lapack.dposv(H, -g)
    if info != 0:  # not SPD numerically: fall back to least squares
        x = -np.linalg.lstsq(H, g, rcond=None)[0]
    return x


def available_backends() -> tuple[str, ...]:
    """Names ``NullSpaceQP(backend=...)`` accepts: ``"proxsuite"`` then qpsolvers' installed solvers."""
    import qpsolvers

    return (DEFAULT_BACKEND, *qpsolvers.available_solvers)


class NullSpaceQP:
    """QPs in null-space coordinates; by default proxsuite dense QPs, reused and
    warm-started across steps.

    Args:
        backend: ``"proxsuite"`` (default: the reused, warm-started dense ProxQP) or
            the name of any solver in ``qpsolvers.available_solvers`` (e.g. ``"daqp"``,
            ``"quadprog"``, ``"osqp"``, ``"proxqp"`` through qpsolvers), used for every
            problem that has rows; the row-free case is always the closed form.
            An unknown name raises :class:`~pnskit.errors.InputError` listing the
            installed ones.
        backend_options: keyword arguments for a qpsolvers backend (solver-specific,
            e.g. tolerances); not accepted with the default backend, whose settings are
            the arguments below.
        eps_abs: ProxQP absolute tolerance (rows are met to about this).
        max_iter, max_iter_in: ProxQP outer/inner iteration caps. Feasible
            problems here (k = 2 variables, ≤ 2 + 2m rows) converge in a few
            iterations; the caps bound the time spent on infeasible box
            problems (ProxQP's default inner cap of 1500 made them cost ~70 ms).
            Not converging within the caps is treated like infeasibility
            (equalities-first fallback, reported); on random tests this agreed
            with an exact LP feasibility check in every case.
    """

    def __init__(
        self,
        eps_abs: float = 1e-12,
        max_iter: int = 50,
        max_iter_in: int = 50,
        *,
        backend: str = DEFAULT_BACKEND,
        backend_options: Mapping[str, Any] | None = None,
    ) -> None:
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self.max_iter_in = int(max_iter_in)
        self._solvers: dict[tuple[int, int, int], Any] = {}  # proxsuite.proxqp.dense.QP per shape
        if not isinstance(backend, str):
            raise InputError(f"backend must be a solver name (str), got {type(backend).__name__}")
        self.backend = backend
        self.backend_options = dict(backend_options or {})
        if backend == DEFAULT_BACKEND:
            if self.backend_options:
                raise InputError("backend_options are for qpsolvers backends; the default "
                                 "proxsuite backend takes eps_abs, max_iter and max_iter_in")
        else:
            import qpsolvers  # imported only for this backend (0.5 s)

            if backend not in qpsolvers.available_solvers:
                raise InputError(
                    f"unknown QP backend {backend!r}; available: {DEFAULT_BACKEND!r} (default, reused "
                    f"dense ProxQP) or a qpsolvers solver installed here: {', '.join(qpsolvers.available_solvers)}"
                )

    def _new_proxqp(self, k: int, n_eq: int, n_in: int) -> Any:
        """A dense ProxQP with this object's settings (not initialised)."""
        qp = proxsuite.proxqp.dense.QP(k, n_eq, n_in)
        qp.settings.eps_abs = self.eps_abs
        qp.settings.eps_rel = 0.0
        # Without the duality-gap test ProxQP can stop with small residuals but a point
        # up to 1e-5 from the optimum (seen on random 3-variable box problems). A gap
        # below 1e-10 is not always reachable in 50 iterations (rounding of the objective).
        qp.settings.check_duality_gap = True
        qp.settings.eps_duality_gap_abs = max(self.eps_abs, 1e-10)
        qp.settings.eps_duality_gap_rel = 0.0
        qp.settings.max_iter = self.max_iter
        qp.settings.max_iter_in = self.max_iter_in
        qp.settings.verbose = False
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    def _solver(self, k: int, n_eq: int, n_in: int, H, g, A, b, C, l, u) -> tuple[Any, bool]:
        key = (k, n_eq, n_in)
        qp = self._solvers.get(key)
        if qp is None:
            qp = self._new_proxqp(k, n_eq, n_in)
            qp.init(H, g, A, b, C, l, u)
            self._solvers[key] = qp
            return qp, True
        qp.update(H, g, A, b, C, l, u)
        return qp, False

    def solve(
        self,
        H: np.ndarray,
        g: np.ndarray,
        A: np.ndarray | None = None,
        b: np.ndarray | None = None,
        C: np.ndarray | None = None,
        l: np.ndarray | None = None,
        u: np.ndarray | None = None,
    ) -> QPSolution:
        """Solve ``min ½tᵀHt + gᵀt`` s.t. ``A t = b``, ``l ≤ C t ≤ u`` (any part may be ``None``).

        Equality rows must be linearly independent (the PNS solver guarantees it).
        If the inequality rows make the problem infeasible the equality-only
        solution is returned with ``infeasible=True``.
        """
        k = g.shape[0]
        n_eq = 0 if A is None else A.shape[0]
        n_in = 0 if C is None else C.shape[0]
        if n_eq == 0 and n_in == 0:
            return QPSolution(solve_unconstrained(H, g), "closed_form")
        if n_eq == 0:
            A = b = None
        if n_in == 0:
            C = l = u = None
        if self.backend != DEFAULT_BACKEND:
            return self._solve_qpsolvers(H, g, A, b, C, l, u)
        qp, _ = self._solver(k, n_eq, n_in, H, g, A, b, C, l, u)
        qp.solve()
        res = qp.results  # each attribute access builds a wrapper: fetch once
        info = res.info
        status = info.status
        if status == _SOLVED:
            return QPSolution(res.x.copy(), "proxqp", info.iter)  # res.x is a view into the solver
        iters = int(info.iter)
        if status != _SOLVED:
            # A reused object carries the previous problems' state (warm start and
            # proximal parameters), which can stall it or mis-detect infeasibility
            # after a very different problem (e.g. after an infeasible step): retry
            # once on a fresh object, which then replaces the reused one.
            qp = self._new_proxqp(k, n_eq, n_in)
            qp.init(H, g, A, b, C, l, u)
            qp.solve()
            self._solvers[(k, n_eq, n_in)] = qp
            status = qp.results.info.status
            iters += int(qp.results.info.iter)
        if status == _SOLVED:
            return QPSolution(qp.results.x.copy(), "proxqp", iters)
        if n_in and status in _INFEASIBLE:
            inner = self.solve(H, g, A, b)
            return QPSolution(inner.t, f"proxqp:{status.name}->equalities_only", iters + inner.iterations, True)
        if n_in:
            # Not solved for another reason (iteration limit): keep the equalities, report it.
            inner = self.solve(H, g, A, b)
            return QPSolution(inner.t, f"proxqp:{status.name}->equalities_only", iters + inner.iterations, True)
        # Equality-only problem not solved (should not happen: rows independent, H SPD).
        assert A is not None and b is not None  # n_eq > 0 here (rows present, none inequality)
        t = _equality_kkt(H, g, A, b)
        return QPSolution(t, f"proxqp:{status.name}->kkt", iters)

    def _solve_qpsolvers(self, H, g, A, b, C, l, u) -> QPSolution:
        """One problem through ``qpsolvers.solve_problem`` with ``self.backend``.

        ``l ≤ C t ≤ u`` becomes ``G t ≤ h`` with ``G = [C; −C]``, ``h = [u; −l]``
        (infinite sides dropped). Not solved with inequality rows: the equality-only
        solution, reported infeasible (as for ProxQP). A backend that raises gives a
        :class:`~pnskit.errors.SolverError` naming it.
        """
        import qpsolvers

        G = h = None
        if C is not None:
            up, lo = np.isfinite(u), np.isfinite(l)
            G = np.vstack([C[up], -C[lo]])
            h = np.concatenate([u[up], -l[lo]])
            if G.shape[0] == 0:
                G = h = None
        problem = qpsolvers.Problem(H, g, G, h, A, b)
        try:
            sol = qpsolvers.solve_problem(problem, solver=self.backend, **self.backend_options)
        except Exception as exc:  # the backends raise their own types
            raise SolverError(f"QP backend {self.backend!r} failed: {type(exc).__name__}: {exc}") from exc
        name = f"qpsolvers:{self.backend}"
        if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)):
            return QPSolution(np.asarray(sol.x, dtype=float).copy(), name)
        if C is not None:
            inner = self.solve(H, g, A, b)
            return QPSolution(inner.t, f"{name}:not_solved->equalities_only", inner.iterations, True)
        assert A is not None and b is not None  # equality rows only
        return QPSolution(_equality_kkt(H, g, A, b), f"{name}:not_solved->kkt")


def _equality_kkt(H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Direct KKT solve of the equality-constrained QP (fallback only)."""
    k, ne = H.shape[0], A.shape[0]
    K = np.zeros((k + ne, k + ne))
    K[:k, :k] = H
    K[:k, k:] = A.T
    K[k:, :k] = A
    rhs = np.concatenate([-g, b])
    return np.linalg.lstsq(K, rhs, rcond=None)[0][:k]
