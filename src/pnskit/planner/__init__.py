"""Local motion planning (Fig. 11): references for E, the planner loop, its log, scenarios.

The names below are loaded on first use (PEP 562): ``pnskit.plan`` needs the references
(:mod:`.trajectory`) only, not the control loop, so importing it does not import the loop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names come from _LAZY
    from .log import Log
    from .outcome import FrozenMeasurement, RunFault, RunFaultError, RunInterrupted, RunOutcome, StopStatus
    from .planner import Planner
    from .trajectory import Circle, ConstantTwist, JointPath, PoseTarget, Reference, StraightLine, pose_error, quintic

#: Public name → the module that defines it (relative to this package).
_LAZY = {
    "Log": ".log",
    "FrozenMeasurement": ".outcome",
    "RunFault": ".outcome",
    "RunFaultError": ".outcome",
    "RunInterrupted": ".outcome",
    "RunOutcome": ".outcome",
    "StopStatus": ".outcome",
    "Planner": ".planner",
    "Circle": ".trajectory",
    "ConstantTwist": ".trajectory",
    "JointPath": ".trajectory",
    "PoseTarget": ".trajectory",
    "Reference": ".trajectory",
    "StraightLine": ".trajectory",
    "pose_error": ".trajectory",
    "quintic": ".trajectory",
}

__all__ = ["Circle", "ConstantTwist", "FrozenMeasurement", "JointPath", "Log", "Planner", "PoseTarget", "Reference",
           "RunFault", "RunFaultError", "RunInterrupted", "RunOutcome", "StopStatus", "StraightLine", "pose_error",
           "quintic"]

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
