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
(m/s)², and the speed weight drops to ``w_path ‖ẋ‖²/10⁶``: the path outranks speed), then the safety rows
(weight 10¹⁴ b̄² per (rad/s)², unit-norm rows), then the hard rows (10¹⁸ b̄²). The box is never
relaxed. A row on one joint never enters the QP: it tightens the box, hard rows first, each
clamped into what the levels above it leave (the envelope outranks a hard row, a hard row a
safety row), so the box stays non-empty.

Solvers (``backend``): ``"active_set"`` (default) — the compiled Goldfarb–Idnani method of
:mod:`pnskit.kernel.qp`, assembly and solve in one call, finite termination, no warm start;
``"proxqp"`` — proxsuite's dense ProxQP on the same problem, a fresh solve each step with at most
``max_iter`` iterations and no initial guess carried over; ``"daqp"`` — DAQP's dual active-set
method (C). ``benchmarks/bench_step_qp.py`` measures the three on the steps of seeded runs; the
README reports which meets the real-time bound and why.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..kernel.control_step import (
    FLAG_ACTIVE,
    FLAG_RELAXED,
    FLAG_YIELDED,
    STATUS_UNSOUND,
    STEP_INFO_SIZE,
    assemble_step,
    control_step_into,
    prepare_step,
    report_step_into,
    unsound_row,
)
from ..kernel.qp import QP_INFEASIBLE, QP_ITERATION_CAP, QP_NOT_CONVEX, QP_OPTIMAL
from ..kernel.step_qp import relaxed_objective, step_constraints
from .constraint import HARD, SAFETY, SOFT, Rows

__all__ = ["StepQP", "StepSolution", "Tracking", "BACKENDS", "DEFAULT_BACKEND", "WEIGHT_SPEED", "WEIGHT_PATH",
           "WEIGHT_SAFETY", "WEIGHT_HARD", "WEIGHT_SOFT", "RELAXATIONS", "tighten_box", "stack_rows"]

#: Weight W_s of the speed term ½W_s(1 − s)² (× b̄²(1 + reach), reach = ‖q̇_unc‖² + ‖box‖²; module doc).
WEIGHT_SPEED = 1e8
#: Slack weight of the task rows J q̇ − s ẋ = 0 when the path must be left
#: (× b̄²(1 + reach)/σ_max², per (m/s)²).
WEIGHT_PATH = 1e12
#: Slack weight of a relaxed soft row (× b̄²(1 + reach), per (rad/s)²): below the path, above the speed.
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
#: Solvers of the step QP.
BACKENDS = ("active_set", "proxqp", "daqp")
#: The default solver (see the module doc and the README's real-time table).
DEFAULT_BACKEND = "active_set"
#: What :attr:`StepSolution.relaxation` means: nothing relaxed, the soft rows, the task too (E left
#: the path), the safety rows too, every row.
RELAXATIONS = ("none", "soft", "task", "safety", "hard")

_LEVEL_CODE = {HARD: 0, SAFETY: 1, SOFT: 2}
_STATUS = {QP_OPTIMAL: "", QP_INFEASIBLE: ":infeasible", QP_ITERATION_CAP: ":iteration_cap",
           QP_NOT_CONVEX: ":not_convex"}
_NO_LABELS: tuple[str, ...] = ()
_EMPTY = np.zeros(0)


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
            ``":iteration_cap"`` or ``":not_convex"`` appended when it did not reach the optimum.
        iterations: the solver's iterations (active-set changes for the active-set methods).
        relaxation: index into :data:`RELAXATIONS` — 0: every row held; 1: the soft rows relaxed;
            2: the task too (E left the path); 3: the safety rows too; 4: the hard rows too.
        slack: the largest row violation the relaxation allowed [row units].
        active: labels of the rows that bind (general rows with a positive multiplier, and
            single-joint rows whose bound the command sits on).
        relaxed: labels of the rows the command does not meet (after a relaxation).
        yielded: labels of single-joint rows clamped by a higher level (envelope or hard rows).
        lower, upper: (m,) the box after the single-joint rows.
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


def tighten_box(lo: np.ndarray, hi: np.ndarray, t_lo: np.ndarray, t_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``[lo, hi] ∩ [t_lo, t_hi]`` per joint, the nearest point of ``[lo, hi]`` where they do not meet
    (the outer box outranks the tightening; the rule the compiled step applies). Never empty when
    ``lo ≤ hi``."""
    new_lo = np.minimum(np.maximum(lo, t_lo), hi)
    new_hi = np.maximum(np.minimum(hi, t_hi), new_lo)
    return new_lo, new_hi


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
        backend: one of :data:`BACKENDS`.
        max_iter: iteration cap of the solver per solve (default: 4·(m + 1 + 2·rows), a guard for the
            active-set methods; ProxQP's iteration budget).
    """

    def __init__(self, weights: np.ndarray, backend: str = DEFAULT_BACKEND, max_iter: int | None = None) -> None:
        if backend not in BACKENDS:
            raise InputError(f"unknown step QP backend {backend!r}; valid: {', '.join(BACKENDS)}")
        if max_iter is not None and not (isinstance(max_iter, int) and max_iter > 0):
            raise InputError(f"max_iter must be a positive integer, got {max_iter!r}")
        self._w = np.ascontiguousarray(np.asarray(weights, dtype=float))
        self.m = int(self._w.shape[0])
        self.backend = backend
        self.max_iter = max_iter
        self._consts = np.array([WEIGHT_SPEED, WEIGHT_PATH, WEIGHT_SOFT, WEIGHT_SAFETY, WEIGHT_HARD, PATH_OVER_SPEED,
                                 SPEED_FLOOR, SCALE_ATOL, float(max_iter or 0), TASK_TOLERANCE])

    def solve(self, jacobian: np.ndarray, xdot: np.ndarray, qdot_unc: np.ndarray, z_r: np.ndarray | None,
              sigma_max: float, lower: np.ndarray, upper: np.ndarray, rows: Sequence[Rows],
              exact: bool, tracking: Tracking | None = None, scale_max: float = 1.0) -> StepSolution:
        """The command of one control step (module doc).

        Args:
            jacobian: (6, m) J. xdot: (6,) the commanded twist. qdot_unc: (m,) the closed form.
            z_r: (m,) the motion preference of criterion (6), or ``None`` (minimum norm).
            sigma_max: σ_max of J. lower, upper: (m,) the envelope box (non-empty).
            rows: the step's rows (:class:`~.constraint.Rows`, validated).
            exact: ``J q̇_unc = ẋ`` (no singular value was modified by eq. 13).
            tracking: a joint path to follow at the task's scale (:class:`Tracking`), or ``None``.
            scale_max: the largest task scale s the step may take (≤ 1; a preview of the path ahead).
        """
        m = self.m
        A, lo_r, hi_r, level, labels = stack_rows(rows, m)
        zr = _EMPTY if z_r is None else z_r
        tw, tv, tc = (0.0, _EMPTY, _EMPTY) if tracking is None else (tracking.weight, tracking.velocity,
                                                                     tracking.correction)
        qdot = np.empty(m)
        info = np.empty(STEP_INFO_SIZE)
        flags = np.empty(len(lo_r), np.int64)
        lo, hi = np.empty(m), np.empty(m)
        args = (jacobian, xdot, qdot_unc, zr, z_r is not None, self._w, float(sigma_max),
                np.ascontiguousarray(lower), np.ascontiguousarray(upper), A, lo_r, hi_r, level, bool(exact),
                float(scale_max), tw, tv, tc, self._consts)
        if self.backend == "active_set":
            control_step_into(*args, qdot, info, flags, lo, hi)
            if info[0] == STATUS_UNSOUND:
                _unsound(labels, lo_r, hi_r, int(info[1]))
            status = "closed_form" if info[0] < 0 else "active_set" + _STATUS[int(info[0])]
        else:
            bad = unsound_row(A, lo_r, hi_r)
            if bad >= 0:
                _unsound(labels, lo_r, hi_r, bad)
            status = self._library(args, qdot, info, flags, lo, hi)
        active, relaxed, yielded = _labelled(labels, flags)
        return StepSolution(qdot, float(info[4]), float(info[5]), status, int(info[1]), int(info[2]), float(info[3]),
                            active, relaxed, yielded, lo, hi)

    def _library(self, args: tuple, qdot, info, flags, lo_out, hi_out) -> str:
        """ProxQP or DAQP on the problem the compiled step builds, relaxed in the same stages."""
        (J, xdot, qdot_unc, zr, has_zr, w, sigma_max, lo_env, hi_env, A, lo_r, hi_r, level, exact, scale_max,
         tw, tv, tc, consts) = args
        closed, lo, hi, joint, order, counts, fl = prepare_step(A, lo_r, hi_r, level, lo_env, hi_env, qdot_unc, exact,
                                                                scale_max)
        lo_out[:], hi_out[:] = lo, hi
        if closed:
            report_step_into(J, xdot, qdot_unc, lo, hi, A, lo_r, hi_r, level, joint, order, counts, _EMPTY, 0, -1.0,
                             0.0, 0.0, consts, qdot, info, fl)
            flags[:] = fl
            return "closed_form"
        H, g, H_rel, g_rel, lo_y, hi_y, A_y, l_y, u_y, stages, w_slack = assemble_step(
            J, xdot, qdot_unc, zr, has_zr, w, sigma_max, lo_env, hi_env, lo, hi, A, lo_r, hi_r, order, counts,
            scale_max, tw, tv, tc, consts)
        n, r = H.shape[0], len(l_y)
        max_iter = self.max_iter or 4 * (n + 2 * r)
        iters = 0
        for p, relax_from in enumerate(stages.tolist()):
            n_slack = r - relax_from
            Hy, gy = (H, g) if n_slack == 0 else relaxed_objective(H_rel, g_rel, w_slack, relax_from)
            C, b, meq, owner = step_constraints(lo_y, hi_y, A_y, l_y, u_y, relax_from, n + n_slack, n)
            y, lam, ok, it, code = self._solve_library(Hy, gy, C, b, meq, max_iter)
            iters += it
            if ok or p == len(stages) - 1:
                row_on = np.zeros(r)
                tol = 1e-12 * (1.0 + float(np.abs(lam).max(initial=0.0)))
                for i, j in enumerate(owner):
                    if j >= 0 and (i < meq or lam[i] > tol):
                        row_on[j] = 1.0
                slack = float(y[n:].max()) if n_slack else 0.0
                report_step_into(J, xdot, y, lo, hi, A, lo_r, hi_r, level, joint, order, counts, row_on, relax_from,
                                 0.0 if ok else 1.0, float(iters), slack, consts, qdot, info, fl)
                flags[:] = fl
                return self.backend + ("" if ok else code)
        raise AssertionError("unreachable")  # pragma: no cover

    def _solve_library(self, H, g, C, b, meq, max_iter):
        """(y, multipliers of C y ≥ b, solved, iterations, status suffix) from ProxQP or DAQP."""
        if self.backend == "proxqp":
            import proxsuite

            res = proxsuite.proxqp.dense.solve(
                H, g, C[:meq] if meq else None, b[:meq] if meq else None, C[meq:], b[meq:],
                np.full(len(b) - meq, 1e20), eps_abs=1e-9, eps_rel=0.0, max_iter=max_iter,
                initial_guess=proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS)
            st = res.info.status
            ok = st == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
            code = "" if ok else (":iteration_cap" if st == proxsuite.proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED
                                  else ":infeasible")
            lam = np.concatenate([res.y, -res.z]) if meq else -res.z  # ProxQP: z ≤ 0 on an active lower bound
            return res.x, lam, ok, int(res.info.iter), code
        import daqp

        sense = np.zeros(len(b), dtype=np.int32)
        sense[:meq] = 5  # equality: active and immutable
        upper = np.full(len(b), 1e30)
        upper[:meq] = b[:meq]
        x, _, flag, info = daqp.solve(H, g, C, upper, b, sense)
        ok = flag >= 1
        lam = -np.asarray(info.get("lam", np.zeros(len(b))), dtype=float)
        return np.asarray(x, dtype=float), lam, ok, int(info.get("iterations", 0)), \
            "" if ok else (":infeasible" if flag == -1 else ":iteration_cap")


def _labelled(labels: tuple[str, ...], flags: np.ndarray) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """The labels of the rows that bind, are not met and yielded (from the compiled step's flags)."""
    if not labels:
        return _NO_LABELS, _NO_LABELS, _NO_LABELS
    active: list[str] = []
    relaxed: list[str] = []
    yielded: list[str] = []
    for lab, f in zip(labels, flags.tolist(), strict=True):
        if f & FLAG_ACTIVE:
            active.append(lab)
        if f & FLAG_RELAXED:
            relaxed.append(lab)
        if f & FLAG_YIELDED:
            yielded.append(lab)
    return tuple(active), tuple(relaxed), tuple(yielded)
