"""Planned trajectories in meshcat: the obstacles, the path of E, the nearness to the map.

:func:`show_plan` draws, in an :class:`~pnskit.viewer.ArmViewer`,

* the obstacles of the plan (``obstacles/<name>``; box, sphere, cylinder, mesh, translucent);
* for a Cartesian plan, the *requested* path of E (``requested``: a thin line through the
  samples' target positions), and the planned path of E coloured by the nearness to the
  singular map along the way (``path``: red on it → amber → green at or beyond ``scale``), by
  default σ_min/σ_max of J (green from 0.05) — the quantity the planners keep ≥ 5·10⁻³;
* the arm replaying the plan (meshcat's animation controls), marker at E coloured alike.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..collision import Obstacle
from ..errors import InputError
from .arm_viewer import ArmViewer
from .nearness import sigma_ratio

__all__ = ["draw_obstacles", "show_plan"]


def _geometry(ob: Obstacle):
    import meshcat.geometry as mg

    if ob.kind == "box":
        return mg.Box(list(ob.size)), np.eye(4)
    if ob.kind == "sphere":
        return mg.Sphere(ob.size[0]), np.eye(4)
    if ob.kind == "cylinder":
        # three.js cylinders run along their local y; coal's along z
        turn = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
        return mg.Cylinder(ob.size[1], ob.size[0]), turn
    if ob.kind == "mesh":
        assert ob.vertices is not None and ob.triangles is not None
        return mg.TriangularMeshGeometry(ob.vertices * np.asarray(ob.size), ob.triangles), np.eye(4)
    raise InputError(f"unknown obstacle kind {ob.kind!r}")


def draw_obstacles(viewer: ArmViewer, obstacles: Iterable[Obstacle], colour: int = 0x7F8FA6,
                   opacity: float = 0.55) -> None:
    """Draw ``obstacles`` under ``obstacles/<name>`` (replacing what was there)."""
    import meshcat.geometry as mg

    node = viewer.root["obstacles"]
    node.delete()
    for i, ob in enumerate(obstacles):
        if not isinstance(ob, Obstacle):
            raise InputError(f"obstacles[{i}] is a {type(ob).__name__}, not a pnskit Obstacle")
        geometry, local = _geometry(ob)
        child = node[ob.name or f"obstacle_{i}"]
        child.set_object(geometry, mg.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1))
        child.set_transform(ob.placement.homogeneous @ local)


def show_plan(viewer: ArmViewer, trajectory, obstacles: Iterable[Obstacle] | None = None, *,
              nearness: np.ndarray | None = None, scale: float = 0.05, max_frames: int = 300,
              play: bool = True):
    """Replay a :class:`~pnskit.plan.Trajectory` with its obstacles and requested path (module doc).

    Args:
        viewer: the viewer of the trajectory's arm.
        trajectory: a planned trajectory (``t``, ``q``, ``target_position``, ``obstacles``).
        obstacles: default the trajectory's own.
        nearness: (N,) per sample, small = near the map (default σ_min/σ_max of J).
        scale: nearness shown fully green [same unit].
        max_frames, play: as for :meth:`ArmViewer.replay`.

    Returns:
        The replayed viewer trajectory (validated ``t``, ``q``).
    """
    q = np.asarray(trajectory.q, dtype=float)
    if q.ndim != 2 or q.shape[1] != viewer.arm.nq:
        raise InputError(f"the trajectory's q must be (N, {viewer.arm.nq}), got {q.shape}")
    draw_obstacles(viewer, trajectory.obstacles if obstacles is None else obstacles)
    values = sigma_ratio(viewer.arm, q) if nearness is None else np.asarray(nearness, dtype=float)
    target = getattr(trajectory, "target_position", None)
    if target is not None and len(target) >= 2:
        viewer.draw_path(np.asarray(target), name="requested", colour=0x303030, point_size=0.004)
    saved = viewer.distance_scale
    viewer.distance_scale = float(scale)
    try:
        if len(q) < 2:
            viewer.display(q[0], float(values[0]))
            return None
        return viewer.replay(trajectory.t, q, distance=values, max_frames=max_frames, play=play)
    finally:
        viewer.distance_scale = saved
