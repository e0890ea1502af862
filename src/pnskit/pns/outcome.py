"""How a PNS step is computed and how it ended: the named algorithms, the status, the diagnostics.

A step runs one of two named algorithms (:class:`StepAlgorithm`), chosen once per step by
:func:`resolve_algorithm`:

* :attr:`StepAlgorithm.PAPER` — the paper's step: eqs. (12)–(13) and the closed form of
  criterion (6), the violated rows with an urgency held as equalities in the null space (eq. 7,
  a KKT solve), no envelope. :meth:`PNS.paper <pnskit.pns.PNS.paper>` is this method as published.
* :attr:`StepAlgorithm.CONTROL` — the control step: the envelope box and the step QP
  (:mod:`.step_qp`: envelope > hard > safety > time-scaled task > criterion 6).

How it ended is one :class:`StepStatus` (the most severe thing that happened, worst first:
solver limit, hard rows relaxed, safety rows relaxed, path left, rows dropped, time-scaled,
constrained, closed form), derived from the :class:`StepDiagnostics` by :func:`step_status`. The
diagnostics keep the detail (QP backend and iterations, the relaxation level, the envelope
stage, the dropped rows' reasons, the huge-input flags, the path error, the box).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from enum import Enum, IntEnum
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["StepAlgorithm", "StepStatus", "Relaxation", "EnvelopeStage", "DropReason", "QPOutcome",
           "StepDiagnostics", "resolve_algorithm", "step_status", "SCALE_EPS"]

#: A task scale below ``1 − SCALE_EPS`` counts as time-scaled (E slower than commanded).
SCALE_EPS = 1e-9


class StepAlgorithm(Enum):
    """The two step algorithms of :class:`~pnskit.pns.PNS` (module doc)."""

    #: Eqs. (7), (12)–(13) and criterion (6) in closed form; no envelope (the published method).
    PAPER = "paper"
    #: The envelope box and the step QP (:mod:`.step_qp`), beyond the paper.
    CONTROL = "control"


def resolve_algorithm(pinned: StepAlgorithm | None, has_envelope: bool) -> StepAlgorithm:
    """The algorithm of one step: the one pinned by ``PNS(algorithm=…)``, else
    :attr:`~StepAlgorithm.CONTROL` when an envelope box applies to the step (``dt`` given with the
    envelope on, or an explicit velocity limit), else :attr:`~StepAlgorithm.PAPER`."""
    if pinned is not None:
        return pinned
    return StepAlgorithm.CONTROL if has_envelope else StepAlgorithm.PAPER


def as_algorithm(value: object) -> StepAlgorithm | None:
    """``PNS(algorithm=…)``: ``None`` (the rule of :func:`resolve_algorithm`), a
    :class:`StepAlgorithm` or its name (``"paper"``, ``"control"``); anything else is an
    :class:`~pnskit.errors.InputError`."""
    if value is None or isinstance(value, StepAlgorithm):
        return value
    try:
        return StepAlgorithm(value)
    except ValueError:
        names = ", ".join(repr(a.value) for a in StepAlgorithm)
        raise InputError(f"algorithm must be None or one of {names}, got {value!r}") from None


class StepStatus(Enum):
    """How a step ended: the most severe of what happened (worst last here)."""

    #: q̇ is the closed form ``q̇_unc = q̇_p + N t*`` of criterion (6): no row, no bound changed it.
    CLOSED_FORM = "closed_form"
    #: Rows (eq. 7's equalities) or the envelope box and rows (the step QP) bound; every row held,
    #: the full task (s = 1).
    CONSTRAINED = "constrained"
    #: Every row held and E on the commanded path, slower: the task scale s < 1.
    TIME_SCALED = "time_scaled"
    #: Rows below the task not held: the paper's step could not take them (over eq. 7's budget,
    #: dependent, no effect in the null space — a consistent dependent row may still be met), the
    #: control step relaxed its soft rows or clamped a single-joint row into what the levels above
    #: it leave (``yielded``), or a baseline ignored its rows. The task is still followed.
    ROWS_DROPPED = "rows_dropped"
    #: The task gave way: the step QP relaxed the task rows (E may leave the commanded path;
    #: ``diagnostics.path_error`` says by how much), or the paper's step enforced hard rows over its
    #: budget by override.
    LEFT_PATH = "left_path"
    #: The safety rows were relaxed too (the task already was); the hard rows and the box held.
    RELAXED_SAFETY = "relaxed_safety"
    #: Every row was relaxed, the hard rows too; only the envelope box held.
    RELAXED_HARD = "relaxed_hard"
    #: The step QP stopped short of its optimum: the iteration cap, a non-convex stage, or no
    #: solution declared at the last stage (every row relaxed; a library backend then returns the
    #: closed form clamped into the box). q̇ is in the box.
    SOLVER_LIMIT = "solver_limit"


class Relaxation(IntEnum):
    """How far the step QP relaxed its levels (:data:`~.step_qp.RELAXATIONS`; ordered)."""

    NONE = 0  #: every row held
    SOFT = 1  #: the soft rows relaxed
    TASK = 2  #: the task too (E may leave the path)
    SAFETY = 3  #: the safety rows too
    HARD = 4  #: every row, the hard rows too


class EnvelopeStage(Enum):
    """Which stage of a control step met the envelope."""

    NONE = ""  #: no envelope (the paper's step)
    INSIDE = "inside"  #: the closed form met it (no QP)
    NULL_SPACE = "null_space"  #: the QP kept the full task
    SCALED = "scaled"  #: time-scaled, on the path
    LEAST_SQUARES = "least_squares"  #: E left the path (the task in least squares)


class DropReason(str, Enum):
    """Why a row was not enforced (one per label of ``dropped_constraints``)."""

    BUDGET = "budget"  #: over eq. (7)'s budget k = m − p (the least urgent rows)
    DEPENDENT = "dependent"  #: adds no rank to ``A N`` beyond the rows kept
    NO_NULL_SPACE_EFFECT = "no_null_space_effect"  #: ``A N ≈ 0``: the null space cannot move it
    RELAXED = "relaxed"  #: the step QP relaxed it (the levels contradict each other in the box)
    YIELDED = "yielded"  #: a single-joint row clamped into what the levels above it leave
    UNSUPPORTED = "unsupported"  #: a baseline solver, which enforces no rows


class QPOutcome(Enum):
    """How the step QP's last solve ended (``NOT_RUN``: no QP was solved in the step)."""

    NOT_RUN = ""
    OPTIMAL = "optimal"
    #: the last stage (every row relaxed) declared infeasible; a library backend then returns the
    #: closed form clamped into the box
    INFEASIBLE = "infeasible"
    ITERATION_CAP = "iteration_cap"
    NOT_CONVEX = "not_convex"

    @property
    def suffix(self) -> str:
        """The tag the step QP's status string carries (``""`` at the optimum)."""
        return "" if self in (QPOutcome.NOT_RUN, QPOutcome.OPTIMAL) else ":" + self.value


#: The reasons a row is not met although the task is followed (:attr:`StepStatus.ROWS_DROPPED`).
_DROPPED = frozenset(DropReason) - {DropReason.RELAXED}


@dataclass(frozen=True, slots=True)
class StepDiagnostics:
    """The detail of how a step was computed (what :class:`StepStatus` summarises).

    Attributes:
        solver: what produced q̇ by name: ``"closed_form"``, ``"kkt"`` (the paper's equality rows,
            eq. 7), the step QP's backend (``"active_set"``, ``"daqp"``, …) or a baseline's name.
        qp_outcome: how the step QP's solve ended (``QPOutcome.NOT_RUN``: none ran).
        qp_iterations: the step QP's iterations.
        kkt: the paper's step held rows as equalities (eq. 7, the KKT system).
        hard_rows_forced: the paper's step set hard rows over its budget by override (the task gave way).
        relaxation: how far the step QP relaxed its levels.
        envelope: the stage that met the envelope (:attr:`EnvelopeStage.NONE` without one).
        box_repaired: the state was outside the envelope already (the box was repaired).
        drop_reasons: one reason per label of ``StepResult.dropped_constraints``.
        path_error: ``‖(I − x̂x̂ᵀ) J q̇‖`` where the step QP ran: E's twist off the commanded
            direction [m/s, rad/s mixed].
        rows: ``(A, b)`` of the paper's equality rows enforced, or ``None``.
        bounds: ``(lo, hi)`` of the box the command lies in (the envelope tightened by the
            single-joint rows), or ``None``.
        scaled, saturated: the huge-input path was taken / the result was saturated at ±float max.
        terms: per-step findings of the terms (``{name: value}``, e.g. the manifolds q lies on).
    """

    solver: str = "closed_form"
    qp_outcome: QPOutcome = QPOutcome.NOT_RUN
    qp_iterations: int = 0
    kkt: bool = False
    hard_rows_forced: bool = False
    relaxation: Relaxation = Relaxation.NONE
    envelope: EnvelopeStage = EnvelopeStage.NONE
    box_repaired: bool = False
    drop_reasons: tuple[DropReason, ...] = ()
    path_error: float = 0.0
    rows: tuple[np.ndarray, np.ndarray] | None = None
    bounds: tuple[np.ndarray, np.ndarray] | None = None
    scaled: bool = False
    saturated: bool = False
    terms: dict[str, Any] = field(default_factory=dict)

    @property
    def infeasible(self) -> bool:
        """The rows or the task had to give way (the task or levels above it relaxed, or hard rows
        set over the paper's budget)."""
        return self.hard_rows_forced or self.relaxation >= Relaxation.TASK

    def __getitem__(self, key: str) -> Any:
        """Deprecated alias of ``terms[key]`` (``StepResult.diagnostics`` was the terms' dict)."""
        return self.terms[key]

    def get(self, key: str, default: Any = None) -> Any:
        """Deprecated alias of ``terms.get(key, default)``."""
        return self.terms.get(key, default)


class _Factory:
    """The default of ``StepDiagnostics(terms=…)``: a new dict (the dataclass's ``default_factory``)."""

    def __repr__(self) -> str:
        return "<factory>"


_FACTORY: Any = _Factory()
(_s_solver, _s_qp_outcome, _s_qp_iterations, _s_kkt, _s_hard_rows_forced, _s_relaxation, _s_envelope, _s_box_repaired,
 _s_drop_reasons, _s_path_error, _s_rows, _s_bounds, _s_scaled, _s_saturated, _s_terms) = (
    StepDiagnostics.__dict__[f.name].__set__ for f in fields(StepDiagnostics))


def _diagnostics_init(self: StepDiagnostics, solver: str = "closed_form", qp_outcome: QPOutcome = QPOutcome.NOT_RUN,
                      qp_iterations: int = 0, kkt: bool = False, hard_rows_forced: bool = False,
                      relaxation: Relaxation = Relaxation.NONE, envelope: EnvelopeStage = EnvelopeStage.NONE,
                      box_repaired: bool = False, drop_reasons: tuple[DropReason, ...] = (), path_error: float = 0.0,
                      rows: tuple[np.ndarray, np.ndarray] | None = None,
                      bounds: tuple[np.ndarray, np.ndarray] | None = None, scaled: bool = False,
                      saturated: bool = False, terms: dict[str, Any] = _FACTORY) -> None:
    """The dataclass's ``__init__`` (same fields, order and defaults), storing through the slots'
    descriptors: about half the cost of the generated frozen one, which every step pays once."""
    _s_solver(self, solver)
    _s_qp_outcome(self, qp_outcome)
    _s_qp_iterations(self, qp_iterations)
    _s_kkt(self, kkt)
    _s_hard_rows_forced(self, hard_rows_forced)
    _s_relaxation(self, relaxation)
    _s_envelope(self, envelope)
    _s_box_repaired(self, box_repaired)
    _s_drop_reasons(self, drop_reasons)
    _s_path_error(self, path_error)
    _s_rows(self, rows)
    _s_bounds(self, bounds)
    _s_scaled(self, scaled)
    _s_saturated(self, saturated)
    _s_terms(self, {} if terms is _FACTORY else terms)


StepDiagnostics.__init__ = _diagnostics_init  # type: ignore[method-assign]


def step_status(d: StepDiagnostics, task_scale: float) -> StepStatus:
    """The :class:`StepStatus` of a step from its diagnostics and task scale s (the first that
    applies, worst first; identity tests: this runs every step)."""
    o = d.qp_outcome
    if o is not QPOutcome.NOT_RUN and o is not QPOutcome.OPTIMAL:
        return StepStatus.SOLVER_LIMIT
    r = d.relaxation
    if r is not Relaxation.NONE and r is not Relaxation.SOFT:
        return _BY_RELAXATION[r]
    if d.hard_rows_forced:
        return StepStatus.LEFT_PATH
    if r is Relaxation.SOFT or (d.drop_reasons and any(why in _DROPPED for why in d.drop_reasons)):
        return StepStatus.ROWS_DROPPED
    if task_scale < 1.0 - SCALE_EPS:
        return StepStatus.TIME_SCALED
    if d.kkt or o is QPOutcome.OPTIMAL:
        return StepStatus.CONSTRAINED
    return StepStatus.CLOSED_FORM


#: The status of a step whose QP relaxed the task or a level above it.
_BY_RELAXATION = {Relaxation.TASK: StepStatus.LEFT_PATH, Relaxation.SAFETY: StepStatus.RELAXED_SAFETY,
                  Relaxation.HARD: StepStatus.RELAXED_HARD}
