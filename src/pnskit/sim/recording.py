"""A plant wrapper that records what a run measured, and the metrics of a simulated run.

:class:`RecordingPlant` wraps any plant that also reports ``end_position()``
(e.g. :class:`~pnskit.sim.MujocoPlant`) and keeps every state it returns:
sample 0 is the state after ``reset`` (time 0), sample ``k`` the state
after the ``k``-th ``step`` (time ``k·dt``), so sample ``k`` lines up with
sample ``k`` of the planner's log. It depends on the plant protocol only.
"""

from __future__ import annotations

import numpy as np

from ..control.plant import PlantState
from ..errors import InputError, InputTypeError
from ..validation import as_matrix

__all__ = ["RecordingPlant"]


class RecordingPlant:
    """Records the states (and E measured in the simulator) of a wrapped plant.

    Args:
        plant: a plant with ``reset``, ``step``, ``end_position()`` and ``effort_limit``.

    Attributes (arrays over the samples, after a run):
        t: (K,) time [s]; q, qdot, effort: (K, nq); saturated: (K, nq) bool (sample 0: the reset);
        end_position: (K, 3) position of E in the simulator [m].
    """

    def __init__(self, plant) -> None:
        for name in ("reset", "step", "end_position", "effort_limit"):
            if not hasattr(plant, name):
                raise InputTypeError(f"plant must have {name}, got {type(plant).__name__}")
        self.plant = plant
        self._clear()

    def _clear(self) -> None:
        self._t: list[float] = []
        self._states: list[PlantState] = []
        self._end: list[np.ndarray] = []

    def _keep(self, t: float, state: PlantState) -> PlantState:
        self._t.append(t)
        self._states.append(state)
        self._end.append(np.asarray(self.plant.end_position(), dtype=float))
        return state

    # -------------------------------------------------------------- protocol
    def reset(self, q0, qdot0=None) -> PlantState:
        self._clear()
        return self._keep(0.0, self.plant.reset(q0, qdot0))

    def step(self, q_cmd, qdot_cmd, dt: float) -> PlantState:
        state = self.plant.step(q_cmd, qdot_cmd, dt)
        return self._keep(self._t[-1] + float(dt) if self._t else float(dt), state)

    # -------------------------------------------------------------- records
    @property
    def samples(self) -> int:
        """Number of recorded states (1 + the steps since the last reset).

        (A property, not ``__len__``: an empty recorder must not be falsy where a
        caller writes ``plant or default``.)
        """
        return len(self._t)

    def _stack(self, name: str) -> np.ndarray:
        if not self._states:
            raise InputError("nothing recorded yet: run the plant (reset, then step)")
        return np.array([getattr(s, name) for s in self._states])

    @property
    def t(self) -> np.ndarray:
        return np.array(self._t)

    @property
    def q(self) -> np.ndarray:
        return self._stack("q")

    @property
    def qdot(self) -> np.ndarray:
        return self._stack("qdot")

    @property
    def effort(self) -> np.ndarray:
        return self._stack("effort")

    @property
    def saturated(self) -> np.ndarray:
        return self._stack("saturated")

    @property
    def end_position(self) -> np.ndarray:
        if not self._end:
            raise InputError("nothing recorded yet: run the plant (reset, then step)")
        return np.array(self._end)

    def summary(self, plan_position=None, target_position=None) -> dict[str, float]:
        """Metrics of the recorded run.

        Args:
            plan_position: (N, 3) E of the kinematic plan at the same times (a Log's ``position``).
            target_position: (N, 3) reference positions p_d of E.

        Returns:
            ``max_path_error`` max ‖E_sim − E_plan‖ [m]; ``max_tracking_error`` max ‖E_sim − p_d‖ [m]
            (NaN without the arrays; over the first ``min(N, K)`` samples);
            ``saturated_share`` share of control periods with an actuator at its limit;
            ``max_effort_ratio`` max |τ_i|/τ_max,i; ``finite`` 1.0 if every record is finite, else 0.0.
        """
        E = self.end_position
        out = {"max_path_error": float("nan"), "max_tracking_error": float("nan")}
        for key, name, ref in (("max_path_error", "plan_position", plan_position),
                               ("max_tracking_error", "target_position", target_position)):
            if ref is not None:
                P = as_matrix(ref, 3, name)
                n = min(len(P), len(E))
                out[key] = float(np.linalg.norm(E[:n] - P[:n], axis=1).max())
        sat = self.saturated[1:]  # the periods (sample 0 is the reset)
        out["saturated_share"] = float(sat.any(axis=1).mean()) if len(sat) else 0.0
        out["max_effort_ratio"] = float((np.abs(self.effort) / self.plant.effort_limit).max())
        finite = all(np.isfinite(a).all() for a in (E, self.q, self.qdot, self.effort))
        out["finite"] = 1.0 if finite else 0.0
        return out
