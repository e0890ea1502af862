"""The constraint protocol shared by the PNS solver and everything that adds rows.

A constraint looks at the current configuration and the *unconstrained*
joint velocity (condition 8 and condition 11 are both tested on it) and may
return equality rows on the joint velocity,

    A q̇ = b,    A: (k, nq), b: (k,),

which the PNS solver turns into rows on the null-space coordinates t of
eq. (7): with q̇ = q̇_p + N t, ``(A N) t = b − A q̇_p``.

Each row carries an ``urgency`` (larger = more urgent). Only ``m − n``
(the number of redundant DOF; 2 for the RTR⁶ arm with a 6-D task) rows fit;
the solver keeps the most urgent ones and reports the others as dropped.
Joint-limit rows and singularity safety-sphere rows share this budget.
Dropped *hard* rows (joint limits) are still enforced by overriding the joint
velocity: a physical limit outranks the task when both cannot hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..validation import fast_norm

if TYPE_CHECKING:
    from ..state import ArmState

__all__ = ["ConstraintRows", "Constraint", "ConstraintAdapter", "as_constraint", "check_rows"]


@dataclass
class ConstraintRows:
    """Equality rows ``A q̇ = b`` proposed by one constraint for one step.

    Attributes:
        A: (k, nq) coefficients on q̇.
        b: (k,) right-hand side [rad/s or m/s].
        urgency: (k,) ordering key when rows compete for the redundant DOF
            (e.g. depth into the safety zone, 0…1).
        labels: (k,) names for reports, e.g. ``"limit:EL:upper"``.
        hard: rows that must hold even when they do not fit the budget (joint
            limits). A hard row of the form ``q̇_i = b`` that is dropped is still
            enforced, by overriding ``q̇_i`` after the QP — at the cost of the
            task, which the step then reports (``infeasible``, ``task_error``).
        inequality: the rows are ``A q̇ ≥ b`` instead of equalities (e.g. the
            conditioning guard).
        sides: (k,) safe side of each equality row (see below), or ``None``. They cost no row
            budget: they are met in the envelope stage (:mod:`.priorities`), before the task,
            after the envelope.
    """

    A: np.ndarray
    b: np.ndarray
    urgency: np.ndarray
    labels: tuple[str, ...] = field(default_factory=tuple)
    hard: bool = False
    inequality: bool = False
    sides: np.ndarray | None = None

    #: ``sides[j]`` says which side of an equality row is the *safe* one, for the envelope
    #: stage (:mod:`.priorities`), where the row becomes a bound: ``+1`` — ``A_j q̇ ≤ b_j``
    #: suffices (a speed *toward* a limit or a singularity), ``−1`` — ``A_j q̇ ≥ b_j``,
    #: ``0`` (or ``sides=None``) — a true equality.

    def __len__(self) -> int:
        return int(self.b.shape[0])


class Constraint:
    """Base class of everything that may add rows on q̇ at a step (a *limit* in Pink's terms).

    Declared properties (class attributes, read by the solver once):

    * ``name``: label prefix for reports.
    * ``hard``: rows that must hold even over the row budget (joint limits); the
      solver treats every row of a hard constraint as hard.
    * ``recheck``: the solver evaluates the constraint again on the constrained q̇
      after the first solve and adds the rows that appear (joint limits use it:
      other rows can push a joint into its zone).

    Subclasses implement :meth:`rows` — ``(q, q̇_unconstrained) -> ConstraintRows | None``,
    the user-facing query — and may override :meth:`evaluate`, which the solver calls with
    the step's :class:`~pnskit.state.ArmState` so that J, its SVD and the distance to the
    map are computed once per step and shared.
    """

    name: str = "constraint"
    hard: bool = False
    recheck: bool = False

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray) -> ConstraintRows | None:
        """Rows to enforce at configuration ``q`` given the unconstrained solution, or ``None``."""
        raise NotImplementedError

    def evaluate(self, state: ArmState, qdot_unconstrained: np.ndarray) -> ConstraintRows | None:
        """Rows at the step's state (default: :meth:`rows` on ``state.q``)."""
        return self.rows(state.q, qdot_unconstrained)


class ConstraintAdapter(Constraint):
    """A duck-typed object with a ``rows(q, q̇_unc)`` method, as a :class:`Constraint`.

    Its ``name``/``hard``/``recheck`` are read once, here, with the base class's defaults.
    """

    def __init__(self, wrapped: object) -> None:
        rows = getattr(wrapped, "rows", None)
        if not callable(rows):
            raise TypeError(
                f"constraint {wrapped!r} has no rows(q, qdot_unconstrained) method; "
                "subclass pnskit.pns.Constraint"
            )
        self.wrapped = wrapped
        self._rows = rows
        self.name = str(getattr(wrapped, "name", type(wrapped).__name__))
        self.hard = bool(getattr(wrapped, "hard", False))
        self.recheck = bool(getattr(wrapped, "recheck", False))

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray) -> ConstraintRows | None:
        out: ConstraintRows | None = self._rows(q, qdot_unconstrained)
        return out

    def __repr__(self) -> str:
        return f"ConstraintAdapter({self.wrapped!r})"


def as_constraint(c: object) -> Constraint:
    """``c`` itself if it is a :class:`Constraint`, else wrapped in a :class:`ConstraintAdapter`."""
    return c if isinstance(c, Constraint) else ConstraintAdapter(c)


_F64 = np.dtype(np.float64)


def check_rows(rows: ConstraintRows, m: int, constraint: Constraint) -> ConstraintRows:
    """Shape and finiteness of a constraint's rows (ValueError naming the constraint).

    Returns the rows with float64 arrays, one label per row (``name[i]`` if none were
    given) and ``hard`` set when the constraint declares it.
    """
    A, b, urg = rows.A, rows.b, rows.urgency
    if not (type(A) is np.ndarray and type(b) is np.ndarray and type(urg) is np.ndarray
            and A.dtype == _F64 and b.dtype == _F64 and urg.dtype == _F64):
        A, b, urg = (np.asarray(v, dtype=float) for v in (A, b, urg))
    name = constraint.name
    k = b.shape[0] if b.ndim == 1 else -1
    if A.shape != (k, m) or urg.shape != (k,):
        raise InputError(
            f"constraint {name!r} returned rows with A {A.shape}, b {b.shape}, urgency {urg.shape}; "
            f"expected A (k, {m}), b (k,), urgency (k,)"
        )
    if not math.isfinite(fast_norm(A.ravel()) + fast_norm(b) + fast_norm(urg)):
        if not (np.isfinite(A).all() and np.isfinite(b).all() and np.isfinite(urg).all()):
            raise InputError(f"constraint {name!r} returned non-finite rows")
    labels = rows.labels
    if len(labels) != k:
        if labels:
            raise InputError(f"constraint {name!r} returned {len(labels)} labels for {k} rows")
        labels = tuple(f"{name}[{i}]" for i in range(k))
    sides = rows.sides
    if sides is not None:
        sides = np.asarray(sides, dtype=float)
        if sides.shape != (k,) or not np.isin(sides, (-1.0, 0.0, 1.0)).all():
            raise InputError(f"constraint {name!r} returned sides {sides!r}; expected (k,) entries in {{-1, 0, 1}}")
    hard = bool(rows.hard) or constraint.hard
    if (A is rows.A and b is rows.b and urg is rows.urgency and labels is rows.labels
            and sides is rows.sides and hard == rows.hard):
        return rows
    return ConstraintRows(A, b, urg, tuple(labels), hard, bool(rows.inequality), sides)
