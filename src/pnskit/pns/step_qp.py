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
         J q̇ − s ẋ = 0                              the task: E moves along ẋ at the scale s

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

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..kernel.qp import QP_INFEASIBLE, QP_ITERATION_CAP, QP_NOT_CONVEX, QP_OPTIMAL
from ..kernel.step_qp import INFO_SIZE, relaxed_objective, solve_step_qp, step_constraints
from .constraint import HARD, SAFETY, SOFT, Rows

__all__ = ["StepQP", "StepSolution", "BACKENDS", "DEFAULT_BACKEND", "WEIGHT_SPEED", "WEIGHT_PATH",
           "WEIGHT_SAFETY", "WEIGHT_HARD", "WEIGHT_SOFT", "RELAXATIONS", "tighten_box"]

#: Weight W_s of the speed term ½W_s(1 − s)² (× b̄²(1 + ‖q̇_unc‖² + ‖box‖²); module doc).
WEIGHT_SPEED = 1e8
#: Slack weight of the task rows J q̇ − s ẋ = 0 when the path must be left
#: (× b̄²(1 + reach)/σ_max², per (m/s)²).
WEIGHT_PATH = 1e12
#: Slack weight of a relaxed soft row (× b̄²(1 + reach), per (rad/s)²): below the path, above the speed.
WEIGHT_SOFT = 1e10
#: With the task relaxed: how much more a path error costs than the same speed shortfall.
PATH_OVER_SPEED = 1e6
#: Floor of ‖ẋ‖ [m/s] in the relaxed speed weight (a vanishing twist has no speed to keep).
SPEED_FLOOR = 1e-4
#: E slower than commanded by less than this [m/s] counts as the full task (s = 1).
SCALE_ATOL = 1e-7
#: Slack weight of a relaxed safety row (× b̄²(1 + reach), unit-norm rows, per (rad/s)²).
WEIGHT_SAFETY = 1e16
#: Slack weight of a relaxed hard row (× b̄²(1 + reach)).
WEIGHT_HARD = 1e20
#: Solvers of the step QP.
BACKENDS = ("active_set", "proxqp", "daqp")
#: The default solver (see the module doc and the README's real-time table).
DEFAULT_BACKEND = "active_set"
#: What :attr:`StepSolution.relaxation` means: nothing relaxed, the soft rows, the task too (E left
#: the path), the safety rows too, every row.
RELAXATIONS = ("none", "soft", "task", "safety", "hard")

_STATUS = {QP_OPTIMAL: "", QP_INFEASIBLE: ":infeasible", QP_ITERATION_CAP: ":iteration_cap",
           QP_NOT_CONVEX: ":not_convex"}
_INF = math.inf
_NO_LABELS: tuple[str, ...] = ()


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
        task_scale: s ∈ [0, 1], the share of the commanded twist E follows along its direction.
        path_error: ‖(I − x̂x̂ᵀ) J q̇‖, E's twist off the commanded direction [m/s, rad/s mixed].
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
    (the outer box outranks the tightening). Never empty when ``lo ≤ hi``."""
    new_lo = np.minimum(np.maximum(lo, t_lo), hi)
    new_hi = np.maximum(np.minimum(hi, t_hi), new_lo)
    return new_lo, new_hi


@dataclass(slots=True)
class _Split:
    """Rows split for a control step: single-joint bounds per level, the rest as unit-norm rows."""

    bounds: list[tuple[str, np.ndarray, np.ndarray, list[tuple[int, str, float, float]]]]
    A: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    labels: tuple[str, ...]
    n_hard: int
    n_safety: int


def _split(rows: Sequence[Rows], m: int) -> _Split:
    """Single-joint hard and safety rows → per-level bounds (hard first); the other rows normalised,
    hard, safety, then soft (a soft row ranks below the task: never a box tightening)."""
    per_level: dict[str, tuple[np.ndarray, np.ndarray, list]] = {}
    general: dict[str, list[tuple[np.ndarray, float, float, str]]] = {HARD: [], SAFETY: [], SOFT: []}
    for r in rows:
        nz = r.A != 0.0
        count = nz.sum(axis=1)
        for j in range(len(r)):
            lo_j, hi_j, lab = float(r.lower[j]), float(r.upper[j]), r.labels[j]
            if count[j] == 1 and r.level != SOFT:
                i = int(np.flatnonzero(nz[j])[0])
                a = float(r.A[j, i])
                b_lo, b_hi = (lo_j / a, hi_j / a) if a > 0 else (hi_j / a, lo_j / a)
                t_lo, t_hi, tags = per_level.setdefault(r.level, (np.full(m, -_INF), np.full(m, _INF), []))
                t_lo[i] = max(t_lo[i], b_lo)
                t_hi[i] = min(t_hi[i], b_hi)
                tags.append((i, lab, b_lo, b_hi))
            elif count[j] >= 1:
                norm = float(np.linalg.norm(r.A[j]))
                general[r.level].append((r.A[j] / norm, lo_j / norm, hi_j / norm, lab))
            # a row of zeros constrains nothing
    bounds = [(lev, *per_level[lev]) for lev in (HARD, SAFETY) if lev in per_level]
    for _, t_lo, t_hi, _ in bounds:  # two rows of one level on one joint that do not meet: the middle
        bad = t_lo > t_hi
        if bad.any():
            t_lo[bad] = t_hi[bad] = 0.5 * (t_lo[bad] + t_hi[bad])
    ordered = general[HARD] + general[SAFETY] + general[SOFT]
    if ordered:
        A = np.array([g[0] for g in ordered])
        lower = np.array([g[1] for g in ordered])
        upper = np.array([g[2] for g in ordered])
    else:
        A, lower, upper = np.zeros((0, m)), np.zeros(0), np.zeros(0)
    return _Split(bounds, A, lower, upper, tuple(g[3] for g in ordered), len(general[HARD]), len(general[SAFETY]))


class StepQP:
    """The step QP of the module doc for an arm with ``m`` joints.

    Args:
        weights: (m,) diagonal of B (criterion 6).
        backend: one of :data:`BACKENDS`.
        max_iter: iteration cap of the solver per solve (default: 4·(m + 2·rows), a guard for the
            active-set methods; ProxQP's iteration budget).
    """

    def __init__(self, weights: np.ndarray, backend: str = DEFAULT_BACKEND, max_iter: int | None = None) -> None:
        if backend not in BACKENDS:
            raise InputError(f"unknown step QP backend {backend!r}; valid: {', '.join(BACKENDS)}")
        if max_iter is not None and not (isinstance(max_iter, int) and max_iter > 0):
            raise InputError(f"max_iter must be a positive integer, got {max_iter!r}")
        w = np.asarray(weights, dtype=float)
        self._w = w.copy()
        self.w2 = np.ascontiguousarray(w * w)
        self.m = int(w.shape[0])
        self.backend = backend
        self.max_iter = max_iter
        self._mean_w2 = float(self.w2.mean())
        self._H_y = np.diag(np.append(self.w2, 1.0))  # on y = (q̇, s); the s entry is set per step

    # ------------------------------------------------------------------ the step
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
        split = _split(rows, self.m)
        lo, hi, yielded = self._tighten(lower, upper, split)
        if exact and scale_max >= 1.0 and self._meets(qdot_unc, lo, hi, split):
            active = self._bound_labels(qdot_unc, split, lo, hi)
            return StepSolution(np.minimum(np.maximum(qdot_unc, lo), hi), 1.0, 0.0, "closed_form", 0, 0, 0.0,
                                active, _NO_LABELS, yielded, lo, hi)
        m = self.m
        sig = max(float(sigma_max), 1e-12)
        b2 = self._mean_w2
        # variables y = (q̇, s): ½‖Bq̇ − z_r‖² + ½ W_s (1 − s)², task rows J q̇ − s ẋ = 0, 0 ≤ s ≤ 1
        reach = float(qdot_unc @ qdot_unc) + _finite_norm2(lower, upper)
        w_speed = WEIGHT_SPEED * b2 * (1.0 + reach)
        w_path = WEIGHT_PATH * b2 * (1.0 + reach) / (sig * sig)
        nx = float(np.linalg.norm(xdot))
        H = self._H_y.copy()
        H[m, m] = w_speed
        g = np.zeros(m + 1)
        if z_r is not None:
            g[:m] = -self._w * z_r
        g[m] = -w_speed
        if tracking is not None:  # ½W‖q̇ − s v − c‖²: couples q̇ and s
            W, v, c = tracking.weight, tracking.velocity, tracking.correction
            H[np.arange(m), np.arange(m)] += W
            H[:m, m] = H[m, :m] = -W * v
            H[m, m] += W * float(v @ v)
            g[:m] -= W * c
            g[m] += W * float(v @ c)
        # with the task relaxed, the path outranks speed: a path error of δ m/s costs as much as
        # slowing E by δ/(PATH_OVER_SPEED·‖ẋ‖)
        w_speed_relaxed = w_path * max(nx, SPEED_FLOOR) ** 2 / PATH_OVER_SPEED
        H_relaxed, g_relaxed = H.copy(), g.copy()
        H_relaxed[m, m] += w_speed_relaxed - w_speed
        g_relaxed[m] += w_speed - w_speed_relaxed
        n_hs = split.n_hard + split.n_safety  # rows above the task; the soft ones come after it
        n_soft = len(split.lower) - n_hs
        A = np.zeros((n_hs + 6 + n_soft, m + 1))
        A[:n_hs, :m] = split.A[:n_hs]
        A[n_hs:n_hs + 6, :m] = jacobian
        A[n_hs:n_hs + 6, m] = -xdot
        A[n_hs + 6:, :m] = split.A[n_hs:]
        zeros6 = np.zeros(6)
        lo_rows = np.concatenate([split.lower[:n_hs], zeros6, split.lower[n_hs:]])
        up_rows = np.concatenate([split.upper[:n_hs], zeros6, split.upper[n_hs:]])
        scale = b2 * (1.0 + reach)
        w_slack = np.concatenate([np.full(split.n_hard, WEIGHT_HARD * scale),
                                  np.full(split.n_safety, WEIGHT_SAFETY * scale),
                                  np.full(6, w_path), np.full(n_soft, WEIGHT_SOFT * scale)])
        r = len(lo_rows)
        stages = np.array(sorted({r, n_hs + 6, split.n_hard, 0}, reverse=True), dtype=np.int64)
        max_iter = self.max_iter or 4 * (m + 1 + 2 * r)
        lo_y = np.append(lo, 0.0)
        hi_y = np.append(hi, 0.0 if float(xdot @ xdot) == 0.0 else min(max(scale_max, 0.0), 1.0))
        solver = self._active_set if self.backend == "active_set" else self._library
        y, status, iters, relax_from, slack, row_on = solver(H, g, H_relaxed, g_relaxed, lo_y, hi_y, A, lo_rows,
                                                             up_rows, stages, w_slack, max_iter)
        qdot = y[:m]
        qdot = np.minimum(np.maximum(qdot, lo), hi)
        s, path = _scale_and_path(jacobian, xdot, qdot)
        if relax_from >= r:
            relaxation = 0
        elif relax_from >= n_hs + 6:
            relaxation = 1
        elif relax_from >= n_hs:
            relaxation = 2
        else:
            relaxation = 3 if relax_from >= split.n_hard else 4
        labels = split.labels
        on = np.concatenate([row_on[:n_hs], row_on[n_hs + 6:]])
        active = tuple(lab for lab, a in zip(labels, on, strict=True) if a) + self._bound_labels(qdot, split, lo, hi)
        relaxed = self._relaxed(qdot, split) if relaxation in (1, 3, 4) else _NO_LABELS
        return StepSolution(qdot, s, path, status, iters, relaxation, slack, active, relaxed, yielded, lo, hi)

    # ------------------------------------------------------------------ pieces
    @staticmethod
    def _tighten(lower: np.ndarray, upper: np.ndarray, split: _Split):
        """The envelope box tightened by the single-joint rows, level by level (module doc)."""
        lo, hi = lower, upper
        yielded: list[str] = []
        for _, t_lo, t_hi, tags in split.bounds:
            new_lo, new_hi = tighten_box(lo, hi, t_lo, t_hi)
            for i, lab, b_lo, b_hi in tags:
                if new_lo[i] > b_hi + 1e-12 * (1.0 + abs(b_hi)) or new_hi[i] < b_lo - 1e-12 * (1.0 + abs(b_lo)):
                    yielded.append(lab)
            lo, hi = new_lo, new_hi
        return lo, hi, tuple(yielded)

    @staticmethod
    def _meets(qdot: np.ndarray, lo: np.ndarray, hi: np.ndarray, split: _Split) -> bool:
        """Whether the closed form meets the tightened box and the general rows (to rounding)."""
        tol = 1e-12 * (1.0 + float(np.abs(qdot).max()))
        if np.any(qdot < lo - tol) or np.any(qdot > hi + tol):
            return False
        if not len(split.lower):
            return True
        v = split.A @ qdot
        return bool(np.all(v >= split.lower - tol) and np.all(v <= split.upper + tol))

    @staticmethod
    def _relaxed(qdot: np.ndarray, split: _Split) -> tuple[str, ...]:
        if not len(split.lower):
            return _NO_LABELS
        v = split.A @ qdot
        tol = 1e-9 * (1.0 + float(np.abs(qdot).max()))
        return tuple(lab for lab, vj, l_, u_ in zip(split.labels, v, split.lower, split.upper, strict=True)
                     if vj < l_ - tol or vj > u_ + tol)

    @staticmethod
    def _bound_labels(qdot: np.ndarray, split: _Split, lo: np.ndarray, hi: np.ndarray) -> tuple[str, ...]:
        """Single-joint rows whose bound the command sits on (they bind)."""
        out = []
        for _, _, _, tags in split.bounds:
            for i, lab, b_lo, b_hi in tags:
                tol = 1e-9 * (1.0 + abs(qdot[i]))
                if (abs(qdot[i] - b_hi) <= tol and b_hi <= hi[i] + tol) or (abs(qdot[i] - b_lo) <= tol
                                                                            and b_lo >= lo[i] - tol):
                    out.append(lab)
        return tuple(out)

    @staticmethod
    def _active_set(H, g, H_relaxed, g_relaxed, lo, hi, A, l, u, stages, w_slack, max_iter):
        y = np.empty(H.shape[0])
        info = np.empty(INFO_SIZE)
        row_on = np.empty(len(l))
        solve_step_qp(H, g, H_relaxed, g_relaxed, lo, hi, A, l, u, stages, w_slack, max_iter, y, info, row_on)
        status = "active_set" + _STATUS[int(info[0])]
        return y, status, int(info[1]), int(stages[int(info[2])]), float(info[3]), row_on > 0.5

    def _library(self, H, g, H_relaxed, g_relaxed, lo, hi, A, l, u, stages, w_slack, max_iter):
        """ProxQP or DAQP on the same problem, relaxed by priority in the same stages."""
        m, r = H.shape[0], len(l)
        iters = 0
        for p, relax_from in enumerate(stages.tolist()):
            n_slack = r - relax_from
            Hy, gy = (H, g) if n_slack == 0 else relaxed_objective(H_relaxed, g_relaxed, w_slack, relax_from)
            C, b, meq, owner = step_constraints(lo, hi, A, l, u, relax_from, m + n_slack, m)
            y, lam, ok, it, code = self._solve_library(Hy, gy, C, b, meq, max_iter)
            iters += it
            if ok or p == len(stages) - 1:
                row_on = np.zeros(r, dtype=bool)
                tol = 1e-12 * (1.0 + float(np.abs(lam).max(initial=0.0)))
                for i, j in enumerate(owner):
                    if j >= 0 and (i < meq or lam[i] > tol):
                        row_on[j] = True
                slack = float(y[m:].max()) if n_slack else 0.0
                return y[:m], self.backend + ("" if ok else code), iters, relax_from, slack, row_on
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


def _finite_norm2(lower: np.ndarray, upper: np.ndarray) -> float:
    """‖max(|lower|, |upper|)‖² over the finite entries (the box's reach) [(rad/s)²]."""
    a = np.maximum(np.abs(lower), np.abs(upper))
    a = a[np.isfinite(a)]
    return float(a @ a)


def _scale_and_path(J: np.ndarray, xdot: np.ndarray, qdot: np.ndarray) -> tuple[float, float]:
    """``(clip(x̂ᵀJq̇/‖ẋ‖, 0, 1), ‖(I − x̂x̂ᵀ)Jq̇‖)`` (s = 1, ‖Jq̇‖ for ẋ = 0). A shortfall of E's
    speed below :data:`SCALE_ATOL` (rounding, or a vanishing twist) counts as s = 1: the planner's
    reference clock is not slowed for it."""
    v = J @ qdot
    nx2 = float(xdot @ xdot)
    if nx2 == 0.0:
        return 1.0, float(np.linalg.norm(v))
    s = float(xdot @ v) / nx2
    path = float(np.linalg.norm(v - s * xdot))
    if (1.0 - s) * math.sqrt(nx2) <= SCALE_ATOL:
        return 1.0, path
    return min(max(s, 0.0), 1.0), path
