"""Simulated execution of plans: the arm in MuJoCo (optional extra ``pnskit[sim]``).

Everything the planner computes is a kinematic set-point; this package runs
those set-points on a dynamic arm before a real one sees them:

* :class:`SimModel` — a MuJoCo model built from an arm's URDF (the bundled arm,
  or any ``load_arm``/``load_robot`` arm), joints in Pinocchio's order, with
  position/velocity servos whose total force is clamped at the URDF effort limits;
* :class:`ServoGains` — the servo law and its stated gains;
* :class:`MujocoPlant` — the :class:`pnskit.control.plant.Plant` that steps it;
* :class:`RecordingPlant` — keeps what a run measured, and its metrics;
* :func:`compare` — a plan and its execution in MuJoCo, as side-by-side rows.

Needs ``mujoco`` (``pip install "pnskit[sim]"``); ``import pnskit`` does not import it.
"""

from __future__ import annotations

from ._mujoco import require_mujoco as _require_mujoco

_require_mujoco()

from .compare import Comparison, compare  # noqa: E402
from .model import SimModel, mujoco_urdf, urdf_path  # noqa: E402
from .plant import MujocoPlant, SimulationError  # noqa: E402
from .recording import RecordingPlant  # noqa: E402
from .servo import ServoGains, effort_limits  # noqa: E402

__all__ = [
    "Comparison", "compare", "MujocoPlant", "RecordingPlant", "ServoGains", "SimModel", "SimulationError",
    "effort_limits", "mujoco_urdf", "urdf_path",
]
