"""Local motion planning (Fig. 11): references for E, the planner loop, its log, scenarios."""

from .log import Log
from .planner import Planner
from .trajectory import Circle, ConstantTwist, JointPath, PoseTarget, Reference, StraightLine, pose_error, quintic

__all__ = ["Circle", "ConstantTwist", "JointPath", "Log", "Planner", "PoseTarget", "Reference", "StraightLine",
           "pose_error", "quintic"]
