"""The constraint protocol: the rows a term adds on the joint velocity at one step.

One row model for every constraint of pnskit. A constraint looks at the step's state (q, J,
the control period ``dt``, the previous command) and at the *unconstrained* PNS solution
q̇_unc (condition 8 and condition 11 are both tested on it), and returns :class:`Rows`,

    lower ≤ A q̇ ≤ upper,        A: (k, m),   lower, upper: (k,)  (±inf: no bound),

at one priority level. The levels, highest first:

1. the **envelope** (speed, acceleration, position limits; :mod:`.envelope`) — not a row: the box;
2. ``"hard"`` rows (joint-limit deceleration, eq. 8) — relaxed only after the safety rows;
3. ``"safety"`` rows (singularity spheres and braking rows, eq. 11; the conditioning guard;
   collision avoidance) — relaxed (with slack) only when they contradict the box;
4. the task (the twist of E, time-scaled before it is left);
5. ``"soft"`` rows — held where the task leaves room, e.g. the *escape* from inside a safety zone
   (a start on the map): the null space leaves the map while the task waits, E is not pushed off
   the path; and then criterion (6).

In a control step (:mod:`.step_qp`) a row on a single joint is a *box tightening* (it costs
nothing in the QP); every other row is an inequality of the step's QP.

The paper's method (:meth:`~pnskit.pns.solver.PNS.paper`, or any step without an envelope)
keeps eq. (7) literally: rows that carry an ``urgency`` are the paper's *equality* rows — where
q̇_unc violates a bound, the row holds that bound as ``A_j q̇ = bound`` in the null space — taken
by decreasing urgency within the budget of ``m − n`` redundant DOF; rows without urgency stay
inequalities. Dropped *hard* rows of the form ``q̇_i = b`` are still enforced by overriding the
joint velocity: a physical limit outranks the task when both cannot hold.

:class:`ConstraintRows` is the earlier form of a row set (``A q̇ = b`` with ``sides`` and
``inequality`` flags); constraints may still return it and it is converted to :class:`Rows`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Union

import numpy as np

from ..errors import InputError, InputTypeError
from ..validation import fast_norm

if TYPE_CHECKING:
    from ..state import ArmState

__all__ = ["HARD", "SAFETY", "SOFT", "Rows", "RowsLike", "ConstraintRows", "Constraint", "ConstraintAdapter",
           "as_constraint", "check_rows", "check_stacked", "rows_of"]

#: Priority level of rows that hold before the safety rows (joint-limit deceleration).
HARD = "hard"
#: Priority level of the safety rows (singular map, conditioning, collisions).
SAFETY = "safety"
#: Priority level of rows below the task (held where the task leaves room: escapes from a zone).
SOFT = "soft"
_LEVELS = (HARD, SAFETY, SOFT)

_F64 = np.dtype(np.float64)
_INF = math.inf


@dataclass(slots=True)
class Rows:
    """Rows ``lower ≤ A q̇ ≤ upper`` of one constraint for one step (module doc).

    Attributes:
        A: (k, m) coefficients on q̇.
        lower, upper: (k,) bounds [rad/s or m/s per unit of A]; ``−inf``/``+inf`` for none,
            ``lower == upper`` for an equality.
        labels: (k,) names for reports, e.g. ``"limit:EL:upper"``.
        level: ``"hard"``, ``"safety"`` or ``"soft"`` (the priority of all k rows; module doc).
        urgency: (k,) for the paper's eq. (7) only (module doc): the rows are the paper's
            equality rows, taken by decreasing urgency within the redundancy budget; ``None``
            for rows that are inequalities in every mode.
    """

    A: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    labels: tuple[str, ...] = ()
    level: str = SAFETY
    urgency: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.lower.shape[0])

    @property
    def hard(self) -> bool:
        return self.level == HARD

    @classmethod
    def at_most(cls, A, b, labels: tuple[str, ...] = (), level: str = SAFETY, urgency=None) -> Rows:
        """``A q̇ ≤ b``."""
        b = np.asarray(b, dtype=float)
        return cls(np.asarray(A, dtype=float), np.full(b.shape, -_INF), b, tuple(labels), level,
                   None if urgency is None else np.asarray(urgency, dtype=float))

    @classmethod
    def at_least(cls, A, b, labels: tuple[str, ...] = (), level: str = SAFETY, urgency=None) -> Rows:
        """``A q̇ ≥ b``."""
        b = np.asarray(b, dtype=float)
        return cls(np.asarray(A, dtype=float), b, np.full(b.shape, _INF), tuple(labels), level,
                   None if urgency is None else np.asarray(urgency, dtype=float))

    @classmethod
    def equal(cls, A, b, labels: tuple[str, ...] = (), level: str = SAFETY, urgency=None) -> Rows:
        """``A q̇ = b``."""
        b = np.asarray(b, dtype=float)
        return cls(np.asarray(A, dtype=float), b, b.copy(), tuple(labels), level,
                   None if urgency is None else np.asarray(urgency, dtype=float))

    def targets(self, qdot: np.ndarray) -> np.ndarray:
        """The bound each row's ``A_j q̇`` is held at as an equality (eq. 7): the nearest point of
        ``[lower_j, upper_j]`` to ``A_j q̇`` (``A_j q̇`` itself when it is inside)."""
        return np.minimum(np.maximum(self.A @ qdot, self.lower), self.upper)


@dataclass
class ConstraintRows:
    """The earlier form of a row set, converted to :class:`Rows` by :func:`check_rows`.

    ``A q̇ = b`` with ``urgency`` (k,); ``sides[j] = +1`` makes row j ``A_j q̇ ≤ b_j`` in a control
    step (``−1``: ``≥``, ``0``/``None``: an equality); ``inequality=True`` makes every row
    ``A q̇ ≥ b`` in every mode (no urgency then); ``hard=True`` is level ``"hard"``.
    """

    A: np.ndarray
    b: np.ndarray
    urgency: np.ndarray
    labels: tuple[str, ...] = field(default_factory=tuple)
    hard: bool = False
    inequality: bool = False
    sides: np.ndarray | None = None

    def __len__(self) -> int:
        return int(np.asarray(self.b).shape[0])

    def to_rows(self) -> Rows:
        A = np.asarray(self.A, dtype=float)
        b = np.asarray(self.b, dtype=float)
        level = HARD if self.hard else SAFETY
        if self.inequality:
            return Rows(A, b, np.full(b.shape, _INF), tuple(self.labels), level, None)
        urgency = np.asarray(self.urgency, dtype=float)
        if self.sides is None:  # equalities
            return Rows(A, b, b, tuple(self.labels), level, urgency)
        side = np.asarray(self.sides, dtype=float)
        if side.shape != b.shape or not np.isin(side, (-1.0, 0.0, 1.0)).all():
            raise InputError(f"sides {self.sides!r}: expected ({b.shape[0]},) entries in {{-1, 0, 1}}")
        lower = np.where(side > 0, -_INF, b)
        upper = np.where(side < 0, _INF, b)
        return Rows(A, lower, upper, tuple(self.labels), level, urgency)


#: What a constraint returns for one step: rows, rows of several levels, the earlier form, or none.
RowsLike = Union["Rows", "ConstraintRows", Sequence["Rows"], None]


class Constraint:
    """Base class of everything that adds rows on q̇ at a step (a *limit* in Pink's terms).

    Declared properties (class attributes, read by the solver once):

    * ``name``: label prefix for reports.
    * ``hard``: the rows are level ``"hard"`` (joint limits) unless the rows say otherwise.
    * ``recheck``: in the paper's eq. (7), the solver evaluates the constraint again on the
      constrained q̇ and adds the rows that appear (joint limits: other rows can push a joint
      into its zone). A control step needs no recheck: its rows are inequalities.
    * ``trusted``: the rows are well formed by construction (float arrays of matching shapes, one
      label per row, the level set): the solver skips :func:`check_rows` for them and checks the
      step's stacked rows once for NaN and empty bounds instead. pnskit's own constraints are;
      user constraints are not (their rows are validated and errors name them).

    Subclasses implement :meth:`rows` — ``(q, q̇_unconstrained) -> Rows | None`` (or a sequence of
    :class:`Rows`, one per level), the user-facing query — and may override :meth:`evaluate`,
    which the solver calls with the step's :class:`~pnskit.state.ArmState` (J, its SVD, ``dt``,
    the previous command and the distance to the map computed once per step and shared).
    """

    name: str = "constraint"
    hard: bool = False
    recheck: bool = False
    trusted: bool = False

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray) -> RowsLike:
        """Rows to enforce at configuration ``q`` given the unconstrained solution, or ``None``."""
        raise NotImplementedError

    def evaluate(self, state: ArmState, qdot_unconstrained: np.ndarray) -> RowsLike:
        """Rows at the step's state (default: :meth:`rows` on ``state.q``)."""
        return self.rows(state.q, qdot_unconstrained)


class ConstraintAdapter(Constraint):
    """A duck-typed object with a ``rows(q, q̇_unc)`` method, as a :class:`Constraint`.

    Its ``name``/``hard``/``recheck`` are read once, here, with the base class's defaults.
    """

    def __init__(self, wrapped: object) -> None:
        rows = getattr(wrapped, "rows", None)
        if not callable(rows):
            raise InputTypeError(
                f"constraint {wrapped!r} has no rows(q, qdot_unconstrained) method; "
                "subclass pnskit.pns.Constraint"
            )
        self.wrapped = wrapped
        self._rows = rows
        self.name = str(getattr(wrapped, "name", type(wrapped).__name__))
        self.hard = bool(getattr(wrapped, "hard", False))
        self.recheck = bool(getattr(wrapped, "recheck", False))

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray) -> RowsLike:
        out: RowsLike = self._rows(q, qdot_unconstrained)
        return out

    def __repr__(self) -> str:
        return f"ConstraintAdapter({self.wrapped!r})"


def as_constraint(c: object) -> Constraint:
    """``c`` itself if it is a :class:`Constraint`, else wrapped in a :class:`ConstraintAdapter`."""
    return c if isinstance(c, Constraint) else ConstraintAdapter(c)


def _float_arrays(*arrays) -> tuple[np.ndarray, ...]:
    if all(type(a) is np.ndarray and a.dtype == _F64 for a in arrays):
        return arrays
    return tuple(np.asarray(a, dtype=float) for a in arrays)


def check_rows(rows: Rows | ConstraintRows, m: int, constraint: Constraint) -> Rows:
    """The rows of ``constraint`` validated (shapes, no NaN, ``lower ≤ upper``, level) as :class:`Rows`.

    One label per row (``name[i]`` if none were given); level ``"hard"`` when the constraint
    declares ``hard``. Raises :class:`~pnskit.errors.InputError` naming the constraint.
    """
    name = constraint.name
    rows = _as_rows(rows, name)
    A, lo, hi = _float_arrays(rows.A, rows.lower, rows.upper)
    urg = _checked_arrays(A, lo, hi, rows.urgency, m, name)
    level = HARD if (constraint.hard or rows.level == HARD) else rows.level
    if level not in _LEVELS:
        raise InputError(f"constraint {name!r} returned level {rows.level!r}; expected one of {_LEVELS}")
    labels = rows.labels
    if len(labels) != lo.shape[0]:
        if labels:
            raise InputError(f"constraint {name!r} returned {len(labels)} labels for {lo.shape[0]} rows")
        labels = tuple(f"{name}[{i}]" for i in range(lo.shape[0]))
    if A is rows.A and lo is rows.lower and hi is rows.upper and labels is rows.labels and level == rows.level \
            and urg is rows.urgency:
        return rows
    return Rows(A, lo, hi, tuple(labels), level, urg)


def _as_rows(rows: object, name: str) -> Rows:
    """What a constraint returned as :class:`Rows` (the earlier :class:`ConstraintRows` converted)."""
    if isinstance(rows, ConstraintRows):
        try:
            return rows.to_rows()
        except InputError as exc:
            raise InputError(f"constraint {name!r} returned {exc}") from None
    if not isinstance(rows, Rows):
        raise InputError(f"constraint {name!r} returned {type(rows).__name__}; expected pnskit.pns.Rows or None")
    return rows


def _checked_arrays(A: np.ndarray, lo: np.ndarray, hi: np.ndarray, urgency, m: int, name: str):
    """Shapes, finiteness and bounds of a constraint's rows; returns the urgency as floats (or None)."""
    k = lo.shape[0] if lo.ndim == 1 else -1
    if A.shape != (k, m) or hi.shape != (k,):
        raise InputError(f"constraint {name!r} returned rows with A {A.shape}, lower {lo.shape}, upper {hi.shape}; "
                         f"expected A (k, {m}), lower (k,), upper (k,)")
    urg = urgency
    if urg is not None:
        urg = np.asarray(urg, dtype=float)
        if urg.shape != (k,):
            raise InputError(f"constraint {name!r} returned urgency {urg.shape}; expected ({k},)")
    if not math.isfinite(fast_norm(A.ravel()) + (0.0 if urg is None else fast_norm(urg))):
        raise InputError(f"constraint {name!r} returned non-finite rows (A or urgency)")
    # one pass: False for NaN, lower > upper, lower = +inf or upper = −inf
    if not bool(np.all((lo <= hi) & (lo < _INF) & (hi > -_INF))):
        raise InputError(f"constraint {name!r} returned bounds that are NaN, empty (lower > upper) or infinite "
                         f"on the wrong side: lower {lo!r}, upper {hi!r}")
    return urg


def check_stacked(A: np.ndarray, lower: np.ndarray, upper: np.ndarray, labels: Sequence[str]) -> None:
    """One pass over a step's stacked rows (the trusted constraints' too): finite A, bounds not NaN,
    not empty, not infinite on the wrong side. Raises :class:`~pnskit.errors.InputError` naming
    the first bad row's label."""
    if math.isfinite(fast_norm(A.ravel())) and bool(np.all((lower <= upper) & (lower < _INF) & (upper > -_INF))):
        return
    bad = ~(np.isfinite(A).all(axis=1) & (lower <= upper) & (lower < _INF) & (upper > -_INF))
    k = int(np.argmax(bad))
    raise InputError(f"row {labels[k]!r} of this step is not sound (non-finite coefficients, or bounds that are "
                     f"NaN, empty or infinite on the wrong side): lower {lower[k]!r}, upper {upper[k]!r}")


def rows_of(result: RowsLike, m: int, constraint: Constraint) -> list[Rows]:
    """What ``constraint`` returned for a step, as a list of validated :class:`Rows` (empty ones
    left out): a single row set, a sequence of them (one per level), or ``None``."""
    if result is None:
        return []
    parts = result if isinstance(result, (list, tuple)) else (result,)
    if constraint.trusted:
        return [r for r in parts if len(r)]
    for r in parts:  # before len(): a constraint's own mistake is named, not a TypeError of len()
        if not isinstance(r, (Rows, ConstraintRows)):
            _as_rows(r, constraint.name)
    return [check_rows(r, m, constraint) for r in parts if len(r)]
