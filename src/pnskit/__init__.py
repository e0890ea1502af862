"""pnskit — singularity-aware motion planning for kinematically redundant arms.

Pipeline (one module per concept): model and kinematics (:mod:`pnskit.arm`) →
singularity map and detection (:mod:`pnskit.singularity`) → PNS solver and
constraints (:mod:`pnskit.pns`) → singularity-distance layer (:mod:`pnskit.avoidance`)
→ control loop (:mod:`pnskit.control`) → global planning (:mod:`pnskit.plan`) → scenarios, viewer, CLI.

The names below are loaded on first use (PEP 562): ``import pnskit`` imports
none of the submodules but ``pnskit._extension`` (the solver core's one extension point,
which it fills: ``PNS(arm, avoid_singularities=True)`` builds :func:`pnskit.avoidance.terms`),
``import pnskit.arm`` only the model.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import _extension
from ._lazy import lazy_exports

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names come from _LAZY
    from .arm import Arm, Decomposition, default_urdf_path, load_arm
    from .avoidance import (
        AvoidanceOptions,
        ConditioningGuard,
        ManipulabilityGradient,
        RepulsiveForce,
        SafetySphere,
        SingularityDistance,
        singularity_avoidance,
        virtual_joint_limits,
    )
    from .errors import (
        InputError,
        InputTypeError,
        LogNotFoundError,
        MapWarning,
        ModelError,
        PnskitError,
        SimulationError,
        SolverError,
        UnknownFrameError,
        UnknownJointError,
        UnknownNameError,
        URDFError,
        URDFNotFoundError,
        URDFWarning,
    )
    from .pns import (
        CallableObjective,
        ConfigurationControl,
        Constraint,
        DampedLeastSquares,
        Envelope,
        GradientProjection,
        JointLimits,
        Objective,
        PseudoInverse,
        Rows,
        StepResult,
    )
    from .pns.outcome import StepAlgorithm, StepStatus
    from .pns.solver import PNS
    from .robots import load_robot
    from .state import ArmState

#: Public name → the module that defines it (relative to this package).
_LAZY = {
    "Arm": ".arm",
    "Decomposition": ".arm",
    "default_urdf_path": ".arm",
    "load_arm": ".arm",
    "load_robot": ".robots",
    "ArmState": ".state",
    "ModelError": ".errors",
    "PnskitError": ".errors",
    "InputError": ".errors",
    "URDFError": ".errors",
    "URDFNotFoundError": ".errors",
    "LogNotFoundError": ".errors",
    "InputTypeError": ".errors",
    "URDFWarning": ".errors",
    "MapWarning": ".errors",
    "UnknownNameError": ".errors",
    "UnknownFrameError": ".errors",
    "UnknownJointError": ".errors",
    "SolverError": ".errors",
    "SimulationError": ".errors",
    # PNS solver (paper, section 4); its avoid_singularities= builds the avoidance layer's terms
    "PNS": ".pns.solver",
    "StepResult": ".pns.solver",
    "StepAlgorithm": ".pns.outcome",
    "StepStatus": ".pns.outcome",
    "Objective": ".pns.objective",
    "CallableObjective": ".pns.objective",
    "Constraint": ".pns.constraint",
    "Rows": ".pns.constraint",
    "ConfigurationControl": ".pns.configuration_control",
    "DampedLeastSquares": ".pns.baselines",
    "GradientProjection": ".pns.baselines",
    "PseudoInverse": ".pns.baselines",
    "Envelope": ".pns.envelope",
    "JointLimits": ".pns.joint_limits",
    # singularity-distance layer (paper, section 4, eqs. 9–11)
    "ConditioningGuard": ".avoidance.guard",
    "ManipulabilityGradient": ".avoidance.manipulability",
    "RepulsiveForce": ".avoidance.force",
    "SafetySphere": ".avoidance.sphere",
    "SingularityDistance": ".avoidance.distance",
    "singularity_avoidance": ".avoidance.defaults",
    "AvoidanceOptions": ".avoidance.options",
    "virtual_joint_limits": ".avoidance.virtual_limits",
}

__all__ = [
    "Arm",
    "ArmState",
    "load_robot",
    "ConditioningGuard",
    "Envelope",
    "ManipulabilityGradient",
    "RepulsiveForce",
    "SafetySphere",
    "SingularityDistance",
    "singularity_avoidance",
    "AvoidanceOptions",
    "virtual_joint_limits",
    "PNS",
    "StepResult",
    "StepAlgorithm",
    "StepStatus",
    "Objective",
    "CallableObjective",
    "Constraint",
    "Rows",
    "ConfigurationControl",
    "JointLimits",
    "PseudoInverse",
    "DampedLeastSquares",
    "GradientProjection",
    "Decomposition",
    "ModelError",
    "PnskitError",
    "InputError",
    "URDFError",
    "URDFNotFoundError",
    "LogNotFoundError",
    "InputTypeError",
    "URDFWarning",
    "MapWarning",
    "UnknownNameError",
    "UnknownFrameError",
    "UnknownJointError",
    "SolverError",
    "SimulationError",
    "default_urdf_path",
    "load_arm",
]

__version__ = "0.1.0"


__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)


def _avoidance_terms(arm, options, paper: bool):
    """``PNS(..., avoid_singularities=True)``'s builder: the distance layer's terms (loaded on first use).
    The root composes the layers, so the solver core never imports the layer above it."""
    from .avoidance.defaults import solver_terms

    return solver_terms(arm, options, paper)


def _fused_terms(preferences, constraints, frame_id: int, m: int):
    """The one-call control step's pack of the distance layer's terms, or None (loaded on first use)."""
    from .avoidance.fused import fused_terms

    return fused_terms(preferences, constraints, frame_id, m)


_extension.install_avoidance(_avoidance_terms)
_extension.install_fused(_fused_terms)
