"""PNS — Parameterization through Null Space (paper, section 4).

* :mod:`.handling` — SVD, detection (eq. 12) and handling (eq. 13) of singular values.
* :mod:`.solver` — :class:`PNS` (``build_problem`` → ``solve``) and :class:`StepResult` (Figs. 11, 14).
* :mod:`.outcome` — the named step algorithms, the step status and the diagnostics record.
* :mod:`.objective` — the base class of joint-space objectives of criterion (6).
* :mod:`.configuration_control` — saturated P-controllers (Fig. 10).
* :mod:`.joint_limits` — safety zones, condition (8), scaling of Fig. 12.
* :mod:`.constraint` — the row model (``lower ≤ A q̇ ≤ upper`` at a priority level) and the protocol.
* :mod:`.envelope` — speed, acceleration and position limits as a box on q̇ per step.
* :mod:`.step_qp` — a control step as one small QP: envelope > hard > safety > time-scaled task > (6).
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
    from .constraint import HARD, SAFETY, Constraint, ConstraintAdapter, ConstraintRows, Rows
    from .envelope import Envelope, EnvelopeBox
    from .handling import HandledSVD, critical_sigma, handled_svd, modify_singular_values
    from .joint_limits import JointLimits, quadratic_scaling
    from .objective import CallableObjective, Objective
    from .outcome import StepAlgorithm, StepDiagnostics, StepStatus
    from .solver import PNS, HandledStage, Problem, RowSelection, StepResult
    from .step_qp import StepQP, StepSolution

#: Public name → the module that defines it (relative to this package).
_LAZY = {
    "DampedLeastSquares": ".baselines",
    "GradientProjection": ".baselines",
    "PseudoInverse": ".baselines",
    "ConfigurationControl": ".configuration_control",
    "Constraint": ".constraint",
    "ConstraintRows": ".constraint",
    "Rows": ".constraint",
    "HARD": ".constraint",
    "SAFETY": ".constraint",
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
    "StepQP": ".step_qp",
    "StepSolution": ".step_qp",
    "PNS": ".solver",
    "StepAlgorithm": ".outcome",
    "StepStatus": ".outcome",
    "StepDiagnostics": ".outcome",
    "StepResult": ".solver",
    "Problem": ".solver",
    "HandledStage": ".solver",
    "RowSelection": ".solver",
}

__all__ = [
    "PNS",
    "StepResult",
    "StepAlgorithm",
    "StepStatus",
    "StepDiagnostics",
    "ConfigurationControl",
    "Constraint",
    "ConstraintRows",
    "Rows",
    "HARD",
    "SAFETY",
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
    "StepQP",
    "StepSolution",
    "PseudoInverse",
    "DampedLeastSquares",
    "GradientProjection",
]


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
