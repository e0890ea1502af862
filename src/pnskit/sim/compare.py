"""A plan and its execution in MuJoCo, side by side.

:func:`compare` plans a task twice with fresh solvers from one factory —
on the kinematic arm and on a :class:`~pnskit.sim.MujocoPlant` — and
:meth:`Comparison.rows` gives one row of metrics for each, with the same
keys, for a table of kinematic and simulated rows (the demo, the CLI, the
benchmark).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..arm import enforced_limit
from ..errors import InputTypeError
from .plant import MujocoPlant, SimulationError
from .recording import RecordingPlant

if TYPE_CHECKING:
    from ..control.log import Log

__all__ = ["Comparison", "compare"]


@dataclass
class Comparison:
    """A kinematic plan and the same task executed in the simulator.

    Attributes:
        plan: the kinematic run's :class:`~pnskit.control.Log`.
        sim: the simulated run's log (its ``q`` is the measured configuration), or
            ``None`` when the simulation diverged (``error`` says when).
        recorder: the :class:`RecordingPlant` of the simulated run (E in the simulator).
        error: the :class:`SimulationError` message, or "".
    """

    plan: Log
    sim: Log | None
    recorder: RecordingPlant
    error: str = ""

    def metrics(self) -> dict[str, float]:
        """``max_path_error``: max ‖E_sim − E_plan‖ [m] at the same sample; ``sim_tracking_error``
        and ``plan_tracking_error``: max ‖E − p_d‖ of each run [m]; the recorder's
        ``saturated_share``, ``max_effort_ratio`` and ``finite``; ``sim_completed``, ``plan_completed``."""
        m = self.recorder.summary(plan_position=self.plan.position)
        out = {
            "max_path_error": m["max_path_error"],
            "plan_tracking_error": _nanmax(self.plan.tracking_error),
            "sim_tracking_error": _nanmax(self.sim.tracking_error) if self.sim is not None else float("nan"),
            "saturated_share": m["saturated_share"],
            "max_effort_ratio": m["max_effort_ratio"],
            "finite": m["finite"] if self.sim is not None else 0.0,
            "plan_completed": float(bool(getattr(self.plan, "completed", True))),
            "sim_completed": float(self.sim is not None and bool(getattr(self.sim, "completed", True))),
        }
        return out

    def rows(self, arm) -> list[dict[str, str]]:
        """Two rows with the same keys: ``kinematic`` and ``MuJoCo`` (its speeds are the measured ones)."""
        m = self.metrics()
        plan = self.plan.summary(arm)
        sim = self.sim.summary(arm) if self.sim is not None else None
        measured = getattr(self.sim, "qdot_measured", None)
        if sim is not None and measured is not None and np.size(measured):
            v = enforced_limit(arm.velocity_limit)
            sim["max_qdot_over_limit"] = float((np.abs(measured) / v).max())  # measured, not commanded

        def row(name, summary, tracking, effort, saturated, completed):
            return {
                "run": name,
                "max tracking err [mm]": f"{1e3 * tracking:.3f}",
                "max |q̇|/limit": f"{summary['max_qdot_over_limit']:.3f}" if summary else "",
                "limit violations": str(summary["limit_violations"]) if summary else "",
                "max |τ|/τmax": effort,
                "saturated [%]": saturated,
                "completed": "yes" if completed else "no",
            }

        return [
            row("kinematic", plan, m["plan_tracking_error"], "", "", m["plan_completed"]),
            row("MuJoCo" if not self.error else "MuJoCo (diverged)", sim, m["sim_tracking_error"],
                f"{m['max_effort_ratio']:.3f}", f"{100 * m['saturated_share']:.1f}", m["sim_completed"]),
        ]


def _nanmax(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.nanmax(x)) if np.isfinite(x).any() else float("nan")


def compare(arm, make_solver: Callable[[], object], q0, reference, *, rate: float = 1000.0,
            plant: MujocoPlant | None = None, **plant_kwargs) -> Comparison:
    """Plan ``reference`` from ``q0`` kinematically and in MuJoCo.

    Args:
        arm: the arm.
        make_solver: returns a fresh solver (one per run, so no state is shared).
        q0, reference: the start and the reference of E (a :class:`~pnskit.control.Reference`).
        rate: the planner's rate [Hz].
        plant: the simulated plant (default ``MujocoPlant(arm, **plant_kwargs)``).

    Returns:
        A :class:`Comparison`; a diverging simulation is reported in it, not raised.
    """
    from ..control import Planner

    if not callable(make_solver):
        raise InputTypeError("make_solver must be a callable returning a fresh solver, e.g. lambda: pnskit.PNS(arm)")
    plan = Planner(arm, make_solver(), rate=rate).run(q0, reference)
    recorder = RecordingPlant(plant if plant is not None else MujocoPlant(arm, **plant_kwargs))
    sim: Log | None
    try:
        sim = Planner(arm, make_solver(), rate=rate, plant=recorder).run(q0, reference)
        error = ""
        fault = sim.fault
        if fault is not None and isinstance(fault.exception, SimulationError):  # stopped, log kept
            sim, error = None, str(fault.exception)
    except SimulationError as exc:
        sim, error = None, str(exc)
    return Comparison(plan=plan, sim=sim, recorder=recorder, error=error)
