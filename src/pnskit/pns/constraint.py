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

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["ConstraintRows", "Constraint"]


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
        sides: (k,) safe side of each equality row (see below), or ``None``. They cost no row budget: they are met in the
            envelope stage (:mod:`.priorities`), before the task, after the envelope.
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


@runtime_checkable
class Constraint(Protocol):
    """Anything that may add equality rows on q̇ at a step.

    Optional attribute ``recheck = True``: the solver evaluates ``rows`` again on
    the constrained q̇ after the first solve and adds the rows that appear (joint
    limits use it: other rows can push a joint into its zone).
    """

    name: str

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray) -> ConstraintRows | None:
        """Rows to enforce at configuration ``q`` given the unconstrained solution, or ``None``."""
        ...
