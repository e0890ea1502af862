"""What executes the planner's set-points: the plant protocol and the kinematic plant.

The planner computes, at each control period of length ``dt``, a joint
velocity ``q̇_cmd`` and the integrated set-point for the end of the period,
``q_cmd = q_prev_cmd + q̇_cmd · dt``. A *plant* receives both, advances by
``dt`` and returns the state it measures at the end of the period, which the
planner feeds back to its solver.

* :class:`KinematicPlant` (the default) is the ideal position-controlled arm:
  the measured configuration is the set-point, ``q ← q_cmd`` exactly, with no
  forces. It reproduces the planner's kinematic integration.
* ``pnskit.sim.MujocoPlant`` (optional extra ``pnskit[sim]``) executes the
  set-points on a dynamic arm in MuJoCo, with servo gains and effort limits.

This module depends on numpy only, so the planner never imports a simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import InputError
from ..validation import as_vector

__all__ = ["KinematicPlant", "Plant", "PlantState"]


@dataclass(frozen=True, slots=True)
class PlantState:
    """The state a plant measures at the end of a control period.

    Attributes:
        q: (nq,) measured joint positions [rad | m], in the arm's (Pinocchio) joint order.
        qdot: (nq,) measured joint velocities [rad/s | m/s].
        effort: (nq,) actuator torque/force applied during the last substep [N·m | N].
        saturated: (nq,) bool: the joint's actuator was at its effort limit in
            any substep of the period.
    """

    q: np.ndarray
    qdot: np.ndarray
    effort: np.ndarray
    saturated: np.ndarray


@runtime_checkable
class Plant(Protocol):
    """Anything that executes joint set-points and reports the measured state."""

    def reset(self, q0: np.ndarray, qdot0: np.ndarray | None = None) -> PlantState:
        """Place the arm at ``q0`` (velocity ``qdot0``, default zero) and return its state."""
        ...

    def step(self, q_cmd: np.ndarray, qdot_cmd: np.ndarray, dt: float) -> PlantState:
        """Advance by ``dt`` [s] tracking the set-point ``q_cmd`` (for the end of the
        period) and the commanded velocity ``qdot_cmd``; return the measured state."""
        ...


class KinematicPlant:
    """The ideal position-controlled arm: the measured state is the set-point.

    ``step`` returns ``q = q_cmd`` and ``q̇ = q̇_cmd`` exactly, with zero effort
    and no saturation, so a planner using it integrates ``q ← q + q̇ dt`` as a
    purely kinematic planner does.

    Args:
        nq: number of joints.
    """

    def __init__(self, nq: int) -> None:
        if int(nq) != nq or nq < 1:
            raise InputError(f"nq must be a positive integer, got {nq!r}")
        self.nq = int(nq)
        self._zeros = np.zeros(self.nq)
        self._false = np.zeros(self.nq, dtype=bool)
        self._ready = False

    def _state(self, q: np.ndarray, qdot: np.ndarray) -> PlantState:
        return PlantState(q=q.copy(), qdot=qdot.copy(), effort=self._zeros.copy(), saturated=self._false.copy())

    def reset(self, q0, qdot0=None) -> PlantState:
        q0 = as_vector(q0, self.nq, "q0")
        qdot0 = self._zeros if qdot0 is None else as_vector(qdot0, self.nq, "qdot0")
        self._ready = True
        return self._state(q0, qdot0)

    def step(self, q_cmd, qdot_cmd, dt: float) -> PlantState:
        if not self._ready:
            raise RuntimeError("call reset(q0) before step()")
        q_cmd = as_vector(q_cmd, self.nq, "q_cmd")
        qdot_cmd = as_vector(qdot_cmd, self.nq, "qdot_cmd")
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"dt must be a positive number of seconds, got {dt!r}")
        return self._state(q_cmd, qdot_cmd)
