"""One control step as one small QP: envelope > hard > safety > task > criterion (6) (beyond the paper).

The paper's PNS step is a closed form (eqs. 12–13 and the null-space optimum of criterion 6):
``q̇_unc = q̇_p + N t*``. A controller of a real arm must also keep every command inside the
envelope box (:mod:`.envelope`), hold the constraint rows (:mod:`.constraint`) and, when the
task cannot be followed as commanded, give way in the right order: first *slow down along the
path* — a time-scale s ∈ [0, 1] of the commanded twist ẋ, so that the planner's reference waits
and E stays on the path — and only then leave the path. This module poses it as one QP in the joint velocity q̇ and the
time-scale s (m + 1 variables):

    min  ½ ‖B q̇ − z_r‖² + ½ W_s (1 − s)²            criterion (6); E as fast as commanded
    s.t. lo ≤ q̇ ≤ hi,  0 ≤ s ≤ 1                    the envelope box, tightened by the single-joint rows
         lower ≤ A q̇ ≤ upper                        the hard rows, then the safety rows (:mod:`.constraint`)
         |J q̇ − s ẋ| ≤ 4·10⁻⁷                       the task: E moves along ẋ at the scale s (per row)

(for ẋ = 0 the task is ``J q̇ = 0``, E held still). The task uses the true J, not the handled one of
eq. (13): near a singularity the arm slows down along the path instead of drifting off it ("the
task waits while the null space leaves the map").

Why this is the published method where nothing binds. The objective is criterion (6) itself; with
J regular the affine set {J q̇ = ẋ} is the PNS set {q̇_p + N t}, so at s = 1 the QP returns the PNS
optimum among the feasible solutions, and when q̇_unc meets the box and the rows and no singular
value was modified (eq. 12), q̇_unc itself is returned without a solve (``status="closed_form"``).
At a singularity the true task's null space is larger than PNS's: criterion (6) then also keeps
the extra direction (the lost one, v_min) at rest instead of the handled particular solution's
fast motion along it, whose second-order effect moves E off the path.

The speed weight ``W_s = 10⁸ b̄² (1 + ‖q̇_unc‖² + ‖box‖²)`` (b̄² the mean of B², ‖box‖ the largest
speed the box allows) is far above the criterion's pull on s (at most about ‖B(Bq̇ − z_r)‖·‖∂q̇/∂s‖),
so s is the largest feasible scale (within ≈ 10⁻⁸ where that is near 1) and the criterion chooses
among the solutions at that scale. All of H is diagonal (B², W_s): the problem is well scaled.

Priorities and relaxation. Everything above is held exactly when it can be. When the rows
contradict each other within the box (the dual active-set method proves infeasibility), the
lowest level is relaxed first, each of its rows with a slack variable (:mod:`pnskit.kernel.step_qp`):
first the task rows (E leaves the path in least squares, weight ``w_path = 10¹⁰ b̄²/σ_max²`` per
(m/s)², and the speed weight drops to ``w_path ‖ẋ‖²/10⁶``: the path outranks speed; the task rows' slacks are
the path error itself, so they enter the objective as ``½ w_path ‖J q̇ − s ẋ‖²`` instead, up to the band of
±4·10⁻⁷ m/s: :func:`pnskit.kernel.control_step.task_penalised`), then the safety rows
(weight 10¹⁴ b̄² per (rad/s)², unit-norm rows), then the hard rows (10¹⁸ b̄²). The box is never
relaxed. The soft rows (the escapes from the map and from low conditioning: below the task) are
relaxed first and, in every stage that relaxes the task, left out: an escape is made in the task's
solutions only, it never trades its slack against the path (kept with its slack, it moved E by
1–3 cm/s while the task waited at an exact singularity; :func:`pnskit.kernel.control_step.task_penalised`).
A row on one joint never enters the QP: it tightens the box, hard rows first, each
clamped into what the levels above it leave (the envelope outranks a hard row, a hard row a
safety row), so the box stays non-empty.

Solvers (``backend``, ``PNS(arm, qp=…)``). ``"active_set"`` (default) — the compiled Goldfarb–Idnani
method of :mod:`pnskit.kernel.qp`, assembly and solve in one call, finite termination, no warm start:
the 1 kHz path. Any other name is a QP solver reached through **qpsolvers**, the gateway Pink uses
(``pink.solve_ik(..., solver="osqp")``): each stage's problem ``C y ≥ b``
(:func:`pnskit.kernel.step_qp.step_constraints`) goes to ``qpsolvers.solve_problem(qpsolvers.Problem(P, q,
G, h, A, b, lb, ub), solver=name)`` — single-variable rows as the bounds ``lb ≤ y ≤ ub``, the other
inequalities as ``G y ≤ h``, the equalities as ``A y = b`` — and its multipliers ``Solution.z``,
``z_box``, ``y`` are mapped back to those of ``C y ≥ b`` (:func:`library_solve`), which say which rows
bind. :func:`available_backends` (also ``BACKENDS``) lists the compiled solver and every solver
qpsolvers finds installed; an unknown name or a solver that is not installed is an
:class:`~pnskit.errors.InputError` when the :class:`StepQP` (the ``PNS``) is built, naming both. A stage
whose solver finds no solution (``Solution.found`` false) is relaxed further like an infeasible one;
if even the last stage (every row relaxed) has none, the command is the closed form clamped into the
box, with the status ``"<name>:infeasible"`` and the rows it misses reported as relaxed — no NaN goes on.
``"proxqp"`` calls proxsuite's dense ProxQP directly (:func:`proxsuite_solve`): the same solver, with
less overhead per solve than through qpsolvers (``via_qpsolvers=True``) and, with the box as rows
rather than bounds, more steps where it holds the task (``benchmarks/bench_step_qp.py``); a fresh
solve each step, at most ``max_iter`` iterations, no initial guess carried over. DAQP (a dual
active-set method in C, ``"daqp"``) goes through qpsolvers with its defaults. The benchmark measures
every backend on the steps of seeded runs; the README reports which meets the real-time bound and why
(the compiled one: the library solvers are slower per solve and do badly on this problem's scaling).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, SolverError
from ..kernel.control_step import (
    FLAG_ACTIVE,
    FLAG_RELAXED,
    FLAG_YIELDED,
    assemble_step,
    control_step_fields_into,
    prepare_step,
    report_step_into,
    task_penalised,
    task_violation,
    unsound_row,
)
from ..kernel.qp import QP_INFEASIBLE, QP_ITERATION_CAP, QP_NOT_CONVEX, QP_OPTIMAL
from ..kernel.step_qp import relaxed_objective, step_constraints
from ..kernel.step_records import (
    STATUS_CLOSED_FORM,
    STATUS_UNSOUND,
    PreparedStep,
    QPReport,
    StepBuffers,
    StepConstants,
    StepProblem,
    StepQPData,
    StepReport,
)
from .constraint import HARD, SAFETY, SOFT, Rows
from .outcome import QPOutcome

# (BACKENDS too, on first use: module ``__getattr__``)
__all__ = ["StepQP", "StepSolution", "Tracking", "LibrarySolution", "DEFAULT_BACKEND", "available_backends",
           "library_solve", "proxsuite_solve", "WEIGHT_SPEED", "WEIGHT_PATH", "WEIGHT_SAFETY", "WEIGHT_HARD",
           "WEIGHT_SOFT", "RELAXATIONS", "stack_rows", "NULLSPACE_FIRST"]

#: Weight W_s of the speed term ½W_s(1 − s)² (× b̄²(1 + reach), reach = ‖q̇_unc‖² + ‖box‖²; module doc).
WEIGHT_SPEED = 1e8
#: Slack weight of the task rows J q̇ − s ẋ = 0 when the path must be left
#: (× b̄²(1 + reach)/σ_max², per (m/s)²).
WEIGHT_PATH = 1e12
#: Slack weight of a relaxed soft row (× b̄²(1 + reach), per (rad/s)²): above the speed, in the stage that
#: relaxes only the soft rows (the stages that relax the task leave them out).
WEIGHT_SOFT = 1e10
#: Slack weight of a relaxed safety row (× b̄²(1 + reach), unit-norm rows, per (rad/s)²).
WEIGHT_SAFETY = 1e16
#: Slack weight of a relaxed hard row (× b̄²(1 + reach)).
WEIGHT_HARD = 1e20
#: With the task relaxed: how much more a path error costs than the same speed shortfall.
PATH_OVER_SPEED = 1e6
#: Floor of ‖ẋ‖ [m/s] in the relaxed speed weight (a vanishing twist has no speed to keep).
SPEED_FLOOR = 1e-4
#: The task rows hold ``|J q̇ − s ẋ| ≤ TASK_TOLERANCE`` per row [m/s, rad/s]: E's velocity off the
#: commanded one by at most ‖·‖ ≤ √6·4·10⁻⁷ < 10⁻⁶ (under 1 µm of path per second). Exactly 0
#: would also forbid motion along a direction J has nearly lost (σ ≈ 0), which moves E by σ·q̇
#: only — the escape from a singular configuration runs along it.
TASK_TOLERANCE = 4e-7
#: E slower than commanded by less than this [m/s] counts as the full task (s = 1).
SCALE_ATOL = 1e-7
#: The compiled step tries the QP in null-space coordinates first (``q̇ = s q̇_p + N t``, the task held
#: exactly; :mod:`pnskit.kernel.control_step` says where), the q̇ problem as its fallback.
NULLSPACE_FIRST = True
#: The compiled solver of the step QP, and the default (the 1 kHz path; module doc, README's real-time table).
DEFAULT_BACKEND = "active_set"
#: What :attr:`StepSolution.relaxation` means: nothing relaxed, the soft rows, the task too (E left
#: the path), the safety rows too, every row.
RELAXATIONS = ("none", "soft", "task", "safety", "hard")

_LEVEL_CODE = {HARD: 0, SAFETY: 1, SOFT: 2}
_OUTCOME = {QP_OPTIMAL: QPOutcome.OPTIMAL, QP_INFEASIBLE: QPOutcome.INFEASIBLE,
            QP_ITERATION_CAP: QPOutcome.ITERATION_CAP, QP_NOT_CONVEX: QPOutcome.NOT_CONVEX}
#: A library stage's status tag → the outcome (:attr:`LibrarySolution.status`).
_OF_SUFFIX = {o.suffix: o for o in _OUTCOME.values()}
_NO_LABELS: tuple[str, ...] = ()
#: The flags of a row the step did not hold as given (:func:`_labelled`).
_NOT_MET = FLAG_RELAXED | FLAG_YIELDED
_EMPTY = np.zeros(0)
_NO_V = np.zeros((0, 0))
#: The report of "no QP ran" (:func:`~pnskit.kernel.control_step.report_step_into` of the closed form).
_CLOSED_FORM = QPReport(status=STATUS_CLOSED_FORM, iterations=0, relax_from=0, slack=0.0)


@dataclass(frozen=True, slots=True)
class Tracking:
    """A joint path a step tracks: the term ``½ weight ‖q̇ − s·velocity − correction‖²`` of criterion
    (6) (``weight`` [(rad/s)⁻²]; ``velocity`` at full speed and ``correction`` [rad/s], (m,))."""

    weight: float
    velocity: np.ndarray
    correction: np.ndarray


@dataclass(slots=True)
class StepSolution:
    """What the step QP returned.

    Attributes:
        qdot: (m,) the command, inside the (tightened) box exactly.
        task_scale: s ∈ [0, 1], the share of the commanded twist E follows along its direction: the
            QP's own s where the task rows held (relaxation < 2), else the projection ẋᵀJq̇/‖ẋ‖².
        path_error: ‖J q̇ − s ẋ‖, E's twist off the scaled command [m/s, rad/s mixed]; at most the
            task tolerance (:data:`TASK_TOLERANCE` per row, < 10⁻⁶ in norm) where the task held.
        status: ``"closed_form"`` (no solve), else the backend's name, with ``":infeasible"``,
            ``":iteration_cap"`` or ``":not_convex"`` appended when it did not reach the optimum (a library
            with ``":infeasible"`` found no solution at any stage: the command is the clamped closed form).
        iterations: the solver's iterations (active-set changes for the compiled method; 0 where a library
            does not report them, as DAQP through qpsolvers).
        relaxation: index into :data:`RELAXATIONS` — 0: every row held; 1: the soft rows relaxed;
            2: the task too (E left the path); 3: the safety rows too; 4: the hard rows too.
        slack: the largest row violation the relaxation allowed [row units].
        active: labels of the rows that bind (general rows with a positive multiplier, and
            single-joint rows whose bound the command sits on).
        relaxed: labels of the rows the command does not meet (after a relaxation).
        yielded: labels of single-joint rows clamped by a higher level (envelope or hard rows).
        lower, upper: (m,) the box after the single-joint rows.
        backend: the solver that produced q̇ (``"closed_form"``: no solve, else the backend's name).
        outcome: how its solve ended (:class:`~.outcome.QPOutcome`; ``NOT_RUN`` for the closed form);
            ``status`` is ``backend`` with the outcome's tag.
    """

    qdot: np.ndarray
    task_scale: float
    path_error: float
    status: str
    iterations: int
    relaxation: int
    slack: float
    active: tuple[str, ...]
    relaxed: tuple[str, ...]
    yielded: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    backend: str
    outcome: QPOutcome


@functools.cache
def available_backends() -> tuple[str, ...]:
    """The step QP's solvers in this environment: :data:`DEFAULT_BACKEND` (compiled), then every QP solver
    qpsolvers finds installed (``qpsolvers.available_solvers``, its order). ``BACKENDS`` is this tuple.

    qpsolvers is imported here, not with the module: it loads every installed solver's interface (~0.7 s)."""
    import qpsolvers

    return (DEFAULT_BACKEND, *(str(name) for name in qpsolvers.available_solvers))


def __getattr__(name: str) -> tuple[str, ...]:
    if name == "BACKENDS":  # on first use (PEP 562): listing qpsolvers' solvers imports it
        return available_backends()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _check_backend(backend: object) -> str:
    """``backend`` if this environment has it, else an :class:`InputError` naming it and the installed ones."""
    if isinstance(backend, str) and backend == DEFAULT_BACKEND:
        return DEFAULT_BACKEND
    installed = available_backends()
    if isinstance(backend, str) and backend in installed:
        return backend
    import qpsolvers.solvers

    known = {n[: -len("_solve_problem")] for n in dir(qpsolvers.solvers) if n.endswith("_solve_problem")}
    why = (f"qpsolvers supports {backend!r} but it is not installed (pip install qpsolvers[{backend}])"
           if isinstance(backend, str) and backend in known
           else f"{backend!r} is neither the compiled solver nor a qpsolvers solver")
    raise InputError(f"step QP backend {backend!r} is not available: {why}; installed here: {', '.join(installed)}")


def _unsound(labels: Sequence[str], lower: np.ndarray, upper: np.ndarray, k: int) -> None:
    raise InputError(f"row {labels[k]!r} of this step is not sound (non-finite coefficients, or bounds that are "
                     f"NaN, empty or infinite on the wrong side): lower {lower[k]!r}, upper {upper[k]!r}")


def stack_rows(rows: Sequence[Rows], m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
    """The step's rows as arrays: ``(A (r, m), lower, upper, level codes (0 hard, 1 safety, 2 soft), labels)``
    (fresh, writable arrays: the kernels take one signature)."""
    r = 0
    for part in rows:
        r += len(part)
    A, lo, hi, level = np.empty((r, m)), np.empty(r), np.empty(r), np.empty(r, np.int64)
    labels: tuple[str, ...] = ()
    i = 0
    for part in rows:
        j = i + len(part)
        A[i:j] = part.A
        lo[i:j] = part.lower
        hi[i:j] = part.upper
        level[i:j] = _LEVEL_CODE[part.level]
        labels += part.labels
        i = j
    return A, lo, hi, level, labels


class StepQP:
    """The step QP of the module doc for an arm with ``m`` joints.

    Args:
        weights: (m,) diagonal of B (criterion 6).
        backend: the solver, one of :func:`available_backends`: ``"active_set"`` (compiled, default) or a
            qpsolvers solver by name (``"daqp"``, ``"osqp"``, …; ``"proxqp"`` by proxsuite's own API). Anything
            else, or a solver that is not installed, raises :class:`InputError` here, not in a step.
        max_iter: iteration cap of the solver per solve (default: 4·(m + 1 + 2·rows), a guard for the
            active-set methods; ProxQP's iteration budget; other libraries keep their own).
        via_qpsolvers: send ``"proxqp"`` through qpsolvers too (by default it calls proxsuite's dense API:
            the same solver, less overhead per solve; ``benchmarks/bench_step_qp.py`` measures both).
        nullspace_first: the compiled backend tries the QP in null-space coordinates first where it is the
            same problem (:data:`NULLSPACE_FIRST` by default; the library backends solve the q̇ problem).
    """

    def __init__(self, weights: np.ndarray, backend: str = DEFAULT_BACKEND, max_iter: int | None = None,
                 via_qpsolvers: bool = False, nullspace_first: bool | None = None) -> None:
        backend = _check_backend(backend)
        if max_iter is not None and not (isinstance(max_iter, (int, np.integer)) and not isinstance(max_iter, bool)
                                         and max_iter > 0):
            raise InputError(f"max_iter must be a positive integer, got {max_iter!r}")
        max_iter = None if max_iter is None else int(max_iter)
        self._w = np.ascontiguousarray(np.asarray(weights, dtype=float))
        self.m = int(self._w.shape[0])
        self.backend = backend
        self.max_iter = max_iter
        self._direct = backend == "proxqp" and not via_qpsolvers
        #: The weights and caps the kernel reads (:class:`~pnskit.kernel.step_records.StepConstants`).
        self.constants = StepConstants(
            w_speed=WEIGHT_SPEED, w_path=WEIGHT_PATH, w_soft=WEIGHT_SOFT, w_safety=WEIGHT_SAFETY, w_hard=WEIGHT_HARD,
            path_over_speed=PATH_OVER_SPEED, speed_floor=SPEED_FLOOR, scale_atol=SCALE_ATOL, max_iter=max_iter or 0,
            task_tolerance=TASK_TOLERANCE,
            nullspace_first=NULLSPACE_FIRST if nullspace_first is None else bool(nullspace_first))
        self._constants_fields = tuple(self.constants)  # what the compiled call takes (kernel.step_records)
        # a step without rows: stack_rows' empty arrays, made once (nothing is written into a 0-row array)
        self._no_rows = stack_rows((), self.m)
        self._no_flags = np.empty(0, np.int64)

    def solve(self, jacobian: np.ndarray, xdot: np.ndarray, qdot_unc: np.ndarray, z_r: np.ndarray | None,
              sigma_max: float, lower: np.ndarray, upper: np.ndarray, rows: Sequence[Rows],
              exact: bool, tracking: Tracking | None = None, scale_max: float = 1.0,
              right_vectors: np.ndarray | None = None) -> StepSolution:
        """The command of one control step (module doc).

        Args:
            jacobian: (6, m) J. xdot: (6,) the commanded twist. qdot_unc: (m,) the closed form.
            z_r: (m,) the motion preference of criterion (6), or ``None`` (minimum norm).
            sigma_max: σ_max of J. lower, upper: (m,) the envelope box (non-empty).
            rows: the step's rows (:class:`~.constraint.Rows`, validated).
            exact: ``J q̇_unc = ẋ`` (no singular value was modified by eq. 13).
            tracking: a joint path to follow at the task's scale (:class:`Tracking`), or ``None``.
            scale_max: the largest task scale s the step may take (≤ 1; a preview of the path ahead).
            right_vectors: (m, m) V of J's SVD (the PNS core's, C-contiguous), for the null-space solve;
                ``None``: the q̇ problem only.
        """
        m = self.m
        A, lo_r, hi_r, level, labels = stack_rows(rows, m) if rows else self._no_rows
        tw, tv, tc = (0.0, _EMPTY, _EMPTY) if tracking is None else (float(tracking.weight), tracking.velocity,
                                                                     tracking.correction)
        # the records' fields in their order, as the plain tuples the compiled call takes
        fields = (jacobian, xdot, qdot_unc, _EMPTY if z_r is None else z_r, self._w, float(sigma_max),
                  np.ascontiguousarray(lower), np.ascontiguousarray(upper), A, lo_r, hi_r, level,
                  bool(exact), float(scale_max), tw, tv, tc, _NO_V if right_vectors is None else right_vectors)
        buffers = (np.empty(m), np.empty(len(lo_r), np.int64) if rows else self._no_flags, np.empty(m), np.empty(m))
        out = StepBuffers(*buffers)
        if self.backend == DEFAULT_BACKEND:
            report = StepReport(*control_step_fields_into(fields, self._constants_fields, buffers))
            if report.status == STATUS_UNSOUND:
                _unsound(labels, lo_r, hi_r, report.unsound_row)
            outcome = QPOutcome.NOT_RUN if report.status < 0 else _OUTCOME[report.status]
        else:
            bad = unsound_row(A, lo_r, hi_r)
            if bad >= 0:
                _unsound(labels, lo_r, hi_r, bad)
            report, outcome = self._library(StepProblem(*fields), out)
        backend = "closed_form" if outcome is QPOutcome.NOT_RUN else self.backend
        active, relaxed, yielded = _labelled(labels, out.flags)
        return StepSolution(out.qdot, report.task_scale, report.path_error, backend + outcome.suffix,
                            report.iterations, report.relaxation, report.slack, active, relaxed, yielded, out.lower,
                            out.upper, backend, outcome)

    def _library(self, problem: StepProblem, out: StepBuffers) -> tuple[StepReport, QPOutcome]:
        """A library backend on the problem the compiled step builds, relaxed in the same stages
        (``NOT_RUN``: the closed form is the command)."""
        prep = prepare_step(problem)
        if prep.closed:
            return (report_step_into(problem, prep, problem.qdot_unc, _EMPTY, _CLOSED_FORM, self.constants, out),
                    QPOutcome.NOT_RUN)
        qp = assemble_step(problem, prep, self.constants)
        n, r = qp.H.shape[0], len(qp.l)
        max_iter = self.max_iter or 4 * (n + 2 * r)
        iters = 0
        last = len(qp.stages) - 1
        n_hs = int(prep.counts[0] + prep.counts[1])
        n_held = n_hs + problem.jacobian.shape[0]  # the rows above the soft ones
        relaxed = task_penalised(qp, n_hs, n_held)
        for p, relax_from in enumerate(qp.stages.tolist()):
            # the task relaxed: in the objective, the soft rows left out (as compiled)
            stage_qp, stage_from = (qp, relax_from) if relax_from >= n_held else (relaxed, min(relax_from, n_hs))
            sol, meq, owner = self._library_stage(stage_qp, stage_from, max_iter)
            iters += sol.iterations
            if sol.found or p == last:
                y, row_on, slack = _library_solution(problem, prep, stage_qp, stage_from, sol, meq, owner)
                if stage_qp is relaxed:
                    slack = max(slack, float(task_violation(qp, n_hs, n_held, y)))
                row_on = np.concatenate([row_on, np.zeros(r - len(row_on))])
                report = report_step_into(problem, prep, y, row_on,
                                          QPReport(QP_OPTIMAL if sol.found else QP_INFEASIBLE, iters, relax_from,
                                                   slack), self.constants, out)
                return report, _OF_SUFFIX[sol.status]
            # else the next stage relaxes the next level
        raise AssertionError("unreachable")  # pragma: no cover

    def _library_stage(self, qp: StepQPData, relax_from: int, max_iter: int
                       ) -> tuple[LibrarySolution, int, np.ndarray]:
        """One stage of :meth:`_library`, the rows from ``relax_from`` on relaxed, in ``C y ≥ b`` form
        (:func:`~pnskit.kernel.step_qp.step_constraints`): the library's solution, and ``meq`` and
        ``owner`` of that form (which rows its multipliers belong to)."""
        n, r = qp.H.shape[0], len(qp.l)
        n_slack = r - relax_from
        Hy, gy = (qp.H, qp.g) if n_slack == 0 else relaxed_objective(qp.H_relaxed, qp.g_relaxed, qp.w_slack,
                                                                     relax_from)
        C, b, meq, owner = step_constraints(qp.lower, qp.upper, qp.A, qp.l, qp.u, relax_from, n + n_slack, n)
        if self._direct:  # proxsuite's dense API: measured cheaper than through qpsolvers (module doc)
            return proxsuite_solve(Hy, gy, C, b, meq, owner, max_iter), meq, owner
        # ProxQP gets the same budget either way; the others keep their own unless max_iter is given
        budget = max_iter if self.backend == "proxqp" else self.max_iter
        return library_solve(self.backend, Hy, gy, C, b, meq, owner, budget), meq, owner


def _library_solution(problem: StepProblem, prep: PreparedStep, qp: StepQPData, relax_from: int,
                      sol: LibrarySolution, meq: int, owner: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``(y, rows on, slack)`` of a library's last stage: its solution and the rows that bind, or, with
    no solution even with every row relaxed, the closed form clamped into the box (the envelope
    holds; the report names the rows it does not meet)."""
    n, r = qp.H.shape[0], len(qp.l)
    n_slack = r - relax_from
    row_on = np.zeros(r)
    if sol.found and sol.x is not None:
        tol = 1e-12 * (1.0 + float(np.abs(sol.lam).max(initial=0.0)))
        on = owner[(np.arange(len(owner)) < meq) | (sol.lam > tol)]
        row_on[on[on >= 0]] = 1.0
        return sol.x, row_on, float(sol.x[n:].max()) if n_slack else 0.0
    J, xdot = problem.jacobian, problem.xdot
    q = np.clip(problem.qdot_unc, prep.lower, prep.upper)
    v, nx2 = J @ q, float(xdot @ xdot)
    s = min(max(float(xdot @ v) / nx2, 0.0), 1.0) if nx2 > 1e-300 else 0.0  # E's share of ẋ
    y = np.concatenate([q, [s], np.zeros(n_slack)])
    return y, row_on, _largest_violation(qp.A, qp.l, qp.u, y[:n])


def _largest_violation(A: np.ndarray, lower: np.ndarray, upper: np.ndarray, y: np.ndarray) -> float:
    """``max_j dist(A_j y, [lower_j, upper_j])`` (0 with no rows)."""
    v = A @ y
    return float(np.maximum(lower - v, v - upper).max(initial=0.0))


@dataclass(frozen=True, slots=True)
class LibrarySolution:
    """One QP ``min ½ yᵀH y + gᵀy s.t. C y ≥ b`` (the first ``meq`` rows equalities) solved by a library.

    Attributes:
        found: the solver reached its optimum (``Solution.found`` through qpsolvers) with finite values.
        x: the solution (``None`` when not found: nothing of it is used).
        lam: multipliers of ``C y ≥ b`` in the compiled method's convention (:func:`pnskit.kernel.qp.active_set_qp`):
            ``H y + g = Cᵀ lam``, ``lam ≥ 0`` on the inequalities, positive on an active row (zeros when not found).
        iterations: the solver's iterations where it reports them (ProxQP), else 0.
        status: ``""`` at the optimum, else ``":iteration_cap"`` (the solver says so) or ``":infeasible"``
            (no solution: DAQP through qpsolvers does not say whether it proved infeasibility or stopped at its cap).
    """

    found: bool
    x: np.ndarray | None
    lam: np.ndarray
    iterations: int
    status: str


def library_solve(backend: str, H: np.ndarray, g: np.ndarray, C: np.ndarray, b: np.ndarray, meq: int,
                  owner: np.ndarray, max_iter: int | None = None) -> LibrarySolution:
    """One stage of the step QP (:func:`pnskit.kernel.step_qp.step_constraints`' form ``C y ≥ b``) by a library.

    ``owner[i] < 0`` marks a bound on one variable (the box, ``σ ≥ 0``): those go to qpsolvers' ``lb ≤ x ≤ ub``
    (``A x = b`` where one is fixed), the other inequalities to ``G x ≤ h`` with ``G = −C_i``, ``h = −b_i``, the
    other equalities to ``A x = b``. qpsolvers' multipliers (``P x + q + Gᵀz + Aᵀy + z_box = 0``; ``z ≥ 0``;
    ``z_box < 0`` on an active lower bound) map back to ``lam`` of ``C y ≥ b``: ``z`` on a G row, ``−z_box`` on a
    lower bound, ``+z_box`` on an upper one, ``−y`` on an equality. ``max_iter``: the solver's iteration cap
    (DAQP's ``iter_limit``, ProxQP's ``max_iter``; ``None``: the solver's default).
    """
    import qpsolvers

    nv = H.shape[0]
    total = len(b)
    eq = np.arange(total) < meq
    box = (owner < 0) & ~eq
    lin = ~box & ~eq
    col = np.abs(C[box]).argmax(axis=1)  # the bound's variable (a unit row)
    sign = C[box, col]
    lb, ub = np.full(nv, -np.inf), np.full(nv, np.inf)
    low = sign > 0
    lb[col[low]] = b[box][low]
    ub[col[~low]] = -b[box][~low]
    has_box = bool(box.any())
    G, h = -C[lin], -b[lin]
    problem = qpsolvers.Problem(H, g, G if len(h) else None, h if len(h) else None,
                                C[eq] if meq else None, b[eq] if meq else None,
                                lb if has_box else None, ub if has_box else None)
    try:
        sol = qpsolvers.solve_problem(problem, solver=backend, **_settings(backend, max_iter))
    except Exception as exc:  # a library's own failure (e.g. ProblemError, ValueError): name it
        raise SolverError(f"step QP backend {backend!r} raised {type(exc).__name__}: {exc}") from exc
    iterations, capped = _library_info(backend, sol)
    x = sol.x
    found = bool(sol.found) and x is not None and bool(np.isfinite(x).all())
    lam = np.zeros(total)
    if not found:
        return LibrarySolution(False, None, lam, iterations, ":iteration_cap" if capped else ":infeasible")
    x = np.asarray(x, dtype=float)
    if (sol.z is None and len(h)) or (sol.z_box is None and has_box) or (sol.y is None and meq):
        # a solver without duals: the rows it holds with equality to rounding count as active
        s = C @ x - b
        lam[(s <= 1e-9 * (1.0 + np.abs(b))) & ~eq] = 1.0
    else:
        if len(h):
            lam[lin] = np.asarray(sol.z, dtype=float)
        if has_box:
            zb = np.asarray(sol.z_box, dtype=float)[col]
            lam[box] = np.maximum(np.where(low, -zb, zb), 0.0)  # the other side's bound: 0
        if meq:
            lam[eq] = -np.asarray(sol.y, dtype=float)
    if not np.isfinite(lam).all():
        return LibrarySolution(False, None, np.zeros(total), iterations, ":infeasible")
    return LibrarySolution(True, x, lam, iterations, "")


def _settings(backend: str, max_iter: int | None) -> dict:
    """The solver options the step QP sets: for ProxQP tolerances tight enough for the task band
    (:data:`TASK_TOLERANCE`) and no warm start; the iteration cap where given; others keep their defaults."""
    if backend == "proxqp":
        import proxsuite

        opts = {"eps_abs": 1e-9, "eps_rel": 0.0, "backend": "dense",
                "initial_guess": proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS}
        return opts if max_iter is None else {**opts, "max_iter": max_iter}
    if backend == "daqp" and max_iter is not None:
        return {"iter_limit": max_iter}
    return {}


def _library_info(backend: str, sol) -> tuple[int, bool]:
    """(iterations, whether the iteration cap stopped it) where the solver reports them (ProxQP), else (0, False)."""
    info = sol.extras.get("info") if isinstance(sol.extras, dict) else None
    if backend == "proxqp" and info is not None:
        import proxsuite

        return int(info.iter), info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED
    return 0, False


def proxsuite_solve(H: np.ndarray, g: np.ndarray, C: np.ndarray, b: np.ndarray, meq: int, owner: np.ndarray,
                    max_iter: int) -> LibrarySolution:
    """ProxQP's dense solve on ``C y ≥ b`` as ``b ≤ C y ≤ 10²⁰`` (ProxQP: ``H x + g + Aᵀy + Cᵀz = 0``, ``z ≤ 0``
    on an active lower bound: ``lam = (−y, −z)``). :func:`library_solve`'s signature (``owner`` is not needed:
    every row, the box too, is a row here)."""
    import proxsuite

    res = proxsuite.proxqp.dense.solve(
        H, g, C[:meq] if meq else None, b[:meq] if meq else None, C[meq:], b[meq:],
        np.full(len(b) - meq, 1e20), eps_abs=1e-9, eps_rel=0.0, max_iter=max_iter,
        initial_guess=proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS)
    st = res.info.status
    x = np.asarray(res.x, dtype=float)
    ok = st == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED and bool(np.isfinite(x).all())
    it = int(res.info.iter)
    if not ok:
        capped = st == proxsuite.proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED
        return LibrarySolution(False, None, np.zeros(len(b)), it, ":iteration_cap" if capped else ":infeasible")
    lam = np.concatenate([-np.asarray(res.y, dtype=float), -np.asarray(res.z, dtype=float)])
    return LibrarySolution(True, x, lam, it, "")


def _labelled(labels: tuple[str, ...], flags: np.ndarray) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """The labels of the rows that bind, are not met and yielded (from the compiled step's flags)."""
    if not labels:
        return _NO_LABELS, _NO_LABELS, _NO_LABELS
    fl = flags.tolist()
    active = tuple([lab for lab, f in zip(labels, fl, strict=True) if f & FLAG_ACTIVE])
    if not any(f & _NOT_MET for f in fl):  # every row met (the common case): one pass
        return active, _NO_LABELS, _NO_LABELS
    return (active, tuple([lab for lab, f in zip(labels, fl, strict=True) if f & FLAG_RELAXED]),
            tuple([lab for lab, f in zip(labels, fl, strict=True) if f & FLAG_YIELDED]))

