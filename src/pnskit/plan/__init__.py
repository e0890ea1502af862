"""Global planning on the singular map (paper, section 4): joint-space and Cartesian, time-optimal.

*"If a global planning approach is taken, singularity manifolds are present as virtual obstacles
constraining the configuration space and a suitable planner can guide the robot around them."*

* :func:`plan_motion` — joint space, OMPL (RRTConnect by default) around obstacles and the map,
  simplified, then TOPP-RA under the speed and acceleration limits (:mod:`.motion`); its options a
  :class:`MotionOptions` (the OMPL search a :class:`OMPLPlanner`).
* :func:`plan_path` — a Cartesian path of E with look-ahead over the redundancy (dynamic
  programming over self-motion samples at stations along the path, then local refinement),
  then TOPP-RA along the path parameter (:mod:`.cartesian`); its options a :class:`PathOptions`.
* :class:`ValidityOptions` — the validity criteria both share (σ floor, the :class:`SingularCriterion`,
  map distance, clearance): ``MotionOptions(validity=…)``, ``PathOptions(validity=…)``, and
  :meth:`ValidityChecker.from_options`.
* :class:`Trajectory` — their result: samples at the control rate, ``fraction``, ``status`` (a
  :class:`PlanStatus`), ``reason`` and ``message`` in words;
  a :class:`~pnskit.control.reference.Reference` the :class:`~pnskit.control.Planner` tracks
  with PNS, which ``MujocoPlant`` executes (:mod:`.trajectory`).
* Starts and goals on the map or inside the clearance margin are left (reached) along a short
  straight escape of ≤ ``escape_radius`` on which σ_min/σ_max rises (falls) monotonically (:mod:`.escape`).
* :class:`ValidityChecker` — joint limits, collisions (:mod:`pnskit.collision`), the map (:mod:`.validity`);
  compiled for arms made of spheres (:mod:`.sphere_model`); its separation proof uses det J's sign and the
  arm's joint walls, joint values where σ_min = 0 whatever the other joints (:mod:`.joint_walls`).
* :func:`load_scene` — a MoveIt planning-scene file as obstacles (:mod:`.scene`).

Needs the optional extra ``pnskit[plan]`` (``ompl``, ``toppra``); importing this package without
it raises an ``ImportError`` naming the extra.
"""

from __future__ import annotations

from ._extras import require_plan_extra

require_plan_extra()

from ..collision import CollisionModel, Obstacle  # noqa: E402
from .escape import DEFAULT_ESCAPE_RADIUS, Escape  # noqa: E402
from .motion import PLANNERS, MotionOptions, OMPLPlanner, plan_motion  # noqa: E402
from .timing import TimingError, time_optimal  # noqa: E402
from .trajectory import PlanStatus, Trajectory  # noqa: E402
from .validity import (  # noqa: E402
    MOTION_RESOLUTION,
    RATIO_MARGIN,
    SingularCriterion,
    ValidityChecker,
    ValidityOptions,
)

__all__ = ["CollisionModel", "DEFAULT_ESCAPE_RADIUS", "Escape", "MOTION_RESOLUTION", "MotionOptions", "Obstacle",
           "OMPLPlanner", "PLANNERS", "PlanStatus", "RATIO_MARGIN", "SingularCriterion", "TimingError", "Trajectory",
           "ValidityChecker", "ValidityOptions", "plan_motion", "time_optimal"]

# Cartesian planning and scene files are loaded on first use (PEP 562): plan_motion needs neither.
from typing import TYPE_CHECKING  # noqa: E402

from .._lazy import lazy_exports  # noqa: E402

if TYPE_CHECKING:
    from .cartesian import PathOptions, plan_path
    from .path import CartesianPath
    from .scene import Scene, load_scene

#: Public name → the module that defines it (relative to this package).
_LAZY = {"PathOptions": ".cartesian", "plan_path": ".cartesian", "CartesianPath": ".path", "Scene": ".scene",
         "load_scene": ".scene"}

__all__ += ["CartesianPath", "PathOptions", "plan_path"]
__all__ += ["Scene", "load_scene"]

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
