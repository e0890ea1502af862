"""Local motion planning (Fig. 11): references for E, the planner loop, its log, scenarios."""

from .log import Log
from .outcome import FrozenMeasurement, RunFault, RunFaultError, RunInterrupted, RunOutcome, StopStatus
from .planner import Planner
from .trajectory import Circle, ConstantTwist, JointPath, PoseTarget, Reference, StraightLine, pose_error, quintic

__all__ = ["Circle", "ConstantTwist", "FrozenMeasurement", "JointPath", "Log", "Planner", "PoseTarget", "Reference",
           "RunFault", "RunFaultError", "RunInterrupted", "RunOutcome", "StopStatus", "StraightLine", "pose_error",
           "quintic"]
