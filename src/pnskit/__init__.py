"""pnskit — singularity-aware motion planning for kinematically redundant arms.

Pipeline (one module per concept): model and kinematics (:mod:`pnskit.arm`) →
singularity map and detection (:mod:`pnskit.singularity`) → PNS solver and
constraints → singularity-distance layer → planner → viewer.
"""

from .arm import Arm, Decomposition, default_urdf_path, load_arm
from .robots import load_robot
from .avoidance import (  # singularity-distance layer (paper, section 4, eqs. 9–11)
    PNS,  # the solver core of pnskit.pns with avoid_singularities=
    ConditioningGuard,
    ManipulabilityGradient,
    RepulsiveForce,
    SafetySphere,
    SingularityDistance,
    singularity_avoidance,
    virtual_joint_limits,
)
from .errors import ModelError, PnskitError, UnknownFrameError, URDFError
from .pns import (  # PNS solver (paper, section 4)
    ConfigurationControl,
    DampedLeastSquares,
    Envelope,
    GradientProjection,
    JointLimits,
    PseudoInverse,
    StepResult,
)

__all__ = [
    "Arm",
    "load_robot",
    "ConditioningGuard",
    "Envelope",
    "ManipulabilityGradient",
    "RepulsiveForce",
    "SafetySphere",
    "SingularityDistance",
    "singularity_avoidance",
    "virtual_joint_limits",
    "PNS",
    "StepResult",
    "ConfigurationControl",
    "JointLimits",
    "PseudoInverse",
    "DampedLeastSquares",
    "GradientProjection",
    "Decomposition",
    "ModelError",
    "PnskitError",
    "URDFError",
    "UnknownFrameError",
    "default_urdf_path",
    "load_arm",
]

__version__ = "0.1.0"
