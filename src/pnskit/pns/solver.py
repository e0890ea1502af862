"""The PNS solver: Parameterization through Null Space (paper, section 4, Figs. 11 and 14).

One :meth:`PNS.step` solves the inverse differential kinematics of a redundant arm for a
commanded twist ``ẋ`` of the task frame. Stages 1–4 are the paper's closed form, one compiled
call (:mod:`pnskit.kernel`):

1. ``J = J(q)`` (6 × m, linear rows first, world-aligned; eq. 1) and its full SVD ``J = U Σ Vᵀ``.
2. Detection and handling (eqs. 12–13, :mod:`.handling`): ``σ_crit = ε σ_max``; each
   ``σ_a < 2σ_crit`` → ``σ_a²/(4σ_crit) + σ_crit``.
3. Particular solution ``q̇_p = V_p Σ_mod⁻¹ Uᵀ ẋ`` and the orthonormal null-space basis
   ``N = V[:, p:]`` (``k = m − p`` columns; 2 for the RTR⁶ arm).
4. Criterion (6): ``min ½‖B q̇ − z_r‖²`` over ``q̇ = q̇_p + N t`` with ``B = diag(weights)`` and
   ``z_r = B Σ_j pref_j(q) + z_r,explicit`` (preferences such as :class:`.ConfigurationControl`,
   Fig. 10), solved in closed form: ``q̇_unc = q̇_p + N t*``.

Then the constraints (:mod:`.constraint`) are evaluated once on ``(state, q̇_unc)`` and the step
ends by one of two named algorithms (:class:`~.outcome.StepAlgorithm`), resolved once per step in
:meth:`PNS.build_problem` by :func:`~.outcome.resolve_algorithm` (``Problem.algorithm``): the one
pinned by ``PNS(algorithm=…)``, else the control step where an envelope box applies, else the
paper's step.

* **The paper's step** (:attr:`~.outcome.StepAlgorithm.PAPER`; no envelope: :meth:`PNS.paper`, or a
  bare kinematic query ``step(q, ẋ)``): eq. (7) as published — where q̇_unc violates a row that carries an urgency
  (joint limits, eq. 8; the paper's sphere, eq. 11), the row is held as an equality
  ``(A N) t = b − A q̇_p`` in the null space, rows taken by decreasing urgency while they add
  rank and the budget ``k`` lasts (the others reported in :attr:`StepResult.dropped_constraints`),
  the equality-constrained criterion solved in closed form (KKT); rows that declare ``recheck``
  are re-tested on the constrained q̇; dropped hard rows ``q̇_i = b`` are enforced by override.
  Inequality rows beyond the paper (the conditioning guard) are met, if q̇ violates them, by
  the step QP below without a box.
* **A control step** (:attr:`~.outcome.StepAlgorithm.CONTROL`; ``step(q, ẋ, qdot_prev=…, dt=…)``
  with the envelope on, as the :class:`~pnskit.control.Planner` calls it): one small QP
  (:mod:`.step_qp`) — the envelope box (:mod:`.envelope`), tightened by the single-joint rows; the hard
  and safety rows as inequalities; the task time-scaled before it is left; criterion (6) about
  q̇_unc — or no QP at all when q̇_unc already meets everything (:attr:`~.outcome.StepStatus.CLOSED_FORM`). The
  returned q̇ is inside the envelope box exactly.

How the step ended is :attr:`StepResult.status` (:class:`~.outcome.StepStatus`), derived from
:attr:`StepResult.diagnostics` (:class:`~.outcome.StepDiagnostics`) by :func:`~.outcome.step_status`.

What the criterion means. When J is regular, ``{q̇_p + N t}`` is exactly the solution set of
``J q̇ = ẋ``, so step 4 returns the KKT solution of ``min ½‖Bq̇ − z_r‖² s.t. J q̇ = ẋ`` for any
diagonal B > 0 (tested against a direct KKT solve). Near a singularity the handled ``q̇_p`` is no
longer an exact solution: the affine set is the null-space of the *modified* J through the damped
particular solution, and the criterion is minimised over that set; as ``J N = 0`` the task
residual ``‖J q̇ − ẋ‖ = ‖U(ΣΣ_mod⁻¹ − I)Uᵀẋ‖`` is the same for every t.

Bad input (NaN, inf, wrong shapes) raises :class:`~pnskit.errors.InputError` (a ``ValueError``)
naming the argument. Huge but finite ``ẋ``/``z_r`` may overflow in ``Σ_mod⁻¹``; the step is then
re-solved on inputs scaled by ``1/c`` and the result multiplied by ``c`` (exact for rows that are
homogeneous in q̇, such as the joint-limit rows), and finally saturated at ±``float max`` if it
still overflows (``diagnostics.scaled`` / ``diagnostics.saturated``). That rescaling is for the
paper's step; a control step's task is time-scaled instead: a twist with an entry beyond
:data:`TWIST_CAP` is solved as the same direction at ``f·ẋ`` (``f = TWIST_CAP / max|ẋᵢ|``), the tracked
joint velocity and the largest scale alike, and the scale reported is ``s·f`` (so ``J q̇ ≈ s ẋ`` of the
twist as given); a tracked joint velocity (``qdot_ref``) with an entry beyond the cap is slowed the same
way, f from the larger of the two. Exact: no arm moves E at 10⁴ m/s (or a joint at 10⁴ rad/s) in one
period, so s ≤ 1 does not bind on either side.
Without it the step QP, whose task column is −ẋ, lost the task from ≈ 10¹⁴ on (q̇ = 0 at
``SOLVER_LIMIT``), and the rescaling by 1/c (box and rows not homogeneous in q̇) let E move against ẋ.

Nothing of a step is kept on the solver or its terms: a step's result depends only on its
arguments (no warm start, no cache), so identical runs give identical logs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any, TypeVar

import numpy as np

from .._extension import avoidance_builder, fused_builder
from ..arm import Arm
from ..errors import InputError, InputTypeError, ModelError
from ..kernel import SIGMA_FLOOR, ChainKernel, chain_step_into, pns_buffer_into, step_layout
from ..kernel.avoidance_step import STATUS_NOT_CLEAN, avoidance_step_into
from ..kernel.control_tick import joint_path_tick_into
from ..kernel.step_records import STATUS_UNSOUND
from ..state import ArmState
from ..validation import as_configuration, as_count, as_flag, as_real, as_vector, fast_norm, is_clean_vector
from .constraint import HARD, Constraint, Rows, as_constraint, check_stacked, rows_of
from .envelope import Envelope, EnvelopeBox
from .objective import Objective, as_objective
from .outcome import (
    SCALE_EPS,
    DropReason,
    EnvelopeStage,
    QPOutcome,
    Relaxation,
    StepAlgorithm,
    StepDiagnostics,
    StepStatus,
    as_algorithm,
    resolve_algorithm,
    step_status,
)
from .step_qp import _OUTCOME, DEFAULT_BACKEND, StepQP, StepSolution, Tracking

__all__ = ["PNS", "StepResult", "StepAlgorithm", "StepStatus", "StepDiagnostics", "Problem", "HandledStage",
           "RowSelection"]

#: A joint-velocity preference: an :class:`~.objective.Objective` or a plain callable ``pref(q)``.
Preference = Callable[[np.ndarray], np.ndarray]

_NO_LABELS: tuple[str, ...] = ()
_FMAX = np.finfo(float).max
_F64 = np.dtype(np.float64)
_XSHAPE = (6,)
#: Inputs with all |entries| below this take the direct path (no overflow possible there).
_MODERATE = 1e100
#: A joint weight of B (criterion 6) is in [1/MAX_WEIGHT, MAX_WEIGHT]: B² stays finite and non-zero.
MAX_WEIGHT = 1e100
#: A control step's twist is solved at most this large per entry [m/s, rad/s], direction kept and the
#: factor moved into the task scale (module doc): far beyond any arm, far inside the step QP's range.
TWIST_CAP = 1e4


def _cap_factor(v: np.ndarray) -> float:
    """``TWIST_CAP / max|vᵢ|`` where a finite float vector has an entry beyond :data:`TWIST_CAP`, else 1.0
    (also for a non-finite one: it is validated where it is used)."""
    if not fast_norm(v) > TWIST_CAP:
        return 1.0
    big = max(abs(x) for x in v.tolist())
    return TWIST_CAP / big if TWIST_CAP < big < math.inf else 1.0


def _twist_factor(xdot: np.ndarray, qdot_ref: Any = None) -> float:
    """The time scaling ``f`` of a control step (module doc): :func:`_cap_factor` of the twist, and of the
    tracked joint velocity (a float array) where it is the larger one; 1.0 where neither passes the cap."""
    f = _cap_factor(xdot)
    if type(qdot_ref) is np.ndarray and qdot_ref.dtype.kind == "f":
        f = min(f, _cap_factor(qdot_ref))
    return f
#: Weight of a tracked joint velocity (``step(..., qdot_ref=…)``), × the mean of B²: 10⁴ above criterion (6)'s
#: preferences (the force), so the joint path, not the force, decides the null-space motion. It is *below* the
#: task's speed term (``step_qp.WEIGHT_SPEED`` = 10⁸ × b̄²(1 + reach)): where a row binds, the step keeps its
#: speed by moving in the null space rather than slowing along the path. That lets feasible paths through the
#: sphere's zones make progress; it is also what moves a planned trajectory's joints off its path near the map
#: (docs/limitations.md). Measured 2026-12-25 with the tracking above the speed (10⁹–10¹⁰): 2 of 8 seeded xArm7
#: plans left their path by more than 1 mm instead of 6, but 4 of the feasible-path tests with the avoidance
#: layer stopped for good at a ratchet (``LATE``), and 10⁷, 10⁸, 10¹¹, 10¹² were no better on both at once.
TRACK_WEIGHT = 1e4
#: A control step whose task was relaxed and whose E twist leaves the commanded direction by more
#: than this share of ‖ẋ‖ (plus an absolute 1e-9) reports :attr:`~.outcome.EnvelopeStage.LEAST_SQUARES`
#: (the path was not kept).
PATH_TOLERANCE = 1e-4
_RELAXATION = tuple(Relaxation)  # by level index (StepSolution.relaxation)
#: "J from the solver's chain" for the one-call step (:meth:`PNS._fused_step`).
_NO_J = np.zeros((0, 0))


def _f64(a: Any, shape: tuple[int, ...]) -> np.ndarray | None:
    """``a`` as the one-call step's kernel takes it: a writable C-contiguous float64 array of ``shape`` (``a``
    itself when it is one, else a copy); ``None`` when ``a`` is not a float array of that shape."""
    if type(a) is not np.ndarray or a.shape != shape:
        return None
    if a.dtype == _F64 and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, dtype=float, order="C") if a.dtype.kind == "f" else None


def _frozen_false(n: int) -> np.ndarray:
    a = np.zeros(n, dtype=bool)
    a.flags.writeable = False
    return a


# ------------------------------------------------------------------ results of the stages
@dataclass(slots=True)
class HandledStage:
    """Stage 2: the SVD of J with detection and handling (eqs. 12–13).

    Attributes:
        ut: Uᵀ (p × 6); v: V (m × m, its last k columns span the null space).
        sigma: (p,) singular values of J, descending; sigma_modified: after eq. (13).
        modified: (p,) bool, ``σ_a < 2σ_crit``; sigma_crit: ``max(ε σ_max, SIGMA_FLOOR)``.
    """

    ut: np.ndarray
    v: np.ndarray
    sigma: np.ndarray
    sigma_modified: np.ndarray
    modified: np.ndarray
    sigma_crit: float


@dataclass(slots=True, frozen=True)
class RowSelection:
    """The paper's eq. (7): the equality rows chosen by urgency within the budget ``k``.

    Attributes:
        A_t, b_t: the kept rows on t, ``(A N) t = b − A q̇_p`` (``None``: none kept).
        active, dropped, reasons: labels of the kept and dropped rows, one :class:`~.outcome.DropReason`
            per drop.
        forced: ``(joint, velocity)`` of dropped hard rows ``q̇_i = b`` (enforced by override).
        A, b: the kept rows on q̇; exact: ``(joint, velocity)`` of kept hard rows, set exactly.
    """

    A_t: np.ndarray | None = None
    b_t: np.ndarray | None = None
    active: tuple[str, ...] = _NO_LABELS
    dropped: tuple[str, ...] = _NO_LABELS
    reasons: tuple[DropReason, ...] = ()
    forced: tuple[tuple[int, float], ...] = ()
    A: np.ndarray | None = None
    b: np.ndarray | None = None
    exact: tuple[tuple[int, float], ...] = ()


@dataclass(slots=True)
class Problem:
    """A PNS step built up to its unconstrained optimum (:meth:`PNS.build_problem`).

    The stages, in order: state (q, J, placement, dt) → handled SVD (eqs. 12–13) → particular
    solution and null-space basis → criterion (6) and its unconstrained optimum.
    :meth:`PNS.solve` adds the constraints and ends the step (module doc).

    Attributes:
        state: the :class:`~pnskit.state.ArmState` every term of the step reads.
        command: (6,) the commanded twist as given [m/s, rad/s].
        xdot, z_r: the twist and the motion preference of criterion (6) the stages use
            (``command/scale`` and ``z_r/scale``; ``z_r`` ``None``: minimum norm).
        constraints: the step's constraints (solver's and the step's own).
        box: the envelope box (``None``: no envelope; unbounded for a control step pinned by
            ``PNS(algorithm="control")`` where no envelope applies).
        scale: the inputs were divided by this (huge-input path; 1 normally).
        twist_factor: a control step's twist (and tracked velocity) was multiplied by this
            (:data:`TWIST_CAP`; 1 normally): ``xdot = f·command``, the reported scale is the QP's × f.
        handled: stage 2. qdot_particular: ``q̇_p = V_p Σ_mod⁻¹ Uᵀ ẋ``; ux: ``Uᵀẋ``.
        null_space_basis: ``N = V[:, p:]`` (m × k).
        hessian, gradient: criterion (6) on t, ``½tᵀHt + gᵀt`` (``None``: H = I, g unset).
        t, qdot_unconstrained: the unconstrained optimum ``t*`` and ``q̇_p + N t*``.
        tracking: the joint path the step tracks (``qdot_ref`` of :meth:`PNS.step`), or ``None``.
        scale_max: the largest task scale the step may take (``scale_max`` of :meth:`PNS.step`).
        algorithm: the step algorithm :meth:`PNS.solve` runs (:func:`~.outcome.resolve_algorithm`).
    """

    state: ArmState
    command: np.ndarray
    xdot: np.ndarray
    z_r: np.ndarray | None
    constraints: tuple[Constraint, ...]
    box: EnvelopeBox | None
    handled: HandledStage
    ux: np.ndarray
    qdot_particular: np.ndarray
    null_space_basis: np.ndarray
    hessian: np.ndarray | None
    gradient: np.ndarray | None
    t: np.ndarray
    qdot_unconstrained: np.ndarray
    scale: float = 1.0
    tracking: Tracking | None = None
    scale_max: float = 1.0
    algorithm: StepAlgorithm = StepAlgorithm.PAPER
    twist_factor: float = 1.0


@dataclass(slots=True, kw_only=True)
class StepResult:
    """Everything one PNS step computed: the command, how the step ended, and the paper's quantities.

    A caller reads :attr:`qdot`, :attr:`status`, :attr:`task_scale` and the rows
    (:attr:`active_constraints`, :attr:`dropped_constraints`: the planner's log records both per
    step); the detail of how the step was computed is in :attr:`diagnostics`.

    Attributes:
        qdot: (m,) joint velocity [rad/s, m/s for prismatic joints].
        status: how the step ended (:class:`~.outcome.StepStatus`).
        algorithm: the step algorithm that ran (:class:`~.outcome.StepAlgorithm`; ``None``: a
            baseline solver, not a PNS step).
        task_scale: s ∈ [0, 1] of the time-scaled task (the share of ẋ that E follows along ẋ).
        active_constraints: labels of the rows enforced (that bind).
        dropped_constraints: labels of the rows not enforced: over the paper's budget or
            dependent (eq. 7), relaxed (a control step whose rows contradict the box) or
            yielded (a single-joint row clamped by a higher level); the reasons are
            ``diagnostics.drop_reasons``.
        diagnostics: :class:`~.outcome.StepDiagnostics` — the QP backend and iterations, the
            relaxation level, the envelope stage, the drop reasons, the path error, the box, the
            huge-input flags, and the terms' per-step findings (``diagnostics.terms``).
        qdot_particular: (m,) ``q̇_p = J⁺_mod ẋ`` (stage 3).
        qdot_unconstrained: (m,) ``q̇_p + N t*`` before constraint rows and boxes (stage 4).
        null_space_basis: (m, k) ``N``.
        t: (k,) null-space coordinates of the returned ``qdot`` (``Nᵀ q̇``).
        singular_values: (p,) singular values of J (unmodified), descending.
        singular_values_modified: (p,) after eq. (13).
        modified: (p,) bool mask, ``σ_a < 2σ_crit`` (eq. 12).
        sigma_crit: ``ε σ_max``.
        jacobian, xdot: the inputs of the step (for :attr:`task_error`).
        state: the step's :class:`~pnskit.state.ArmState` (q, J, the task frame's placement).

    The stage outputs (q̇_p, N, t, the singular values) stay on the result: they are the paper's
    quantities its users read (Figs. 11 and 14). The names ``qp_status``, ``qp_iterations``,
    ``relaxation``, ``envelope``, ``infeasible``, ``drop_reasons``, ``rows``, ``bounds``,
    ``path_error``, ``scaled`` and ``saturated`` are deprecated aliases that read
    :attr:`diagnostics` (kept for one release).

    Fields may share memory (e.g. ``qdot is qdot_particular`` for the plain
    minimum-norm step): copy an array before modifying it in place.
    """

    qdot: np.ndarray
    qdot_particular: np.ndarray
    qdot_unconstrained: np.ndarray
    null_space_basis: np.ndarray
    t: np.ndarray
    singular_values: np.ndarray
    singular_values_modified: np.ndarray
    modified: np.ndarray
    sigma_crit: float
    jacobian: np.ndarray
    xdot: np.ndarray
    status: StepStatus = StepStatus.CLOSED_FORM
    algorithm: StepAlgorithm | None = None
    task_scale: float = 1.0
    active_constraints: tuple[str, ...] = _NO_LABELS
    dropped_constraints: tuple[str, ...] = _NO_LABELS
    diagnostics: StepDiagnostics = field(default_factory=StepDiagnostics)
    state: ArmState | None = field(default=None, repr=False)

    @property
    def task_error(self) -> float:
        """``‖J q̇ − ẋ‖`` (computed on access) [m/s and rad/s mixed, Euclidean]; for entries near the float
        range (a twist of 1e308 answered literally) computed on the inputs scaled by their largest entry, so
        that it is a number (or ``inf``), not the NaN of an overflowed product."""
        J, qdot, xdot = self.jacobian, self.qdot, self.xdot
        with np.errstate(over="ignore", invalid="ignore"):
            err = float(np.linalg.norm(J @ qdot - xdot))
            if math.isfinite(err):
                return err
            big = max(float(np.abs(qdot).max(initial=0.0)), float(np.abs(xdot).max(initial=0.0)))
            if not (math.isfinite(big) and big > 0.0):
                return err
            scaled = float(np.linalg.norm(J @ (qdot / big) - xdot / big))
        return scaled * big if scaled < math.inf else math.inf

    @property
    def any_modified(self) -> bool:
        """Whether any singular value was propped up (the arm is near a singularity)."""
        return bool(self.modified.any())

    # ------------------------------------------------ deprecated aliases (one release)
    @property
    def qp_status(self) -> str:
        """Deprecated alias: the solver chain as one string (``"closed_form"``, ``"kkt"``, the QP's
        backend with ``":infeasible"``/``":iteration_cap"``/``":not_convex"``, or the paper's
        stages joined by ``"->"``); read :attr:`status` and :attr:`diagnostics` instead."""
        d = self.diagnostics
        qp = d.solver + d.qp_outcome.suffix
        if self.algorithm is not StepAlgorithm.PAPER:
            return qp  # a control step's QP (or its closed form), or a baseline's name
        out = "kkt" if d.kkt else "closed_form"
        if d.hard_rows_forced:
            out += "->hard_rows_enforced"
        return out if d.qp_outcome is QPOutcome.NOT_RUN else out + "->" + qp

    @property
    def qp_iterations(self) -> int:
        """Deprecated alias of ``diagnostics.qp_iterations``."""
        return self.diagnostics.qp_iterations

    @property
    def relaxation(self) -> int:
        """Deprecated alias of ``diagnostics.relaxation`` (0–4, :class:`~.outcome.Relaxation`)."""
        return self.diagnostics.relaxation

    @property
    def envelope(self) -> str:
        """Deprecated alias: ``diagnostics.envelope``'s value, with ``"+relaxed"`` (safety or hard
        rows relaxed) and ``"+repaired"`` (``diagnostics.box_repaired``) appended."""
        d = self.diagnostics
        out = d.envelope.value
        if d.envelope is not EnvelopeStage.NONE and d.relaxation >= Relaxation.SAFETY:
            out += "+relaxed"
        return out + "+repaired" if d.box_repaired else out

    @property
    def infeasible(self) -> bool:
        """Deprecated alias of ``diagnostics.infeasible``."""
        return self.diagnostics.infeasible

    @property
    def drop_reasons(self) -> tuple[str, ...]:
        """Deprecated alias of ``diagnostics.drop_reasons`` (as strings)."""
        return tuple(r.value for r in self.diagnostics.drop_reasons)

    @property
    def rows(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Deprecated alias of ``diagnostics.rows``."""
        return self.diagnostics.rows

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Deprecated alias of ``diagnostics.bounds``."""
        return self.diagnostics.bounds

    @property
    def path_error(self) -> float:
        """Deprecated alias of ``diagnostics.path_error``."""
        return self.diagnostics.path_error

    @property
    def scaled(self) -> bool:
        """Deprecated alias of ``diagnostics.scaled``."""
        return self.diagnostics.scaled

    @property
    def saturated(self) -> bool:
        """Deprecated alias of ``diagnostics.saturated``."""
        return self.diagnostics.saturated

    def __repr__(self) -> str:
        return (
            f"StepResult(status={self.status.name}, max|qdot|={float(np.abs(self.qdot).max()):.4g}, "
            f"sigma_min={self.singular_values[-1]:.3g}, modified={int(self.modified.sum())}, "
            f"active={list(self.active_constraints)}, dropped={list(self.dropped_constraints)}, "
            f"solver={self.diagnostics.solver!r}, s={self.task_scale:.3g})"
        )


#: ``StepResult.diagnostics``'s slot, which :class:`_QueryResult`'s property stands in front of.
_DIAGNOSTICS_SLOT = StepResult.__dict__["diagnostics"]
#: "Not made yet": the diagnostics of a :class:`_QueryResult` until first read.
_LAZY: Any = object()
_new_result = object.__new__
#: The fields of a bare query's result made from its buffer when first read (:class:`_QueryResult`).
_DEFERRED = ("qdot_particular", "null_space_basis", "t", "singular_values", "singular_values_modified", "modified",
             "jacobian", "status", "algorithm", "task_scale", "active_constraints", "dropped_constraints", "state")
_FIELDS = tuple(f.name for f in fields(StepResult))


class _QueryResult(StepResult):
    """The :class:`StepResult` of a bare kinematic query (:meth:`PNS._bare_step`). ``qdot``,
    ``qdot_unconstrained``, ``xdot`` and ``sigma_crit`` are stored by the step; the other fields
    (:data:`_DEFERRED`: the views of the kernel's buffer, the state, the constant outcome) are made
    from the buffer all at once when one of them is first read, and the diagnostics (the defaults:
    closed form, nothing dropped, the state's empty ``terms``) when first read — a query that reads
    only ``qdot`` does not pay for them. The values are the same whenever they are made (views of a
    buffer nothing else writes). Reads, writes and pickles as a StepResult."""

    __slots__ = ("_source",)
    _source: tuple[PNS, np.ndarray, np.ndarray]  # (solver, buffer, q) until the deferred fields are made

    def _fill(self) -> None:
        """Make the deferred fields from ``_source = (solver, buffer, q)`` (:meth:`PNS._bare_step`)."""
        pns, out, q = self._source
        lay = pns._bare_layout
        assert lay is not None
        j0, j1, jshape, s0, s1, v0, v1, vshape, sm0, sm1, mk0, mk1, qp0, qp1, t0, t1, p, deferred = lay[:-2]
        J = out[j0:j1].reshape(jshape)
        s = out[s0:s1]
        v = out[v0:v1].reshape(vshape)
        if s.item(p - 1) >= 2.0 * self.sigma_crit:
            smod, mask = s, pns._no_mod
        else:
            smod, mask = out[sm0:sm1], out[mk0:mk1] > 0.5
        state = ArmState(pns.arm, q, pns._fid)
        state.set_step_buffer(J, s, v, out, deferred)
        # no rows, no QP, s = 1: step_status gives CLOSED_FORM for the default diagnostics
        for name, value in (("qdot_particular", out[qp0:qp1]), ("null_space_basis", v[:, p:]), ("t", out[t0:t1]),
                            ("singular_values", s), ("singular_values_modified", smod), ("modified", mask),
                            ("jacobian", J), ("status", StepStatus.CLOSED_FORM), ("algorithm", StepAlgorithm.PAPER),
                            ("task_scale", 1.0), ("active_constraints", _NO_LABELS),
                            ("dropped_constraints", _NO_LABELS), ("state", state)):
            _SLOTS[name].__set__(self, value)
        del self._source

    @property
    def diagnostics(self) -> StepDiagnostics:
        try:
            return _DIAGNOSTICS_SLOT.__get__(self)
        except AttributeError:
            state = self.state
            assert state is not None
            d = StepDiagnostics(terms=state.diagnostics)
            _DIAGNOSTICS_SLOT.__set__(self, d)
            return d

    @diagnostics.setter
    def diagnostics(self, value: StepDiagnostics) -> None:
        if value is not _LAZY:
            _DIAGNOSTICS_SLOT.__set__(self, value)

    def __getstate__(self) -> tuple[None, dict[str, Any]]:
        # the fields only (every one made), not the solver the deferred ones are read through
        return None, {name: getattr(self, name) for name in _FIELDS}


#: StepResult's slots, which :class:`_QueryResult`'s deferred properties stand in front of.
_SLOTS = {name: StepResult.__dict__[name] for name in _DEFERRED}


def _deferred(name: str, slot: Any, source: str = "_source") -> property:
    """The property of a deferred field of a result made when first read (:class:`_QueryResult`,
    :class:`_FusedResult`): the slot, made first (``_fill``, from the attribute ``source``) if need be."""
    get, put = slot.__get__, slot.__set__

    def read(self: Any) -> Any:
        try:
            return get(self)
        except AttributeError:
            self._fill()
            return get(self)

    def write(self: Any, value: Any) -> None:
        try:
            get(self)
        except AttributeError:
            if hasattr(self, source):  # else being built field by field (unpickled, replace)
                self._fill()  # the others first: a written field is not overwritten later
        put(self, value)

    return property(read, write, doc=f"StepResult.{name} (made from the step's buffer when first read).")


for _name in _DEFERRED:
    setattr(_QueryResult, _name, _deferred(_name, _SLOTS[_name]))

#: ``StepResult.status``'s slot, which :class:`_ControlResult`'s property stands in front of.
_STATUS_SLOT = StepResult.__dict__["status"]


def _control_diagnostics(sol: StepSolution, xdot: np.ndarray, repaired: bool, terms: dict[str, Any]
                         ) -> StepDiagnostics:
    """The :class:`~.outcome.StepDiagnostics` of a control step from its step QP's solution."""
    reasons = (DropReason.RELAXED,) * len(sol.relaxed) + (DropReason.YIELDED,) * len(sol.yielded)
    return StepDiagnostics(
        solver=sol.backend, qp_outcome=sol.outcome, qp_iterations=sol.iterations,
        relaxation=_RELAXATION[sol.relaxation], envelope=_envelope_stage(sol, xdot),
        box_repaired=repaired, drop_reasons=reasons, path_error=sol.path_error,
        bounds=(sol.lower, sol.upper), terms=terms)


class _ControlResult(StepResult):
    """The :class:`StepResult` of a control step (:meth:`PNS._control_step`): its ``diagnostics`` and
    ``status`` — which the control loop does not read — made from the step QP's solution when first
    read (``_solution = (solution, ẋ, box repaired, the state's terms)``); the values are those the
    step had when it returned (the status is made before a diagnostics written over the step's own).
    Reads, writes and pickles as a StepResult."""

    __slots__ = ("_solution",)
    _solution: tuple[StepSolution, np.ndarray, bool, dict[str, Any]]

    @property
    def diagnostics(self) -> StepDiagnostics:
        try:
            return _DIAGNOSTICS_SLOT.__get__(self)
        except AttributeError:
            d = _control_diagnostics(*self._solution)
            _DIAGNOSTICS_SLOT.__set__(self, d)
            return d

    @diagnostics.setter
    def diagnostics(self, value: StepDiagnostics) -> None:
        if hasattr(self, "_solution"):  # else being built field by field (unpickled, replace)
            self.status  # noqa: B018 - from the step's own diagnostics, before they are written over
        _DIAGNOSTICS_SLOT.__set__(self, value)

    @property
    def status(self) -> StepStatus:
        try:
            return _STATUS_SLOT.__get__(self)
        except AttributeError:
            status = step_status(self.diagnostics, self._solution[0].task_scale)
            _STATUS_SLOT.__set__(self, status)
            return status

    @status.setter
    def status(self, value: StepStatus) -> None:
        _STATUS_SLOT.__set__(self, value)

    def __getstate__(self) -> tuple[None, dict[str, Any]]:
        return None, {name: getattr(self, name) for name in _FIELDS}


#: The fields of a one-call control step's result made when first read (:class:`_FusedResult`).
_FUSED_DEFERRED = ("qdot_particular", "qdot_unconstrained", "null_space_basis", "t", "singular_values_modified",
                   "modified")
_FUSED_SLOTS = {name: StepResult.__dict__[name] for name in _FUSED_DEFERRED}
_SOLUTION_SLOT = _ControlResult.__dict__["_solution"]


class _FusedResult(_ControlResult):
    """The :class:`StepResult` of a one-call control step (:meth:`PNS._fused_step`): the fields the control
    loop reads (q̇, the scale, J, σ, the rows' labels, the state) are stored by the step; the views of the
    kernel's buffer it does not read (:data:`_FUSED_DEFERRED`), the step QP's solution and from it the
    diagnostics and status are made when first read, all at once, from ``_fused`` (the buffers nothing
    else writes). Reads, writes and pickles as a StepResult."""

    __slots__ = ("_fused",)
    _fused: tuple

    def _fill(self) -> None:
        (pns, out, tightened_at, v, repaired, status, iterations, relaxation, slack, path_error, active, relaxed,
         yielded, solved) = self._fused
        lay = pns._fused_layout
        p = pns.p
        s = self.singular_values
        if s.item(p - 1) >= 2.0 * self.sigma_crit:
            smod, mask = s, pns._no_mod
        else:
            smod, mask = out[lay[8]:lay[9]], out[lay[10]:lay[11]] > 0.5
        qdot = self.qdot
        N = v[:, p:]
        for name, value in (("qdot_particular", out[lay[12]:lay[13]]), ("qdot_unconstrained", out[lay[18]:lay[19]]),
                            ("null_space_basis", N), ("t", N.T @ qdot), ("singular_values_modified", smod),
                            ("modified", mask)):
            _FUSED_SLOTS[name].__set__(self, value)
        outcome = QPOutcome.NOT_RUN if status < 0 else _OUTCOME[status]
        backend = "closed_form" if outcome is QPOutcome.NOT_RUN else DEFAULT_BACKEND
        sol = StepSolution(qdot, self.task_scale, path_error, backend + outcome.suffix, iterations, relaxation, slack,
                           active, relaxed, yielded, out[tightened_at[0]:tightened_at[1]],
                           out[tightened_at[1]:tightened_at[2]], backend, outcome)
        state = self.state
        assert state is not None
        _SOLUTION_SLOT.__set__(self, (sol, solved, repaired, state.diagnostics))
        del self._fused

    def __getstate__(self) -> tuple[None, dict[str, Any]]:
        return None, {name: getattr(self, name) for name in _FIELDS}


for _name, _slot in (*_FUSED_SLOTS.items(), ("_solution", _SOLUTION_SLOT)):
    setattr(_FusedResult, _name, _deferred(_name, _slot, "_fused"))


_Solver = TypeVar("_Solver", bound="PNS")


def _of_this_arm(term: Any, arm: Arm) -> Any:
    """``term`` if it was made for ``arm`` as far as it says (its ``joint_names`` / ``indices``, or ``nq``): a
    constraint or preference built for another arm was accepted and failed in a numpy broadcast when its rows
    first fired (InputError naming the term and both arms' joints otherwise)."""
    names = getattr(term, "joint_names", None)
    label = getattr(term, "name", type(term).__name__)
    own = tuple(arm.joint_names)
    if isinstance(names, tuple) and names:
        idx = getattr(term, "indices", None)
        fits = set(names) <= set(own) and (idx is None or [own.index(n) for n in names] == list(np.asarray(idx)))
        if not fits:
            raise InputError(f"{label} was made for another arm (joints {list(names)}), not this one ({list(own)})")
    nq = getattr(term, "nq", None)
    if isinstance(nq, (int, np.integer)) and not isinstance(nq, bool) and nq != arm.nq:
        raise InputError(f"{label} was made for an arm of {nq} joints, not this one of {arm.nq} ({list(own)})")
    return term


class PNS:
    r"""Inverse differential kinematics by Parameterization through Null Space.

    Args:
        arm: the arm (:func:`pnskit.load_arm`).
        epsilon: ε of eq. (12), ``σ_crit = ε σ_max``.
        weights: diagonal of B (positive, (nq,)); default ones (B = I).
        frame: task frame whose twist is commanded (default ``arm.end_frame``).
        constraints: :class:`~pnskit.pns.constraint.Constraint` objects evaluated every step
            (objects with only a ``rows(q, q̇)`` method are wrapped).
        preferences: :class:`~pnskit.pns.objective.Objective` objects or callables
            ``pref(q) -> (nq,)`` joint-velocity preferences [rad/s]; summed into
            ``v_pref``, and ``z_r = B v_pref`` (+ the ``z_r`` passed to :meth:`step`).
        velocity_limits, acceleration_limits, position_limits: the envelope
            (module doc). ``None`` (default): on for every step that gives ``dt``
            (a control loop), off for a bare kinematic query. ``True``: always
            (acceleration and position limits then require ``dt``). ``False``: off.
            An (nq,) array: these limits instead of the arm's [rad/s | rad/s²];
            ``position_limits`` takes a ``(lower, upper)`` pair.
        max_rows: the paper's row budget (default and maximum ``k = m − p``).
        rank_tol: a paper row is dropped as dependent when the part of its ``A N`` row
            orthogonal to the rows already kept is below ``rank_tol ·‖A_j‖``.
        qp: the solver of the step QP: ``"active_set"`` (compiled, default) or any QP solver qpsolvers
            has installed, by its name (``"daqp"``, ``"proxqp"``, ``"osqp"``, …), as Pink's ``solver=``
            (:func:`~.step_qp.available_backends`). An unknown or missing one raises
            :class:`~pnskit.errors.InputError` here.
        qp_max_iter: the step QP's iteration cap (default: :class:`~.step_qp.StepQP`'s).
        avoid_singularities: append the singularity-distance layer's preferences and constraints
            (paper, eqs. 9–11, and the conditioning guard) after the ones given — exactly
            :func:`pnskit.avoidance.terms`\ ``(arm, avoidance_options)``, so that
            ``PNS(arm, preferences=t.preferences, constraints=t.constraints)`` is the same solver.
        avoidance_options: an :class:`~pnskit.avoidance.AvoidanceOptions` (or a dict of its fields)
            for that layer; only with ``avoid_singularities``.
        algorithm: the step algorithm (:class:`~.outcome.StepAlgorithm` or its name). ``None``
            (default): per step by :func:`~.outcome.resolve_algorithm` — the control step where an
            envelope box applies, else the paper's step. ``"paper"``: always the paper's step (no
            envelope: limits left ``None`` are off, explicit ones are an error). ``"control"``: always
            the control step (the step QP; without an envelope box, in an unbounded one).

    Behaviour comes from the objects passed in (as Pink's ``solve_ik`` takes its limits): this
    class knows nothing of singular maps; the layer above it builds the terms
    (``pnskit._extension``).

    Raises:
        InputError: a parameter out of range; ``avoidance_options`` with an unknown key (named, with
            the valid ones), or given without ``avoid_singularities``.
    """

    def __init__(
        self,
        arm: Arm,
        epsilon: float = 1e-3,
        weights: Sequence[float] | None = None,
        frame: str | None = None,
        constraints: Iterable[Any] = (),
        preferences: Iterable[Any] = (),
        velocity_limits: bool | Sequence[float] | None = None,
        max_rows: int | None = None,
        rank_tol: float = 1e-6,
        acceleration_limits: bool | Sequence[float] | None = None,
        position_limits: bool | tuple[Sequence[float], Sequence[float]] | None = None,
        qp: str = DEFAULT_BACKEND,
        qp_max_iter: int | None = None,
        avoid_singularities: bool = False,
        avoidance_options: Any = None,
        algorithm: StepAlgorithm | str | None = None,
    ) -> None:
        if not isinstance(arm, Arm):
            raise InputTypeError(f"arm must be a pnskit Arm (pnskit.load_arm, load_robot), got {type(arm).__name__}")
        self.arm = arm
        #: The step algorithm pinned by ``algorithm=`` (``None``: :func:`~.outcome.resolve_algorithm`'s rule).
        self.algorithm = as_algorithm(algorithm)
        m = arm.nq
        if not (isinstance(epsilon, (int, float, np.integer, np.floating)) and not isinstance(epsilon, (bool, np.bool_))
                and math.isfinite(epsilon) and 0 < epsilon < 0.5):
            raise InputError(f"epsilon must be a finite number in (0, 0.5), got {epsilon!r}")
        self.epsilon = float(epsilon)
        self.frame = arm.end_frame if frame is None else frame
        self._fid = arm.frame_id(self.frame)
        if weights is None:
            w = np.ones(m)
        else:
            w = as_vector(weights, m, "weights", arm.joint_names)
            bad_w = (w <= 0) | (w > MAX_WEIGHT) | (w < 1.0 / MAX_WEIGHT)  # B² must not overflow nor underflow
            if np.any(bad_w):
                bad = [arm.joint_names[i] for i in np.flatnonzero(bad_w)]
                raise InputError(f"weights must be positive and in [1e-100, 1e100] (B = diag(weights) full rank, "
                                 f"B² finite); not for {bad}")
        self.weights = w
        self._w2 = w * w
        self._track_weight = TRACK_WEIGHT * float(self._w2.mean())  # the tracking term's weight (per step: a constant)
        self._unit = bool(np.all(w == 1.0))
        self._track_w = np.sqrt(self._w2 + self._track_weight)  # √(B² + W) of the tracking term (_problem)
        for name, given in (("constraints", constraints), ("preferences", preferences)):
            if isinstance(given, (str, bytes)) or not hasattr(given, "__iter__"):  # 5 raised "'int' is not iterable"
                raise InputTypeError(f"{name} must be a list (or another iterable) of them, got {type(given).__name__}")
        self.constraints: list[Constraint] = [as_constraint(_of_this_arm(c, arm)) for c in constraints]
        self.preferences: list[Objective] = [as_objective(_of_this_arm(p, arm)) for p in preferences]
        flags = {"velocity_limits": velocity_limits, "acceleration_limits": acceleration_limits,
                 "position_limits": position_limits}
        if self.algorithm is StepAlgorithm.PAPER:
            asked = sorted(k for k, v in flags.items() if v is not None and v is not False)
            if asked:
                raise InputError(f"the paper's step has no envelope: {', '.join(asked)} cannot be used with "
                                 "algorithm='paper'")
            velocity_limits = acceleration_limits = position_limits = False
        #: The envelope of a step that gives ``dt`` (:mod:`.envelope`; ``None`` means on).
        self.envelope = Envelope(
            arm,
            velocity=True if velocity_limits is None else velocity_limits,
            acceleration=True if acceleration_limits is None else acceleration_limits,
            position=True if position_limits is None else position_limits,
        )
        #: Limits asked for explicitly (``True`` or an array): they apply to bare steps too.
        self._explicit = {k for k, v in flags.items() if v is not None and v is not False}
        self._query_envelope = (
            Envelope(arm, velocity=True if velocity_limits is None else velocity_limits,
                     acceleration=False, position=False)
            if "velocity_limits" in self._explicit else None
        )
        self.velocity_limit = self.envelope.velocity
        #: Task dimension: a 6-D twist of :attr:`frame`.
        self.n_task = 6
        self.p = min(self.n_task, m)
        self.k = m - self.p
        self.max_rows = self.k if max_rows is None else as_count(max_rows, "max_rows (the redundancy m − p at most)",
                                                                  0, self.k)
        self.rank_tol = as_real(rank_tol, "rank_tol", 0.0, 1.0, low_open=True)  # it divides (the kept rows' test)
        #: The step QP of a control step (:mod:`.step_qp`).
        self.step_qp = StepQP(w, backend=qp, max_iter=qp_max_iter)
        #: The arm's compiled chain kinematics (None: J from Pinocchio, e.g. a branched model).
        self._chain = _compiled_chain(arm, self._fid)
        layout = step_layout(m, self.n_task)
        self._size = layout["size"][0]
        self._slices = {k: slice(o, o + int(np.prod(shape))) for k, (o, shape) in layout.items() if k != "size"}
        self._jshape = (self.n_task, m)
        self._vshape = (m, m)
        self._no_zr = np.empty(0)
        self._no_mod = _frozen_false(self.p)
        self._m = m
        self._qshape = (m,)
        self._eye_k = np.eye(self.k)
        self._inf_box = (np.full(m, -np.inf), np.full(m, np.inf))
        self._no_box = EnvelopeBox(*self._inf_box)  # a pinned control step without an envelope
        #: The bare query's fast path (:meth:`_bare_step`): a compiled chain and no limit that applies without dt.
        self._bare_layout = (None if self._chain is None or self._explicit or self._query_envelope is not None
                             else _bare_layout(layout, m, self.n_task))
        #: Whether the singularity-distance layer's terms were added (``avoid_singularities``).
        self.avoid_singularities = False
        #: The one-call control step (:meth:`_fused_step`): ``(terms it was packed for, pack or None, the
        #: envelope, step QP, weights, ε and algorithm it was made with)``.
        self._fused: tuple[tuple, Any, tuple] = ((None,), None, (None,) * 5)
        self._no_track = (0.0, np.zeros(0), np.zeros(0), self._track_w)
        self._control_algorithm = resolve_algorithm(self.algorithm, True)
        self._zero_correction = np.zeros(m)
        # the offsets of the PNS buffer the one-call step reads (and its state's deferred views: with the
        # placement for a J of the buffer, without it for a J given with the state)
        fl = _layout_offsets(layout, m, self.n_task)
        self._fused_layout = (*fl, (-1, -1, -1, -1, *fl[17][4:]))
        self._chain_arg = self._chain if self._chain is not None else np.zeros((1, 1))
        self._add_avoidance(avoid_singularities, avoidance_options, paper=False)

    def _add_avoidance(self, avoid: bool, options: Any, paper: bool) -> None:
        """Append the distance layer's preferences and constraints (``avoid_singularities=True``:
        :func:`pnskit.avoidance.terms` of ``options``, through ``pnskit._extension``)."""
        if not as_flag(avoid, "avoid_singularities"):
            if options:
                raise InputError("avoidance_options are given but avoid_singularities is False")
            return
        builder = avoidance_builder()
        if builder is None:  # pragma: no cover - only if pnskit's root package was bypassed
            raise InputError("avoid_singularities=True needs the singularity-distance layer (import pnskit)")
        preferences, constraints = builder(self.arm, options, paper)
        self.add(preferences=preferences, constraints=constraints)
        self.avoid_singularities = True

    def add(self, preferences: Iterable[Any] = (), constraints: Iterable[Any] = ()) -> None:
        """Append objectives and constraints (as the constructor's arguments) to the solver."""
        self.preferences.extend(as_objective(_of_this_arm(p, self.arm)) for p in preferences)
        self.constraints.extend(as_constraint(_of_this_arm(c, self.arm)) for c in constraints)

    @classmethod
    def paper(cls: type[_Solver], arm: Arm, **kwargs: Any) -> _Solver:
        """The paper's method as published (eqs. 6–8, 12–13): no speed, acceleration or
        position envelope, even in a control loop. Keyword arguments as for :class:`PNS`; with
        ``avoid_singularities=True`` the paper's own avoidance layer, the repulsive force (eq. 10)
        and the safety-sphere row of eq. (11) — not the braking rows, the speed cap or the
        conditioning guard, which are pnskit's (``avoidance_options`` may ask for them:
        :meth:`AvoidanceOptions.paper <pnskit.avoidance.AvoidanceOptions.paper>`). Every step runs
        :attr:`StepAlgorithm.PAPER <.outcome.StepAlgorithm.PAPER>`."""
        kwargs.setdefault("algorithm", StepAlgorithm.PAPER)
        avoid, options = kwargs.pop("avoid_singularities", False), kwargs.pop("avoidance_options", None)
        solver = cls(arm, **kwargs)
        solver._add_avoidance(avoid, options, paper=True)
        return solver

    # ------------------------------------------------------------------ API
    def jacobian(self, q: Any) -> np.ndarray:
        """Task Jacobian at ``q`` (6 × m) of the solver's frame."""
        return self.arm.frame_jacobian(self._check_q(q), self._fid)

    def state(self, q: Any) -> ArmState:
        """The validated :class:`~pnskit.state.ArmState` of ``q`` at the solver's frame."""
        return ArmState(self.arm, self._check_q(q), self._fid)

    def step(
        self,
        q: Any,
        xdot: Any,
        z_r: Any = None,
        constraints: Iterable[Any] = (),
        *,
        qdot_prev: Any = None,
        dt: float | None = None,
        qdot_ref: Any = None,
        qdot_correction: Any = None,
        scale_max: float = 1.0,
    ) -> StepResult:
        """One PNS step: joint velocity for the twist ``xdot`` of the task frame at ``q``.

        ``step(...)`` is ``solve(build_problem(...))``, with the huge-input path of the
        module doc when the direct solve overflows. A bare kinematic query (``step(q, ẋ)`` with no
        rows, preferences or envelope, float64 inputs below 1e100) returns the same result from one
        compiled call without building the :class:`Problem`; its diagnostics are made when first read.

        Args:
            q: configuration (m,), or an :class:`~pnskit.state.ArmState` of this solver's arm
                and frame (its J is reused).
            xdot: twist of the frame, ``[v (m/s); ω (rad/s)]`` in world-aligned axes, (6,).
            z_r: explicit motion preference of criterion (6), (m,), added to
                ``B Σ pref(q)``; ``None`` with no preferences = weighted minimum norm.
            constraints: extra constraints for this step only.
            qdot_prev: the joint velocity commanded in the previous period
                [rad/s, m/s], for the acceleration limit; ``None`` = at rest.
            dt: the control period [s] the returned q̇ is held for. Given, the
                envelope applies (module doc); omitted, the step is a kinematic query.
            qdot_ref, qdot_correction: a joint path to track in this step [rad/s, m/s], (m,) each:
                its velocity at full speed and a feedback toward it (the planner passes
                :meth:`~pnskit.control.reference.Reference.joint_preference` of a reference that
                knows a joint path). With priority over the task's speed and over criterion (6)'s
                preferences, the step follows ``s·q̇_ref + q̇_correction`` at the task's scale s:
                criterion (6) becomes ``½‖Bq̇ − z_r‖² + ½ W b̄² ‖q̇ − s q̇_ref − q̇_correction‖²``
                (W = :data:`TRACK_WEIGHT`; the closed form takes it at s = 1).
            scale_max: the largest task scale s ∈ [0, 1] this step may take: the planner's preview
                of the path ahead (:meth:`~pnskit.control.reference.Reference.preview_scale`), so
                that E slows down before the limits would force it off the path. Below 1 the step
                is a QP (the closed form is s = 1).

        Raises:
            ValueError: non-finite or wrongly shaped ``q``, ``xdot``, ``z_r``,
                ``qdot_prev``; a non-positive ``dt``; explicit acceleration or
                position limits without ``dt``; ``qdot_correction`` without ``qdot_ref``.
        """
        if qdot_ref is None and qdot_correction is not None:  # it was dropped without a word
            raise InputError("qdot_correction is a feedback toward a tracked joint path: pass qdot_ref with it")
        if (dt is None and z_r is None and qdot_prev is None and qdot_ref is None
                and isinstance(scale_max, float) and scale_max == 1.0
                and not constraints and not self.constraints and not self.preferences):
            res = self._bare_step(q, xdot)
            if res is not None:
                return res
        if dt is not None and z_r is None and not constraints and self.preferences:
            res = self._fused_step(q, xdot, qdot_prev, dt, qdot_ref, qdot_correction, scale_max)
            if res is not None:
                return res
        problem = self.build_problem(q, xdot, z_r, constraints, qdot_prev=qdot_prev, dt=dt, qdot_ref=qdot_ref,
                                     qdot_correction=qdot_correction, scale_max=scale_max)
        if problem.scale == 1.0:
            res = self.solve(problem)
            # Plain minimum-norm step: ‖q̇‖ = ‖q̇_p‖ ≤ ‖ẋ‖/σ_crit < 1e100/σ_crit is finite
            # whenever σ_crit > 1e-200, so the output check is only needed otherwise.
            if (res.qdot is res.qdot_particular and res.sigma_crit > 1e-200) or math.isfinite(fast_norm(res.qdot)):
                return res
            problem = self._rescaled(problem)
        return self.solve(problem)

    def _bare_step(self, q: Any, xdot: Any) -> StepResult | None:
        """A bare kinematic query (no rows, preferences, envelope or tracking) on clean inputs: stages
        1–4 in one compiled call and the paper's step without rows, ``q̇ = q̇_unc`` — what
        ``solve(build_problem(q, ẋ))`` returns, bit for bit, without building the :class:`Problem`.
        ``None``: anything else (an :class:`~pnskit.state.ArmState`, inputs to validate or convert,
        huge entries, an overflow, a pinned control step, an explicit limit, Pinocchio kinematics)
        takes the general path, which validates and reports."""
        lay = self._bare_layout
        # one bound for both: finite, and ẋ below the huge-input threshold (a huge q goes the general way too)
        if (lay is None or self.algorithm is StepAlgorithm.CONTROL or type(q) is not np.ndarray
                or type(xdot) is not np.ndarray or q.dtype is not _F64 or xdot.dtype is not _F64
                or q.shape != self._qshape or xdot.shape != _XSHAPE
                or not math.hypot(*q.tolist(), *xdot.tolist()) < _MODERATE):
            return None
        out = np.empty(self._size)
        sc = chain_step_into(q, self._chain, xdot, self.epsilon, SIGMA_FLOOR, self._no_zr, self.weights,
                             self._unit, out)
        qdot = out[lay[-2]:lay[-1]]
        # B = I, no z_r: q̇ = q̇_p (t* = 0), ‖q̇_p‖ ≤ ‖ẋ‖/σ_crit < 1e100/σ_crit is finite whenever
        # σ_crit > 1e-200 (as in step), so the overflow check is only needed otherwise
        if not (self._unit and sc > 1e-200) and not math.isfinite(fast_norm(qdot)):
            return None  # overflow: the general path re-solves on scaled inputs
        # qdot, xdot and σ_crit stored directly (the keyword __init__ costs several times more); the
        # other fields are made from the buffer when first read (_QueryResult)
        r = _new_result(_QueryResult)
        r.qdot = r.qdot_unconstrained = qdot
        r.xdot = xdot
        r.sigma_crit = sc
        r._source = (self, out, q)
        return r

    def _fused_pack(self) -> tuple | None:
        """``(pack, the envelope's arguments, the core's)`` of the one-call step for the solver's present terms
        (the pack: ``pnskit._extension``), or ``None``: remade when the terms change (or the envelope, the step
        QP, the weights, ε or the algorithm is replaced), ``None`` for the paper's step, a library QP backend, no
        envelope or terms that are not exactly the distance layer's."""
        terms = (tuple(self.preferences), tuple(self.constraints))
        built, made, others = self._fused
        env, qp, w, eps, alg = others
        if (built == terms and env is self.envelope and qp is self.step_qp and w is self.weights
                and eps == self.epsilon and alg is self.algorithm):
            return made
        builder = fused_builder()
        made = None
        env = self.envelope
        if (builder is not None and self.algorithm is not StepAlgorithm.PAPER and not env.empty
                and self.step_qp.backend == DEFAULT_BACKEND and self.n_task == 6):
            pack = builder(list(self.preferences), list(self.constraints), self._fid, self._m)
            if pack is not None:
                made = (pack, (env._v, env._a, env._lower, env._upper, env.velocity is not None,
                               env.acceleration is not None, env.lower is not None),
                        (float(self.epsilon), SIGMA_FLOOR, np.ascontiguousarray(self.weights, dtype=float),
                         self._unit))
        self._fused = (terms, made, (self.envelope, self.step_qp, self.weights, self.epsilon, self.algorithm))
        return made

    def _fused_step(self, q: Any, xdot: Any, qdot_prev: Any, dt: Any, qdot_ref: Any, qdot_correction: Any,
                    scale_max: Any) -> StepResult | None:
        """A control step of the distance layer's terms in one compiled call
        (:func:`pnskit.kernel.avoidance_step.avoidance_step_into`): what the composed step
        (``solve(build_problem(...))``) returns, bit for bit, for clean inputs; the fields the control
        loop does not read are made when first read (:class:`_FusedResult`). ``None``: anything else
        (inputs to validate or convert, other terms, huge entries, a command that overflowed) takes the
        composed path, which validates and reports."""
        made = self._fused_pack()
        if made is None:
            return None
        pack, box_args, core_args = made
        qs = self._qshape
        # types, shapes and layouts here (another dtype or layout would compile another signature: a copy
        # is passed instead); finiteness and size in the kernel
        if type(q) is np.ndarray:
            qq = _f64(q, qs)
            if qq is None:
                return None
            state = ArmState(self.arm, q, self._fid)
        elif isinstance(q, ArmState) and q.arm is self.arm and q.frame_id == self._fid and q.dt is None:
            state = q
            qq = _f64(q.q, qs)
            if qq is None:
                return None
        else:
            return None
        x = _f64(xdot, _XSHAPE)
        prev = self.envelope._no_prev if qdot_prev is None else _f64(qdot_prev, qs)
        if x is None or prev is None:
            return None
        if not (type(dt) is float and 0.0 < dt < math.inf and type(scale_max) is float and 0.0 <= scale_max <= 1.0):
            return None
        command = x
        f = _twist_factor(x, qdot_ref)
        if f != 1.0:  # the same direction, slower (module doc; as build_problem does)
            x = x * f
            scale_max = min(1.0, scale_max / f)
        track = self._fused_track(qdot_ref, qdot_correction, f)
        if track is None:
            return None
        if state.has_jacobian or self._chain is None:
            J = _f64(state.jacobian, self._jshape)
            if J is None:
                return None
        else:
            J = _NO_J
        terms, query, families = pack.arguments(dt, self.arm.velocity_limit)
        work = pack.work()
        (sc, consistent, radius, k, n_force, n_on, r, na, nr, ny, status, unsound, iterations, relaxation, slack,
         task_scale, path_error) = avoidance_step_into(qq, J, self._chain_arg, x, prev, dt, scale_max, track,
                                           core_args, box_args, query, families, terms,
                                           self.step_qp._constants_fields, work)
        if status <= STATUS_NOT_CLEAN:
            return None  # not finite, huge or overflowed: the composed path validates or re-solves scaled
        if status == STATUS_UNSOUND:
            raise InputError(pack.unsound(work, unsound))
        res = self._fused_result(pack, work, state, J, x, dt, None if qdot_prev is None else prev, sc, consistent,
                                 radius, k, n_force, n_on, na, nr, ny, status, iterations, relaxation, slack,
                                 task_scale, path_error)
        if f != 1.0:
            res.xdot = command
            res.task_scale = task_scale * f
        return res

    def _fused_track(self, qdot_ref: Any, qdot_correction: Any, f: float) -> tuple | None:
        """The one-call step's tracking arguments (the velocity × the twist's factor ``f``), or ``None``
        for inputs the composed path converts or validates."""
        if qdot_ref is None:
            return self._no_track
        qs = self._qshape
        tv = _f64(qdot_ref, qs)
        tc = self._zero_correction if qdot_correction is None else _f64(qdot_correction, qs)
        if tv is None or tc is None:
            return None
        return (self._track_weight, tv if f == 1.0 else tv * f, tc, self._track_w)

    def reset(self, q: Any = None, dt: float | None = None) -> None:
        """Start a new run: forget what the steps carry from one to the next — the distance layer's tracked
        foot points (:meth:`SingularityDistance.forget <pnskit.avoidance.SingularityDistance.forget>`), so
        that the next step's distance query starts from its configuration alone. The Planner calls it at the
        start of every run; a loop of one's own calls it where its run starts.

        With the run's first configuration ``q`` and its control period ``dt`` [s], the query from nothing is
        made here, before the run, by a step at rest at ``q`` whose result is dropped: the first step of the
        run then starts tracked, as every later one does. On a numerical map the query from nothing projects
        every start (the xArm7's: ≈ 0.5 ms of CPU, against ≈ 0.06 ms tracked), a deadline a 1 kHz loop's
        first tick would miss. The run's log is then a function of its inputs as before; it differs from the
        unprimed run's by rounding (≤ 10⁻¹³ rad on the xArm7's approach tasks). A prime that fails (an
        unusable ``q``) is forgotten: the run's first step meets the input and reports it."""
        distances: list[Any] = []
        for term in (*self.preferences, *self.constraints):
            distance = getattr(term, "distance", None)
            forget = getattr(distance, "forget", None)
            if callable(forget) and all(distance is not d for d in distances):
                distances.append(distance)
                forget()
        if q is None or not distances:
            return
        if dt is None:
            raise InputError("reset(q) primes the first step's distance query at its control period: pass dt too")
        try:
            self.step(q, np.zeros(self.n_task), qdot_prev=np.zeros(self._m), dt=dt)
        except Exception:  # the run's first step meets the same input and reports it there
            for distance in distances:
                distance.forget()

    def path_step(self, state: ArmState, path: tuple, sample: np.ndarray, qdot_prev: np.ndarray, dt: float,
                  scale_max: float) -> StepResult | None:
        """A control tick on a straight joint path in one compiled call (:mod:`pnskit.kernel.control_tick`): the
        path's sample at ``state`` (E's kinematics recorded on it), then :meth:`step` at its twist, tracking its
        joint path — ``step(state, ẋ, qdot_prev=, dt=, qdot_ref=, qdot_correction=, scale_max=)`` of that
        sample, bit for bit.

        Args:
            state: a fresh :class:`~pnskit.state.ArmState` of this solver's arm and frame (no kinematics yet).
            path: :meth:`JointPath.tick_arguments <pnskit.control.reference.JointPath.tick_arguments>`.
            sample: the path's sample buffer (:func:`pnskit.kernel.joint_path.sample_layout`), written.
            qdot_prev: the previous command [rad/s]; ``dt`` [s]; ``scale_max`` ∈ [0, 1]: as :meth:`step`'s.

        Returns the step's result, or ``None`` with nothing computed where the one-call tick does not serve
        (other terms, a solver whose :meth:`step` is not this class's, inputs the step would convert): the
        caller samples the path and calls :meth:`step`. Where the sample is outside the one-call step's
        range (a twist the step scales, entries not finite) it is stepped by :meth:`step` itself.
        """
        if type(self).step is not PNS.step or type(self)._fused_step is not PNS._fused_step:
            return None
        made = self._fused_pack()
        if made is None:
            return None
        if not (state.arm is self.arm and state.frame_id == self._fid and state.dt is None
                and not state.has_jacobian):
            return None
        qs = self._qshape
        qq = _f64(state.q, qs)
        prev = _f64(qdot_prev, qs)
        if qq is None or prev is None or sample.shape != (18 + 2 * self._m,):
            return None
        if not (type(dt) is float and 0.0 < dt < math.inf and type(scale_max) is float and 0.0 <= scale_max <= 1.0):
            return None
        pack, box_args, core_args = made
        J, position, rotation = np.empty(self._jshape), np.empty(3), np.empty((3, 3))
        terms, query, families = pack.arguments(dt, self.arm.velocity_limit)
        work = pack.work()
        (sc, consistent, radius, k, n_force, n_on, r, na, nr, ny, status, unsound, iterations, relaxation, slack,
         task_scale, path_error) = joint_path_tick_into(path, qq, J, position, rotation, sample, TWIST_CAP,
                                                        (self._track_weight, self._track_w), self._chain_arg, prev,
                                                        dt, scale_max, core_args, box_args, query, families, terms,
                                                        self.step_qp._constants_fields, work)
        state.set_kinematics(J, position, rotation)
        m = self._m
        x = sample[0:6]
        if status <= STATUS_NOT_CLEAN:  # scaled, not finite or overflowed: as step() takes this sample
            return self.step(state, x, qdot_prev=qdot_prev, dt=dt, qdot_ref=sample[18:18 + m],
                             qdot_correction=sample[18 + m:18 + 2 * m], scale_max=scale_max)
        if status == STATUS_UNSOUND:
            raise InputError(pack.unsound(work, unsound))
        return self._fused_result(pack, work, state, J, x, dt, prev, sc, consistent, radius, k, n_force, n_on, na,
                                  nr, ny, status, iterations, relaxation, slack, task_scale, path_error)

    def _fused_result(self, pack: Any, work: tuple, state: ArmState, J: np.ndarray, x: np.ndarray, dt: float,
                      qdot_prev: np.ndarray | None, sc: float, consistent: bool, radius: float, k: int,
                      n_force: int, n_on: int, na: int, nr: int, ny: int, status: int, iterations: int,
                      relaxation: int, slack: float, task_scale: float, path_error: float) -> _FusedResult:
        """The one-call step's result and state from the kernel's outputs (:meth:`_fused_step`): the fields the
        control loop reads now, the rest (:class:`_FusedResult`, the state's memo and terms) when first read."""
        out = work[0]
        b0, b1, b2 = pack.box_at
        state.dt = dt
        state.qdot_prev = qdot_prev
        state.box = (out[b0:b1], out[b1:b2])
        if k >= 0:
            pack.distance.evaluations += 1
        state.defer(pack.finish, radius, work, k, n_force, n_on)
        j0, j1, jshape, s0, s1, v0, v1, vshape = self._fused_layout[:8]
        sv = out[s0:s1]
        v = out[v0:v1].reshape(vshape)
        if J is _NO_J:
            J = out[j0:j1].reshape(jshape)
            state.set_step_buffer(J, sv, v, out, self._fused_layout[17])
        else:
            state.set_step_buffer(J, sv, v, out, self._fused_layout[20])
        active = pack.row_labels(work, na) if na else _NO_LABELS
        relaxed = pack.row_labels(work, nr, na) if nr else _NO_LABELS
        yielded = pack.row_labels(work, ny, na + nr) if ny else _NO_LABELS
        res = _new_result(_FusedResult)
        c0, c1 = pack.qdot_at
        res.qdot = out[c0:c1]
        res.xdot = x
        res.sigma_crit = sc
        res.task_scale = task_scale
        res.active_constraints = active
        res.dropped_constraints = relaxed + yielded if relaxed or yielded else _NO_LABELS
        res.jacobian = J
        res.singular_values = sv
        res.algorithm = self._control_algorithm
        res.state = state
        res._fused = (self, out, pack.tightened_at, v, not consistent, status, iterations, relaxation, slack,
                      path_error, active, relaxed, yielded, x)
        return res

    def build_problem(
        self,
        q: Any,
        xdot: Any,
        z_r: Any = None,
        constraints: Iterable[Any] = (),
        *,
        qdot_prev: Any = None,
        dt: float | None = None,
        qdot_ref: Any = None,
        qdot_correction: Any = None,
        scale_max: float = 1.0,
    ) -> Problem:
        """Stages 1–4 of a step (arguments as for :meth:`step`): validated inputs, the state,
        the handled SVD (eqs. 12–13), ``q̇_p`` and ``N``, and the unconstrained optimum of
        criterion (6); plus the envelope box. Inputs with entries beyond 1e100 are scaled
        down (``Problem.scale``) so that eq. (13)'s ``Σ_mod⁻¹`` cannot overflow."""
        state = self._state_of(q)
        huge = False
        if not is_clean_vector(xdot, _XSHAPE, _MODERATE):
            xdot = as_vector(xdot, self.n_task, "xdot")
            huge = not fast_norm(xdot) < _MODERATE
        zr = z_r
        if zr is not None and not is_clean_vector(zr, self._qshape, _MODERATE):
            zr = as_vector(zr, self._m, "z_r")
            huge = huge or not fast_norm(zr) < _MODERATE
        if type(scale_max) is not float or not 0.0 <= scale_max <= 1.0:
            scale_max = as_real(scale_max, "scale_max", 0.0, 1.0)
        box = self._box(state, qdot_prev, dt)  # first: it records dt and q̇_prev, which the terms read
        algorithm = resolve_algorithm(self.algorithm, box is not None)
        if algorithm is StepAlgorithm.CONTROL and box is None:
            box = self._no_box
        if self.preferences:
            zb = self._preference(state)
            zr = zb if zr is None else zr + zb
        tracking = None if qdot_ref is None else self._tracking(qdot_ref, qdot_correction)
        cons: tuple[Constraint, ...] = tuple(self.constraints)
        if constraints:
            cons = cons + tuple(as_constraint(c) for c in constraints)
        command = xdot
        f = (_twist_factor(xdot, None if tracking is None else tracking.velocity)
             if algorithm is StepAlgorithm.CONTROL else 1.0)
        if f != 1.0:  # a control step's huge twist: the same direction, slower (module doc)
            xdot = xdot * f
            scale_max = min(1.0, scale_max / f)
            huge = huge and not fast_norm(xdot) < _MODERATE
            if tracking is not None:
                tracking = Tracking(tracking.weight, tracking.velocity * f, tracking.correction)
        pr = self._problem(state, xdot, zr, cons, box, self._scale_of(xdot, zr) if huge else 1.0, tracking)
        pr.scale_max = float(scale_max)
        pr.algorithm = algorithm
        if f != 1.0:
            pr.command = command
            pr.twist_factor = f
        return pr

    def solve(self, problem: Problem) -> StepResult:
        """Stages 5–7: row selection (eq. 7) → QP or closed form → envelope; the scaled
        results are multiplied back (``Problem.scale``)."""
        res = self._solve(problem)
        f = problem.twist_factor
        if f != 1.0:  # the scale of the twist as given (module doc)
            res.task_scale = res.task_scale * f
            res.xdot = problem.command
            if isinstance(res, _ControlResult):
                sol, solved, repaired, found = res._solution
                res._solution = (replace(sol, task_scale=res.task_scale), solved, repaired, found)
        c = problem.scale
        if c == 1.0:
            return res
        with np.errstate(over="ignore", invalid="ignore"):
            res.qdot = res.qdot * c
            res.qdot_particular = res.qdot_particular * c
            res.qdot_unconstrained = res.qdot_unconstrained * c
            res.t = res.t * c
        res.xdot = problem.command
        saturated = not np.isfinite(res.qdot).all()
        if saturated:
            res.qdot = np.nan_to_num(res.qdot, nan=0.0, posinf=_FMAX, neginf=-_FMAX)
        box = problem.box
        bounds = res.diagnostics.bounds
        if box is not None:
            res.qdot = box.clip(res.qdot)  # the product by c must not round out of the box
            bounds = (box.lower, box.upper)
        res.diagnostics = replace(res.diagnostics, scaled=True, saturated=saturated, bounds=bounds)
        return res

    # ------------------------------------------------------------- stages 1–4
    def _state_of(self, q: Any) -> ArmState:
        if isinstance(q, ArmState):
            if q.arm is not self.arm or q.frame_id != self._fid:
                raise InputError("the ArmState belongs to another arm or task frame than this solver")
            return q
        return ArmState(self.arm, self._check_q(q), self._fid)

    def _tracking(self, qdot_ref: Any, qdot_correction: Any) -> Tracking:
        """The tracking term of :meth:`step` (``qdot_ref``, ``qdot_correction``), validated."""
        names = self.arm.joint_names
        r = qdot_ref if is_clean_vector(qdot_ref, self._qshape) else as_vector(qdot_ref, self._m, "qdot_ref", names)
        c = np.zeros(self._m) if qdot_correction is None else qdot_correction
        if not is_clean_vector(c, self._qshape):
            c = as_vector(c, self._m, "qdot_correction", names)
        return Tracking(self._track_weight, r, c)

    def _preference(self, state: ArmState) -> np.ndarray:
        """``B Σ_j v_j(q)`` of the objectives (criterion 6)."""
        v = None
        for pref in self.preferences:
            pv = pref.velocity(state)
            if not is_clean_vector(pv, self._qshape):
                pv = as_vector(pv, self._m, f"preference {pref.name!r} output")
            v = pv if v is None else v + pv
        assert v is not None
        return v if self._unit else self.weights * v

    @staticmethod
    def _scale_of(xdot: np.ndarray, zr: np.ndarray | None) -> float:
        c = float(np.max(np.abs(xdot)))
        if zr is not None:
            c = max(c, float(np.max(np.abs(zr))))
        return max(c, 1.0)

    def _rescaled(self, problem: Problem) -> Problem:
        """The same problem on ``(ẋ, z_r)/c`` (module doc: exact for homogeneous rows)."""
        pr = self._problem(problem.state, problem.command, problem.z_r, problem.constraints,
                           problem.box, self._scale_of(problem.command, problem.z_r), problem.tracking)
        pr.scale_max = problem.scale_max
        pr.algorithm = problem.algorithm
        return pr

    def _problem(self, state: ArmState, xdot: np.ndarray, zr: np.ndarray | None,
                 cons: tuple[Constraint, ...], box: EnvelopeBox | None, scale: float,
                 tracking: Tracking | None = None) -> Problem:
        """Stages 2–4 in one compiled call (:mod:`pnskit.kernel`): the SVD of J with eqs.
        (12)–(13), ``q̇_p = V_p Σ_mod⁻¹ Uᵀ ẋ``, ``N = V[:, p:]`` and the unconstrained
        optimum of criterion (6) — and J itself (with the frame's placement) when the arm's
        chain is compiled and the state has no J yet."""
        command = xdot
        if scale != 1.0:
            xdot = xdot / scale
            zr = None if zr is None else zr / scale
        out = np.empty(self._size)
        zr_arg = self._no_zr if zr is None else zr
        w, unit = self.weights, self._unit
        if tracking is not None:  # the closed form at s = 1: B'² = B² + W, B'z' = B z_r + W (q̇_ref + c)
            if scale != 1.0:
                tracking = Tracking(tracking.weight, tracking.velocity / scale, tracking.correction / scale)
            # √(B² + W): the weight is the solver's constant (:meth:`_tracking`), so is this
            w = self._track_w if tracking.weight == self._track_weight else np.sqrt(self._w2 + tracking.weight)
            bz = tracking.weight * (tracking.velocity + tracking.correction)
            # B z_r + W(q̇_ref + c): with B = I the product is z_r itself, bit for bit
            zr_arg = (bz if zr is None else (zr if self._unit else self.weights * zr) + bz) / w
            unit = False
        if self._chain is not None and not state.has_jacobian:
            sc = chain_step_into(state.q, self._chain, xdot, self.epsilon, SIGMA_FLOOR, zr_arg, w, unit, out)
            lay = self._slices
            state.set_kinematics(out[lay["J"]].reshape(self._jshape), out[lay["pos"]],
                                 out[lay["rot"]].reshape(3, 3))
        else:
            sc = pns_buffer_into(state.jacobian, xdot, self.epsilon, SIGMA_FLOOR, zr_arg, w, unit, out)
        pr = self._from_buffer(out, sc, state, command, xdot, zr, cons, box, scale, unit)
        pr.tracking = tracking
        return pr

    def _from_buffer(self, out: np.ndarray, sc: float, state: ArmState, command: np.ndarray,
                     xdot: np.ndarray, zr: np.ndarray | None, cons: tuple[Constraint, ...],
                     box: EnvelopeBox | None, scale: float, unit: bool) -> Problem:
        """Named views of the kernel's buffer: the results of stages 2–4."""
        lay = self._slices
        p = self.p
        s = out[lay["s"]]
        v = out[lay["V"]].reshape(self._vshape)
        u = out[lay["U"]].reshape(self.n_task, self.n_task)
        ut = u[:, :p].T
        if s.item(p - 1) >= 2.0 * sc:
            smod, mask = s, self._no_mod
        else:
            smod, mask = out[lay["smod"]], out[lay["mask"]] > 0.5
        state.set_singular_values(s, u, v)
        h = HandledStage(ut, v, s, smod, mask, sc)
        N = v[:, p:]
        H: np.ndarray | None
        if unit:
            H = None
            g = None if zr is None else out[lay["g"]]
        else:
            H, g = out[lay["H"]].reshape(self.k, self.k), out[lay["g"]]
        # every field stored directly, as in _result (the keyword __init__ costs several times more)
        pr = _new_result(Problem)
        pr.state = state
        pr.command = command
        pr.xdot = xdot
        pr.z_r = zr
        pr.constraints = cons
        pr.box = box
        pr.handled = h
        pr.ux = out[lay["ux"]]
        pr.qdot_particular = out[lay["qdot_p"]]
        pr.null_space_basis = N
        pr.hessian = H
        pr.gradient = g
        pr.t = out[lay["t"]]
        pr.qdot_unconstrained = out[lay["qdot_unc"]]
        pr.scale = scale
        pr.tracking = None
        pr.scale_max = 1.0
        pr.algorithm = StepAlgorithm.PAPER
        pr.twist_factor = 1.0
        return pr

    def _check_q(self, q: Any) -> np.ndarray:
        if is_clean_vector(q, self._qshape):
            return q
        return as_configuration(q, self._m, self.arm.joint_names)

    def _box(self, state: ArmState, qdot_prev: Any, dt: float | None) -> EnvelopeBox | None:
        """The envelope box of this step (``None`` without an envelope); records ``dt`` and the
        previous command on the state, the one place every term of the step reads them."""
        q = state.q
        if dt is None:
            needs = self._explicit & {"acceleration_limits", "position_limits"}
            if needs:
                raise InputError(f"{' and '.join(sorted(needs))} need the control period: "
                                 "pass dt (and qdot_prev) to step")
            if qdot_prev is not None:
                raise InputError("qdot_prev is given without dt: the acceleration limit needs the period dt")
            return None if self._query_envelope is None else self._query_envelope.box(q)
        if type(dt) is not float:  # a bool is no period (True ran 1 s); numpy's floats are periods
            dt = as_real(dt, "dt (the control period [s])", 0.0, low_open=True)
        if not (math.isfinite(dt) and dt > 0):
            raise InputError(f"dt must be a positive, finite number of seconds, got {dt!r}")
        if qdot_prev is not None:
            if not is_clean_vector(qdot_prev, self._qshape):
                qdot_prev = as_vector(qdot_prev, self._m, "qdot_prev", self.arm.joint_names)
        state.dt = float(dt)
        state.qdot_prev = qdot_prev
        if self.envelope.empty:
            return None
        box = self.envelope.box(q, qdot_prev, float(dt))
        state.box = (box.lower, box.upper)
        return box

    # ------------------------------------------------------------- stages 5–7
    def _solve(self, pr: Problem) -> StepResult:
        if pr.algorithm is StepAlgorithm.PAPER:
            return self._paper_step(pr, self._evaluate(pr.constraints, pr.state, pr.qdot_unconstrained, True))
        return self._control_step(pr, self._evaluate(pr.constraints, pr.state, pr.qdot_unconstrained))

    def _evaluate(self, cons: Sequence[Constraint], state: ArmState, qdot: np.ndarray,
                  check_trusted: bool = False) -> list[Rows]:
        """Every constraint's rows at ``(state, q̇)``, validated (empty ones left out). The trusted
        constraints' rows are checked for soundness here only with ``check_trusted`` (the paper's
        step); the control step checks them stacked, in its compiled pass."""
        out: list[Rows] = []
        for c in cons:
            parts = rows_of(c.evaluate(state, qdot), self._m, c)
            if check_trusted and c.trusted:
                for r in parts:
                    check_stacked(r.A, r.lower, r.upper, r.labels)
            out.extend(parts)
        return out

    def _result(self, pr: Problem, qdot: np.ndarray, t: np.ndarray, d: StepDiagnostics, task_scale: float,
                active: tuple[str, ...], dropped: tuple[str, ...]) -> StepResult:
        """The step's result, every field stored directly (StepResult's keyword __init__ costs several
        times more); ``d`` :data:`_LAZY`: a :class:`_ControlResult`, its diagnostics and status made
        when first read (the caller stores their source)."""
        h = pr.handled
        r = _new_result(StepResult if d is not _LAZY else _ControlResult)
        r.qdot = qdot
        r.qdot_particular = pr.qdot_particular
        r.qdot_unconstrained = pr.qdot_unconstrained
        r.null_space_basis = pr.null_space_basis
        r.t = t
        r.singular_values = h.sigma
        r.singular_values_modified = h.sigma_modified
        r.modified = h.modified
        r.sigma_crit = h.sigma_crit
        r.jacobian = pr.state.jacobian
        r.xdot = pr.xdot
        if d is not _LAZY:
            r.status = step_status(d, task_scale)
            r.diagnostics = d
        r.algorithm = pr.algorithm
        r.task_scale = task_scale
        r.active_constraints = active
        r.dropped_constraints = dropped
        r.state = pr.state
        return r

    # ------------------------------------------------------------- a control step
    def _control_step(self, pr: Problem, rows: list[Rows]) -> StepResult:
        """One step QP (:mod:`.step_qp`): the envelope box, the rows, the time-scaled task."""
        box = pr.box
        assert box is not None
        lo, hi = (box.lower, box.upper) if pr.scale == 1.0 else (box.lower / pr.scale, box.upper / pr.scale)
        h = pr.handled
        sol = self.step_qp.solve(pr.state.jacobian, pr.xdot, pr.qdot_unconstrained, pr.z_r, float(h.sigma[0]), lo, hi,
                                 rows, exact=h.modified is self._no_mod or not h.modified.any(), tracking=pr.tracking,
                                 scale_max=pr.scale_max, right_vectors=h.v)
        qdot = sol.qdot
        r = self._result(pr, qdot, pr.null_space_basis.T @ qdot, _LAZY, sol.task_scale, sol.active,
                         sol.relaxed + sol.yielded)
        r._solution = (sol, pr.xdot, not box.consistent, pr.state.diagnostics)  # type: ignore[attr-defined]
        return r

    # ------------------------------------------------------------- the paper's step
    def _paper_step(self, pr: Problem, rows: list[Rows]) -> StepResult:
        """Eq. (7) as published for the rows with an urgency; the other rows (inequalities beyond
        the paper) by the step QP without a box, if the paper's q̇ violates them."""
        paper = [r for r in rows if r.urgency is not None]
        ineq = [r for r in rows if r.urgency is None]
        qdot, t, sel, forced = self._equality_rows(pr, paper)
        kkt = sel.A_t is not None
        held_rows = None if sel.A is None or sel.b is None else (sel.A, sel.b)
        if not ineq or _rows_met(ineq, qdot):
            d = StepDiagnostics(solver="kkt" if kkt else "closed_form", kkt=kkt, hard_rows_forced=forced,
                                drop_reasons=sel.reasons, rows=held_rows, terms=pr.state.diagnostics)
            return self._result(pr, qdot, t, d, 1.0, sel.active, sel.dropped)
        held = [] if held_rows is None else [Rows.equal(sel.A, sel.b, sel.active, HARD)]
        sol = self.step_qp.solve(pr.state.jacobian, pr.xdot, qdot, pr.z_r, float(pr.handled.sigma[0]),
                                 *self._inf_box, ineq + held, exact=False, tracking=pr.tracking,
                                 scale_max=pr.scale_max)
        d = StepDiagnostics(solver=sol.backend, qp_outcome=sol.outcome, qp_iterations=sol.iterations, kkt=kkt,
                            hard_rows_forced=forced, relaxation=_RELAXATION[sol.relaxation], drop_reasons=sel.reasons,
                            path_error=sol.path_error, rows=held_rows, terms=pr.state.diagnostics)
        return self._result(pr, sol.qdot, pr.null_space_basis.T @ sol.qdot, d, sol.task_scale,
                            tuple(dict.fromkeys(sel.active + sol.active)), sel.dropped)

    def _equality_rows(self, pr: Problem, paper: list[Rows]
                       ) -> tuple[np.ndarray, np.ndarray, RowSelection, bool]:
        """Eq. (7): the paper's rows violated by q̇_unc held as equalities in the null space, chosen
        by urgency within the budget, the criterion solved in closed form (KKT); ``recheck``
        constraints re-tested on the constrained q̇; hard rows set exactly or by override.
        Returns ``(q̇, t, selection, forced)``, ``forced``: hard rows set over the budget by override."""
        qp_, N, t, qdot = pr.qdot_particular, pr.null_space_basis, pr.t, pr.qdot_unconstrained
        sel = _NO_ROWS
        cands = _candidates(paper, qdot, set())
        if cands is not None:
            sel = self._select(cands, N, qp_)
        if sel.A_t is not None:
            t = self._kkt(pr, sel)
            qdot = qp_ + t.dot(N.T)
            # Beyond the paper's single pass: the rows redistribute motion in the null space and
            # may push *another* joint into its zone, which (8) tested on q̇_unc could not see.
            recheck = [c for c in pr.constraints if c.recheck]
            for _ in range(self.k if recheck else 0):
                extra = _candidates(self._evaluate(recheck, pr.state, qdot), qdot, set(sel.active) | set(sel.dropped))
                if extra is None:
                    break
                assert cands is not None
                cands = cands.extend(extra)
                sel = self._select(cands, N, qp_)
                if sel.A_t is None:
                    break
                t = self._kkt(pr, sel)
                qdot = qp_ + t.dot(N.T)
        if sel.forced:
            # Hard rows that did not fit (more joints at their limits than redundant DOF): the
            # limit wins over the task; reported, never raised.
            qdot = qdot.copy()
            for i, bi in sel.forced:
                qdot[i] = bi
        if sel.exact:
            # Kept hard rows q̇_i = b hold to rounding; set them exactly so a joint at its limit
            # does not creep out.
            qdot = qdot.copy()
            for i, bi in sel.exact:
                qdot[i] = bi
        return qdot, t, sel, bool(sel.forced)

    def _kkt(self, pr: Problem, sel: RowSelection) -> np.ndarray:
        """``argmin ½tᵀHt + gᵀt`` s.t. ``A_t t = b_t`` (independent rows, at most k): the KKT system."""
        assert sel.A_t is not None and sel.b_t is not None
        H = self._eye_k if pr.hessian is None else pr.hessian
        g = pr.null_space_basis.T.dot(pr.qdot_particular) if pr.gradient is None else pr.gradient
        k, r = self.k, len(sel.b_t)
        K = np.zeros((k + r, k + r))
        K[:k, :k] = H
        K[:k, k:] = sel.A_t.T
        K[k:, :k] = sel.A_t
        sol = np.linalg.solve(K, np.concatenate([-g, sel.b_t]))
        return sol[:k]

    def _select(self, c: _Candidates, N: np.ndarray, qp_: np.ndarray) -> RowSelection:
        """Eq. (7): pick rows by urgency that add rank to ``A N``, within the budget; map them to t."""
        A, b, urg, labels, hard = c.A, c.b, c.urgency, c.labels, c.hard
        AN = A.dot(N)
        nrows = len(b)
        order = (0,) if nrows == 1 else np.argsort(-urg, kind="stable").tolist()
        AN_rows = AN.tolist()
        A_rows = A.tolist()
        kept: list[int] = []
        basis: list[list[float]] = []
        dropped: list[str] = []
        reasons: list[DropReason] = []
        tol = self.rank_tol
        # Gram–Schmidt on the (k-vector) rows of A N, in plain Python: k = m − p is tiny.
        for j in order:
            scale = math.hypot(*A_rows[j])
            r = AN_rows[j]
            if math.hypot(*r) <= tol * scale:
                dropped.append(labels[j])
                reasons.append(DropReason.NO_NULL_SPACE_EFFECT)
                continue
            if len(kept) >= self.max_rows:
                dropped.append(labels[j])
                reasons.append(DropReason.BUDGET)
                continue
            for e in basis:
                cj = math.fsum(ri * ei for ri, ei in zip(r, e, strict=True))
                r = [ri - cj * ei for ri, ei in zip(r, e, strict=True)]
            nr = math.hypot(*r)
            if nr <= tol * scale:
                dropped.append(labels[j])
                reasons.append(DropReason.DEPENDENT)
            else:
                kept.append(int(j))
                basis.append([ri / nr for ri in r])
        forced: tuple[tuple[int, float], ...] = ()
        if dropped and any(hard):
            forced = _forced_rows(A_rows, b, hard, labels, set(dropped))
        if not kept:
            return RowSelection(None, None, _NO_LABELS, tuple(dropped), tuple(reasons), forced)
        exact = _forced_rows(A_rows, b, hard, labels, {labels[j] for j in kept}) if any(hard) else ()
        return RowSelection(AN[kept], b[kept] - A[kept].dot(qp_), tuple(labels[i] for i in kept),
                            tuple(dropped), tuple(reasons), forced, A[kept], b[kept], exact)


def _bare_layout(layout: dict[str, tuple[int, tuple[int, ...]]], m: int, n: int) -> tuple | None:
    """The buffer offsets :meth:`PNS._bare_step` slices (:func:`_layout_offsets`)."""
    return _layout_offsets(layout, m, n)


def _layout_offsets(layout: dict[str, tuple[int, tuple[int, ...]]], m: int, n: int) -> tuple:
    """The buffer offsets :meth:`PNS._bare_step` and :meth:`PNS._fused_step` slice (from
    :func:`~pnskit.kernel.step_layout`)."""
    def span(name: str) -> tuple[int, int]:
        o, shape = layout[name]
        return o, o + int(np.prod(shape))
    p = min(n, m)
    return (*span("J"), (n, m), *span("s"), *span("V"), (m, m), *span("smod"), *span("mask"), *span("qdot_p"),
            *span("t"), p, (*span("pos"), *span("rot"), *span("U")), *span("qdot_unc"))


#: The selection of a step without equality rows.
_NO_ROWS = RowSelection()


@dataclass(slots=True, frozen=True)
class _Candidates:
    """The paper's equality rows of one step (eq. 7): ``A q̇ = b`` with urgency and hardness."""

    A: np.ndarray
    b: np.ndarray
    urgency: np.ndarray
    labels: tuple[str, ...]
    hard: tuple[bool, ...]

    def extend(self, other: _Candidates) -> _Candidates:
        return _Candidates(np.vstack([self.A, other.A]), np.concatenate([self.b, other.b]),
                           np.concatenate([self.urgency, other.urgency]), self.labels + other.labels,
                           self.hard + other.hard)


def _candidates(rows: Sequence[Rows], qdot: np.ndarray, seen: set) -> _Candidates | None:
    """The rows (with an urgency) that ``q̇`` violates, or that are equalities, held at the violated
    bound (:meth:`Rows.targets`); labels in ``seen`` are left out."""
    A, b, urg, labels, hard = [], [], [], [], []
    for r in rows:
        if r.urgency is None:
            continue
        target = r.targets(qdot)
        value = r.A @ qdot
        for j, lab in enumerate(r.labels):
            if lab in seen or (target[j] == value[j] and r.lower[j] != r.upper[j]):
                continue
            A.append(r.A[j])
            b.append(target[j])
            urg.append(r.urgency[j])
            labels.append(lab)
            hard.append(r.hard)
    if not A:
        return None
    return _Candidates(np.array(A), np.array(b), np.array(urg), tuple(labels), tuple(hard))


def _rows_met(rows: Sequence[Rows], qdot: np.ndarray) -> bool:
    """Whether ``q̇`` meets every row (to rounding)."""
    tol = 1e-12 * (1.0 + float(np.abs(qdot).max()))
    for r in rows:
        v = r.A @ qdot
        if np.any(v < r.lower - tol) or np.any(v > r.upper + tol):
            return False
    return True


def _envelope_stage(sol: StepSolution, xdot: np.ndarray) -> EnvelopeStage:
    """The stage of a control step that met the envelope (``StepDiagnostics.envelope``)."""
    if sol.outcome is QPOutcome.NOT_RUN:
        return EnvelopeStage.INSIDE
    if sol.relaxation >= 2 and sol.path_error > PATH_TOLERANCE * float(np.linalg.norm(xdot)) + 1e-9:
        return EnvelopeStage.LEAST_SQUARES
    return EnvelopeStage.SCALED if sol.task_scale < 1.0 - SCALE_EPS else EnvelopeStage.NULL_SPACE


def _compiled_chain(arm: Arm, frame_id: int) -> np.ndarray | None:
    """The flat chain array of :class:`~pnskit.kernel.ChainKernel` for this arm and frame, or
    ``None`` when the model is not a serial chain of 1-DOF joints (Pinocchio computes J then)."""
    try:
        return ChainKernel.from_model(arm.model, frame_id).chain
    except ModelError:
        return None


def _forced_rows(A_rows, b, hard, labels, chosen: set) -> tuple[tuple[int, float], ...]:
    """(joint index, velocity) of the hard rows among ``chosen`` of the form ``q̇_i = b``."""
    out = []
    for j, lab in enumerate(labels):
        if hard[j] and lab in chosen:
            nz = [i for i, a in enumerate(A_rows[j]) if a != 0.0]
            if len(nz) == 1:
                out.append((nz[0], float(b[j]) / A_rows[j][nz[0]]))
    return tuple(out)
