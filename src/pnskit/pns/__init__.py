"""PNS — Parameterization through Null Space (paper, section 4).

* :mod:`.handling` — SVD, detection (eq. 12) and handling (eq. 13) of singular values.
* :mod:`.qp` — the null-space QP (eqs. 6–7) on proxsuite dense.
* :mod:`.solver` — :class:`PNS` (``build_problem`` → ``solve``) and :class:`StepResult` (Figs. 11, 14).
* :mod:`.objective` — the base class of joint-space objectives of criterion (6).
* :mod:`.configuration_control` — saturated P-controllers (Fig. 10).
* :mod:`.joint_limits` — safety zones, condition (8), scaling of Fig. 12.
* :mod:`.constraint` — the protocol for equality (and inequality) rows on q̇.
* :mod:`.envelope` — speed, acceleration and position limits as a box on q̇ per step.
* :mod:`.priorities` — envelope > safety rows > time-scaled task, then least squares.
* :mod:`.small_lp` — exact LPs in a few variables (the largest task scale).
* :mod:`.baselines` — pseudo-inverse, damped least squares, gradient projection (eq. 5).

Names are loaded on first use (PEP 562, table ``_LAZY``): importing one submodule
does not import the others.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:
    from .baselines import DampedLeastSquares, GradientProjection, PseudoInverse
    from .configuration_control import ConfigurationControl
    from .constraint import Constraint, ConstraintAdapter, ConstraintRows
    from .envelope import Envelope, EnvelopeBox
    from .handling import HandledSVD, critical_sigma, handled_svd, modify_singular_values
    from .joint_limits import JointLimits, quadratic_scaling
    from .objective import CallableObjective, Objective
    from .qp import NullSpaceQP, QPSolution
    from .solver import PNS, HandledStage, Problem, RowSelection, StepResult

#: Public name → the module that defines it (relative to this package).
_LAZY = {
    "DampedLeastSquares": ".baselines",
    "GradientProjection": ".baselines",
    "PseudoInverse": ".baselines",
    "ConfigurationControl": ".configuration_control",
    "Constraint": ".constraint",
    "ConstraintRows": ".constraint",
    "ConstraintAdapter": ".constraint",
    "Objective": ".objective",
    "CallableObjective": ".objective",
    "Envelope": ".envelope",
    "EnvelopeBox": ".envelope",
    "HandledSVD": ".handling",
    "critical_sigma": ".handling",
    "handled_svd": ".handling",
    "modify_singular_values": ".handling",
    "JointLimits": ".joint_limits",
    "quadratic_scaling": ".joint_limits",
    "NullSpaceQP": ".qp",
    "QPSolution": ".qp",
    "PNS": ".solver",
    "StepResult": ".solver",
    "Problem": ".solver",
    "HandledStage": ".solver",
    "RowSelection": ".solver",
}

__all__ = [
    "PNS",
    "StepResult",
    "ConfigurationControl",
    "Constraint",
    "ConstraintRows",
    "ConstraintAdapter",
    "Objective",
    "CallableObjective",
    "Problem",
    "HandledStage",
    "RowSelection",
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


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
