"""The local control loop (Fig. 11): references for E, the :class:`Planner` loop, its log, its outcome.

Global planning (OMPL, TOPP-RA) is :mod:`pnskit.plan`, one layer above. The names below are loaded
on first use (PEP 562): ``pnskit.plan`` needs the references (:mod:`.reference`) only, not the
control loop, so importing it does not import the loop. (The old path ``pnskit.planner`` still
imports, with a :class:`DeprecationWarning`, for one release.)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names come from _LAZY
    from .log import Log
    from .outcome import FrozenMeasurement, RunFault, RunFaultError, RunInterrupted, RunOutcome, StopStatus
    from .planner import Planner
    from .reference import Circle, ConstantTwist, JointPath, PoseTarget, Reference, StraightLine, pose_error, quintic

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
    "Circle": ".reference",
    "ConstantTwist": ".reference",
    "JointPath": ".reference",
    "PoseTarget": ".reference",
    "Reference": ".reference",
    "StraightLine": ".reference",
    "pose_error": ".reference",
    "quintic": ".reference",
}

__all__ = ["Circle", "ConstantTwist", "FrozenMeasurement", "JointPath", "Log", "Planner", "PoseTarget", "Reference",
           "RunFault", "RunFaultError", "RunInterrupted", "RunOutcome", "StopStatus", "StraightLine", "pose_error",
           "quintic"]

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
