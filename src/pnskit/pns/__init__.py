"""PNS — Parameterization through Null Space (paper, section 4).

* :mod:`.handling` — SVD, detection (eq. 12) and handling (eq. 13) of singular values.
* :mod:`.qp` — the null-space QP (eqs. 6–7) on proxsuite dense.
* :mod:`.solver` — :class:`PNS` (``build_problem`` → ``solve``) and :class:`StepResult` (Figs. 11, 14).
* :mod:`.objective` — the protocol for joint-space objectives of criterion (6).
* :mod:`.configuration_control` — saturated P-controllers (Fig. 10).
* :mod:`.joint_limits` — safety zones, condition (8), scaling of Fig. 12.
* :mod:`.constraint` — the base class for constraints: equality (and inequality) rows on q̇.
* :mod:`.envelope` — speed, acceleration and position limits as a box on q̇ per step.
* :mod:`.priorities` — envelope > safety rows > time-scaled task, then least squares.
* :mod:`.small_lp` — exact LPs in a few variables (the largest task scale).
* :mod:`.baselines` — pseudo-inverse, damped least squares, gradient projection (eq. 5).
"""

from .baselines import DampedLeastSquares, GradientProjection, PseudoInverse
from .configuration_control import ConfigurationControl
from .constraint import Constraint, ConstraintAdapter, ConstraintRows
from .envelope import Envelope, EnvelopeBox
from .handling import HandledSVD, critical_sigma, handled_svd, modify_singular_values
from .objective import CallableObjective, Objective
from .joint_limits import JointLimits, quadratic_scaling
from .qp import NullSpaceQP, QPSolution
from .solver import PNS, HandledStage, Problem, RowSelection, StepResult

__all__ = [
    "PNS",
    "StepResult",
    "Problem",
    "HandledStage",
    "RowSelection",
    "Objective",
    "CallableObjective",
    "ConstraintAdapter",
    "ConfigurationControl",
    "Constraint",
    "ConstraintRows",
    "Envelope",
    "EnvelopeBox",
    "JointLimits",
    "quadratic_scaling",
    "HandledSVD",
    "handled_svd",
    "critical_sigma",
    "modify_singular_values",
    "NullSpaceQP",
    "QPSolution",
    "PseudoInverse",
    "DampedLeastSquares",
    "GradientProjection",
]
