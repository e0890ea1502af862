"""How a planner run ended: the typed outcome, the fault record, and the interrupt that carries the log.

A run ends in one of the :class:`RunOutcome` values. On a fault — the plant, the reference or the
solver's step raised or returned something unusable, the plant's measurement froze, or the run was
interrupted — the planner does not lose the run: it commands a stop inside the envelope
(:mod:`pnskit.control.stop`) while the plant still takes commands, and hands back the log of every
tick before the fault with a :class:`RunFault` (what, where, when, the original exception, how the
stop went) in ``Log.fault``.

* A fault of the plant, the reference or the step: ``Planner.run`` *returns* the log, with
  ``log.outcome`` the fault's kind and ``log.completed`` false (as a controller returns an error
  code; :meth:`RunFault.raise_error` re-raises it, chained to the original exception).
* A ``KeyboardInterrupt`` (Ctrl-C): the arm is stopped the same way, then ``Planner.run`` *raises*
  :class:`RunInterrupted` — a ``KeyboardInterrupt``, so a script still ends on Ctrl-C — with the log
  in its ``log`` attribute.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError, PnskitError

__all__ = ["FrozenMeasurement", "RunFault", "RunFaultError", "RunInterrupted", "RunOutcome", "StopStatus"]


class RunOutcome(enum.Enum):
    """How a run ended (``Log.outcome``)."""

    #: The reference reached its end (a bare twist: its duration ran out).
    COMPLETED = "completed"
    #: The reference had not reached its end ``max_delay`` seconds after its duration (no fault:
    #: the solver kept slowing the task down).
    LATE = "late"
    #: The plant raised in ``step``, reported a non-finite or mis-shaped q, or its measurement froze.
    PLANT_FAULT = "plant_fault"
    #: The reference (or the bare twist callable) raised or returned a non-finite twist.
    REFERENCE_FAULT = "reference_fault"
    #: The solver's step (or the kinematics of the measured q) raised or returned a non-finite q̇.
    STEP_FAULT = "step_fault"
    #: A ``KeyboardInterrupt`` (Ctrl-C); ``Planner.run`` raises :class:`RunInterrupted` after the stop.
    INTERRUPTED = "interrupted"

    @property
    def is_fault(self) -> bool:
        """Whether the run was cut short (a fault or an interrupt), not ended by its reference."""
        return self not in (RunOutcome.COMPLETED, RunOutcome.LATE)


class StopStatus(enum.Enum):
    """How the stop after a fault went (``RunFault.stop``)."""

    #: The braking ramp was commanded to its end: the last set-point holds the arm at rest.
    STOPPED = "stopped"
    #: The last command accepted was already at rest: nothing to brake.
    AT_REST = "at_rest"
    #: The plant refused a stop command (it raised again): the ramp was abandoned there.
    PLANT_UNRESPONSIVE = "plant_unresponsive"
    #: A second Ctrl-C during the ramp ended it early.
    INTERRUPTED = "interrupted"


@dataclass(frozen=True, slots=True)
class FrozenMeasurement:
    """When a plant's measurement counts as frozen (a :data:`RunOutcome.PLANT_FAULT`).

    A tick is *frozen* when the measured q moved by at most ``tolerance`` in every joint,
    ``max_i |q_i[k] − q_i[k−1]| ≤ tolerance``, while the set-point sent moved by more than
    ``motion``, ``max_i |q_cmd,i[k] − q_cmd,i[k−1]| > motion``. ``ticks`` frozen ticks in a row are
    a fault (at 1 kHz the default is 10 ms). A plant at rest under a set-point at rest never counts.

    Attributes:
        ticks: consecutive frozen ticks that make a fault (≥ 1).
        tolerance: largest change of the measurement [rad | m] that counts as "the same q".
        motion: smallest change of the set-point [rad | m per tick] that counts as "commands move".
    """

    ticks: int = 10
    tolerance: float = 1e-12
    motion: float = 1e-9

    def __post_init__(self) -> None:
        if int(self.ticks) != self.ticks or self.ticks < 1:
            raise InputError(f"FrozenMeasurement.ticks must be a positive integer, got {self.ticks!r}")
        for name in ("tolerance", "motion"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v >= 0 and v < float("inf")):
                raise InputError(f"FrozenMeasurement.{name} must be a finite number ≥ 0, got {v!r}")


@dataclass(frozen=True)
class RunFault:
    """What cut a run short (``Log.fault``; ``None`` for a run that ended by its reference).

    Attributes:
        outcome: the kind (a fault or :data:`RunOutcome.INTERRUPTED`).
        tick: the first control tick that could not run as planned; the log holds the ticks
            before it (``len(log) == tick`` when every tick is kept).
        time: that tick's time, ``tick / rate`` [s] (the planner's clock, from the start).
        reference_time: τ of the reference at the fault [s] (NaN for a bare twist, or for an
            interrupt that landed between the loop's calls).
        source: what failed, e.g. ``"plant KinematicPlant"``, ``"reference StraightLine"``,
            ``"step PNS"``, ``"SIGINT"``.
        message: one line naming the source, the time and the error.
        exception_type: the original exception's class name ("" when there was none, e.g. a
            frozen measurement or a SIGINT caught by the planner's handler).
        stop: how the stop went (:class:`StopStatus`).
        stop_duration: how long the braking ramp commanded [s] (``len(log.stop_t) / rate``).
        exception: the original exception (in memory only: not saved with the log).
    """

    outcome: RunOutcome
    tick: int
    time: float
    reference_time: float
    source: str
    message: str
    exception_type: str = ""
    stop: StopStatus = StopStatus.AT_REST
    stop_duration: float = 0.0
    exception: BaseException | None = field(default=None, compare=False, repr=False)

    def __str__(self) -> str:
        return self.message

    def to_dict(self) -> dict[str, Any]:
        """The saved fields (the exception object is not saved)."""
        return {"outcome": self.outcome.value, "tick": self.tick, "time": self.time,
                "reference_time": self.reference_time, "source": self.source, "message": self.message,
                "exception_type": self.exception_type, "stop": self.stop.value, "stop_duration": self.stop_duration}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RunFault:
        """The inverse of :meth:`to_dict`."""
        return cls(outcome=RunOutcome(d["outcome"]), tick=int(d["tick"]), time=float(d["time"]),
                   reference_time=float(d["reference_time"]), source=str(d["source"]), message=str(d["message"]),
                   exception_type=str(d.get("exception_type", "")), stop=StopStatus(d.get("stop", "at_rest")),
                   stop_duration=float(d.get("stop_duration", 0.0)))

    def raise_error(self, log=None) -> None:
        """Raise :class:`RunFaultError` for this fault (with ``log`` attached), chained to the
        original exception when it is known."""
        raise RunFaultError(self, log) from self.exception


class RunFaultError(PnskitError, RuntimeError):
    """A run cut short by a fault, raised on request (:meth:`RunFault.raise_error`,
    ``Log.raise_for_fault``). Attributes: ``fault`` (:class:`RunFault`) and ``log``."""

    def __init__(self, fault: RunFault, log=None) -> None:
        super().__init__(fault.message)
        self.fault = fault
        self.log = log


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run, raised by ``Planner.run`` after the arm was stopped.

    A ``KeyboardInterrupt`` (so an uncaught Ctrl-C still ends a script, and ``except
    KeyboardInterrupt`` catches it), carrying ``log`` (the run up to the interrupt, with
    ``log.fault``) and ``fault`` (:class:`RunFault`).
    """

    def __init__(self, fault: RunFault, log=None) -> None:
        super().__init__(fault.message)
        self.fault = fault
        self.log = log
