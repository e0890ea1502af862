"""The arm in meshcat (Pinocchio's ``MeshcatVisualizer``): poses, replays, gallery, HTML export.

Scene layout (meshcat paths under ``/meshcat/<root>``)::

    arm/visuals/…        the URDF's visual primitives, placed by Pinocchio
    marker               sphere at the end frame E, coloured by nearness
    ellipsoid            manipulability ellipsoid at E (translational J Jᵀ)
    path                 polyline of E along a replay
    ghost/visuals/…      a second, translucent arm replaying another run
                         (e.g. the kinematic plan beside its simulated execution)
    ghost_path           polyline of the ghost's E
    gallery/<label>/…    one arm per singular manifold, side by side

The root node is translated by ``-centre`` so that meshcat's orbit camera
(which looks at the world origin) is centred on the arm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..arm import Arm
from ..errors import InputError, InputTypeError
from ..robots import visual_model as robot_visual_model
from ..validation import as_count, as_flag, as_real, as_vector
from .ellipsoid import ellipsoid_transform, translational_ellipsoid
from .nearness import manifold_distance, nearness_colours
from .playback import Trajectory, as_trajectory
from .scene import OfflineWindow, html_from_static, standalone_html

__all__ = ["ArmViewer"]


def _quaternion_xyzw(R: np.ndarray) -> list[float]:
    import pinocchio as pin

    c = pin.Quaternion(R).coeffs()  # x, y, z, w
    return [float(x) for x in c]


def _plane_class():
    import meshcat.geometry as mg

    class Plane(mg.Geometry):
        """three.js PlaneGeometry (x–y plane, normal +z); meshcat-python 0.3.2 has none."""

        def __init__(self, width: float, height: float) -> None:
            super().__init__()
            self.width, self.height = float(width), float(height)

        def lower(self, object_data):
            return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width,
                    "height": self.height, "widthSegments": 1, "heightSegments": 1}

    return Plane


def _Plane(width: float, height: float):
    return _plane_class()(width, height)


class ArmViewer:
    """Meshcat viewer of an :class:`pnskit.Arm`.

    Args:
        arm: the arm; its URDF (``arm.source``) provides the visual model
            unless ``visual_model`` is given.
        zmq_url: connect to a running meshcat server (``meshcat-server``);
            ``None`` with ``serve=True`` starts one on 127.0.0.1 (a child process).
        serve: ``False`` records the scene in-process with no server
            (:class:`OfflineWindow`); the scene can still be exported.
        visual_model: a ``pinocchio.GeometryModel`` to show instead of the URDF's.
        root: meshcat node holding the whole scene.
        centre: world point [m] placed at the camera's orbit centre
            (default: mid-height of the arm at its neutral pose).
        ellipsoid_scale: display length [m] per unit of ellipsoid semi-axis
            [m/s per unit joint speed].
        distance_scale: nearness at and beyond which the marker is green
            (default 0.5 rad, for :func:`manifold_distance` values).
    """

    #: The parts :meth:`show` can show or hide (besides the paths :meth:`draw_path` drew).
    PARTS = frozenset({"arm", "marker", "ellipsoid", "path", "ghost", "ghost_path", "gallery", "obstacles"})

    def __init__(
        self,
        arm,
        zmq_url: str | None = None,
        *,
        serve: bool = True,
        visual_model=None,
        root: str = "pnskit",
        centre: Sequence[float] | None = None,
        ellipsoid_scale: float = 0.25,
        distance_scale: float = 0.5,
    ) -> None:
        import meshcat
        import pinocchio as pin
        from pinocchio.visualize import MeshcatVisualizer

        from ..collision import urdf_package_dirs

        if not isinstance(arm, Arm):
            raise InputTypeError(f"arm must be a pnskit Arm (pnskit.load_arm, load_robot), got {type(arm).__name__}")
        for name, value in (("ellipsoid_scale", ellipsoid_scale), ("distance_scale", distance_scale)):
            as_real(value, name, 0.0, low_open=True)
        if not isinstance(root, str) or not root or "/" in root:
            raise InputError(f"root must be a non-empty scene-tree name without '/', got {root!r}")
        if visual_model is not None and not isinstance(visual_model, pin.GeometryModel):
            raise InputTypeError(f"visual_model must be a pinocchio.GeometryModel, got {type(visual_model).__name__}")
        self.arm = arm
        serve = as_flag(serve, "serve")
        if visual_model is None:
            visual_model = robot_visual_model(arm)  # a load_robot arm: example-robot-data's geometry
        if visual_model is None:
            if not arm.source or not Path(arm.source).is_file():
                raise InputError(f"this arm has no URDF file to read its visuals from (source {arm.source!r}); "
                                 "pass visual_model=pinocchio.GeometryModel")
            visual_model = pin.buildGeomFromUrdf(arm.model, arm.source, pin.GeometryType.VISUAL,
                                                 package_dirs=urdf_package_dirs(arm.source))
        self.visual_model = visual_model
        self.ellipsoid_scale = float(ellipsoid_scale)
        self.distance_scale = float(distance_scale)
        if serve or zmq_url is not None:
            self.vis = meshcat.Visualizer(zmq_url=zmq_url)
        else:
            self.vis = meshcat.Visualizer(window=OfflineWindow())
        self.root = self.vis[root]
        self._robots: dict[str, MeshcatVisualizer] = {}
        self._drawn: set[str] = set()
        self.robot = self._add_robot("arm", self.root)
        q0 = arm.neutral()
        if centre is None:
            p = arm.position(q0)
            centre = [0.0, 0.0, 0.5 * float(p[2])]
        self.centre = as_vector(centre, 3, "centre")
        T = np.eye(4)
        T[:3, 3] = -self.centre
        self.root.set_transform(T)
        self.vis["/Grid"].set_transform(T)  # keep meshcat's floor grid at z = 0 of the arm
        self.vis["/Axes"].set_property("visible", False)
        self.set_camera(position=self.centre + np.array([1.7, -2.1, 0.9]))
        self._add_markers()
        self.display(q0)

    # ----------------------------------------------------------------- setup
    def _add_robot(self, name: str, parent, colour=None):
        from pinocchio.visualize import MeshcatVisualizer

        robot = MeshcatVisualizer(self.arm.model, visual_model=self.visual_model, collision_model=None)
        robot.initViewer(viewer=parent)
        robot.loadViewerModel(rootNodeName=name, visual_color=colour)
        self._robots[name] = robot
        return robot

    def _add_markers(self) -> None:
        import meshcat.geometry as mg

        self.root["marker"].set_object(mg.Sphere(0.035), mg.MeshLambertMaterial(color=0x26B340))
        self.root["ellipsoid"].set_object(
            mg.Sphere(1.0), mg.MeshLambertMaterial(color=0x4A90D9, opacity=0.35, transparent=True)
        )

    @property
    def url(self) -> str | None:
        """Web URL of the live meshcat server (``None`` offline)."""
        return self.vis.window.web_url

    @property
    def offline(self) -> bool:
        return isinstance(self.vis.window, OfflineWindow)

    def set_camera(self, position: Sequence[float]) -> None:
        """Put meshcat's default camera at a world ``position`` [m] relative to the scene centre.

        The camera orbits the world origin, where the scene's ``centre`` sits;
        meshcat's camera node is y-up, so world (x, y, z) is set as (x, z, −y).
        """
        p = as_vector(position, 3, "position") - self.centre
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [p[0], p[2], -p[1]])

    def show(self, name: str, visible: bool = True) -> None:
        """Show or hide a part of the scene: ``arm``, ``marker``, ``ellipsoid``, ``path``,
        ``ghost``, ``ghost_path``, ``gallery``, ``obstacles`` or a path drawn by
        :meth:`draw_path` under its name.

        Raises:
            InputError: ``name`` is no part of the scene, or ``visible`` is not a bool.
        """
        visible = as_flag(visible, "visible")
        parts = self.PARTS | self._drawn
        if not isinstance(name, str) or name not in parts:
            raise InputError(f"no part {name!r} in the scene; the parts are {', '.join(sorted(parts))}")
        self.root[name].set_property("visible", visible)

    # --------------------------------------------------------------- drawing
    def display(self, q, distance: float | None = None) -> None:
        """Show the arm at ``q`` with the ellipsoid and the marker at E.

        Args:
            q: (nq,) configuration.
            distance: nearness to the singular map (small = near); default
                :func:`manifold_distance` over the complete map (or Table 1)
                when the arm has its joints, else σ_min/σ_max.
        """
        q = self.arm.check_q(q)
        if distance is not None and not (isinstance(distance, (float, np.floating)) and distance == np.inf):
            distance = as_real(distance, "distance", 0.0)  # inf is a map's "no family"
        self.robot.display(q)
        T_ell, rgb = self._markers_at(q, distance)
        self.root["ellipsoid"].set_transform(T_ell)
        T = np.eye(4)
        T[:3, 3] = T_ell[:3, 3]
        self.root["marker"].set_transform(T)
        self.root["marker"].set_property("color", [*map(float, rgb), 1.0])

    def _markers_at(self, q: np.ndarray, distance: float | None):
        fid = self.arm.frame_id(self.arm.end_frame)
        J = self.arm.frame_jacobian(q, fid)
        p = self.arm.position(q)
        ell = translational_ellipsoid(J, p)
        if distance is None:
            distance = self._default_distance(q[None, :])[0]
        rgb = nearness_colours(np.array([distance], dtype=float), self.distance_scale)[0]
        return ellipsoid_transform(ell, self.ellipsoid_scale), rgb

    def _default_distance(self, Q: np.ndarray) -> np.ndarray:
        """Distance to the singular map (:func:`manifold_distance`) for the bundled arm,
        else σ_min/σ_max (an arm the map was not built for)."""
        from .nearness import default_manifolds, sigma_ratio

        try:
            manifolds = default_manifolds()
        except Exception:  # noqa: BLE001 - the map is optional for the viewer
            manifolds = ()
        if manifolds and tuple(manifolds[0].joint_names) == tuple(self.arm.joint_names):
            return manifold_distance(Q, manifolds)[0]
        return sigma_ratio(self.arm, Q)

    def draw_path(self, points, name: str = "path", colour: int = 0x303030, colours=None,
                  point_size: float = 0.02) -> None:
        """Polyline through world ``points`` (N, 3) [m], plus a dot per sample.

        Args:
            colours: (N, 3) RGB in [0, 1] for the dots (e.g. :func:`nearness_colours`
                of the samples); default all ``colour``.
            point_size: dot size [m].
        """
        import meshcat.geometry as mg

        from ..validation import as_matrix

        P = as_matrix(points, 3, "points")
        if len(P) < 2:
            raise InputError("a path needs at least 2 points")
        colour = as_count(colour, "colour (0xRRGGBB)", 0, 0xFFFFFF)  # -1 and 2**40 were masked, "red" a TypeError
        point_size = as_real(point_size, "point_size [m]", 0.0, low_open=True)
        if colours is None:
            rgb = np.array([(colour >> 16) & 255, (colour >> 8) & 255, colour & 255]) / 255.0
            colours = np.tile(rgb, (len(P), 1))
        C = as_matrix(colours, 3, "colours")
        if len(C) != len(P):
            raise InputError(f"colours must have one row per point ({len(P)}), got {len(C)}")
        if ((C < 0) | (C > 1)).any():
            raise InputError("colours must be RGB in [0, 1]")
        if not isinstance(name, str) or not name or "/" in name:
            raise InputError(f"a path's name must be a non-empty string without '/', got {name!r}")
        if name in self.PARTS - {"path", "ghost_path"}:  # under "marker" it moved with E's transform
            raise InputError(f"a path cannot be named {name!r}: the scene's part of that name is not a path")
        self._drawn.add(name)
        node = self.root[name]
        node["line"].set_object(mg.Line(mg.PointsGeometry(P.T.astype(np.float32)),
                                        mg.LineBasicMaterial(color=colour)))
        node["dots"].set_object(mg.Points(mg.PointsGeometry(P.T.astype(np.float32), C.T.astype(np.float32)),
                                          mg.PointsMaterial(size=point_size)))

    # ---------------------------------------------------------------- replay
    def replay(
        self,
        t,
        q=None,
        *,
        distance=None,
        singular_values=None,
        ellipsoid: bool = True,
        path: bool = True,
        max_frames: int = 300,
        play: bool = True,
        repetitions: int = 1,
        ghost=None,
        ghost_colour: Sequence[float] = (0.55, 0.6, 0.7, 0.35),
    ) -> Trajectory:
        """Animate a trajectory with meshcat's animation controls.

        Args:
            t: (N,) times [s] or a log with ``t``, ``q`` and optionally
                ``distance``/``singular_values`` (e.g. the planner's Log).
            q: (N, nq) configurations when ``t`` is an array.
            distance: (N,) nearness (small = near) colouring the marker at E;
                default the log's ``distance``, else :func:`manifold_distance`.
            ellipsoid: animate the manipulability ellipsoid at E.
            path: draw the path of E (all samples).
            max_frames: keyframes kept (uniform subsample, last sample kept);
                playback time equals the log's time.
            play, repetitions: passed to meshcat.
            ghost: a second run shown by a translucent arm in the same animation,
                each at its own times: a log (``t``, ``q``), a mapping with those
                keys, a :class:`Trajectory` or a ``(t, q)`` tuple — e.g. ``viewer.replay(simulated_log,
                ghost=kinematic_log)`` shows a simulated execution with its plan
                as the ghost. Its E path is drawn as ``ghost_path`` when ``path``.
                ``None`` hides the ghost of an earlier replay.
            ghost_colour: RGBA in [0, 1] of the ghost (alpha < 1: translucent).

        Returns:
            The validated :class:`Trajectory` (of the main run).
        """
        from meshcat.animation import Animation

        traj = as_trajectory(t, q, nq=self.arm.nq, distance=distance, singular_values=singular_values)
        max_frames = as_count(max_frames, "max_frames", 1)
        repetitions = as_count(repetitions, "repetitions", 1)
        ellipsoid, path, play = (as_flag(v, k) for k, v in (("ellipsoid", ellipsoid), ("path", path), ("play", play)))
        ghost_traj = None
        if ghost is not None:
            if isinstance(ghost, tuple):
                if len(ghost) != 2:
                    raise InputError(f"a ghost tuple must be (t, q), got {len(ghost)} items")
                ghost_traj = as_trajectory(ghost[0], ghost[1], nq=self.arm.nq)
            else:
                ghost_traj = as_trajectory(ghost, nq=self.arm.nq)
        rgba = as_vector(ghost_colour, 4, "ghost_colour")
        if ((rgba < 0) | (rgba > 1)).any():
            raise InputError(f"ghost_colour must be RGBA in [0, 1], got {rgba.tolist()}")
        N = len(traj)
        idx = np.unique(np.linspace(0, N - 1, min(N, max_frames)).round().astype(int))
        dist = traj.distance if traj.distance is not None else self._default_distance(traj.q)
        fps = 30.0
        anim = Animation(default_framerate=fps)
        if path and N >= 2:
            E = np.array([self.arm.position(qi) for qi in traj.q])
            self.draw_path(E, colours=nearness_colours(dist, self.distance_scale))
        self.show("ellipsoid", ellipsoid)
        robot = self.robot
        real_viewer = robot.viewer
        try:
            for i in idx:
                frame = float((traj.t[i] - traj.t[0]) * fps)
                with anim.at_frame(self.root, frame) as f:
                    robot.viewer = f
                    robot.display(traj.q[i])
                    T_ell, rgb = self._markers_at(traj.q[i], float(dist[i]))
                    T = np.eye(4)
                    T[:3, 3] = T_ell[:3, 3]
                    f["marker"].set_transform(T)
                    f["marker"]["<object>"].set_property("material.color", "color", [float(c) for c in rgb])
                    if ellipsoid:
                        e = f["ellipsoid"]
                        axes_scaled = T_ell[:3, :3]
                        radii = np.linalg.norm(axes_scaled, axis=0)
                        e.set_property("position", "vector3", [float(x) for x in T_ell[:3, 3]])
                        e.set_property("quaternion", "quaternion", _quaternion_xyzw(axes_scaled / radii))
                        e.set_property("scale", "vector3", [float(x) for x in radii])
        finally:
            robot.viewer = real_viewer
        self._replay_ghost(anim, ghost_traj, rgba, max_frames, fps, path)
        self.display(traj.q[0], float(dist[0]))
        self.vis.set_animation(anim, play=play, repetitions=repetitions)
        return traj

    def _replay_ghost(self, anim, traj: Trajectory | None, colour, max_frames: int, fps: float, path: bool) -> None:
        """Keyframes of the translucent ghost arm (hidden when ``traj`` is None)."""
        if traj is None:
            if "ghost" in self._robots:
                self.show("ghost", False)
                self.show("ghost_path", False)
            return
        key = "ghost"
        ghost = self._robots.get(key)
        rgba = [float(c) for c in colour]
        if ghost is None or getattr(ghost, "_pnskit_colour", None) != rgba:
            self.root[key].delete()
            ghost = self._add_robot(key, self.root, colour=rgba)
            ghost._pnskit_colour = rgba
        self.show(key, True)
        N = len(traj)
        if path and N >= 2:
            E = np.array([self.arm.position(qi) for qi in traj.q])
            rgb = int(round(rgba[0] * 255)) << 16 | int(round(rgba[1] * 255)) << 8 | int(round(rgba[2] * 255))
            self.draw_path(E, name="ghost_path", colour=rgb)
            self.show("ghost_path", True)
        else:
            self.show("ghost_path", False)
        idx = np.unique(np.linspace(0, N - 1, min(N, max_frames)).round().astype(int))
        real_viewer = ghost.viewer
        try:
            for i in idx:
                with anim.at_frame(self.root, float((traj.t[i] - traj.t[0]) * fps)) as f:
                    ghost.viewer = f
                    ghost.display(traj.q[i])
        finally:
            ghost.viewer = real_viewer
        ghost.display(traj.q[0])

    # --------------------------------------------------------------- gallery
    def show_gallery(self, entries=None, spacing: float = 1.5, columns: int = 5,
                     row_height: float | None = None, labels: bool = True) -> list:
        """Draw one arm per singular configuration in a grid (rows stacked upwards), with labels.

        Args:
            entries: :class:`~pnskit.viewer.gallery.GalleryEntry` list (default
                :func:`~pnskit.viewer.gallery.singular_gallery`: Table 1 + COMPLETE).
            spacing: distance between neighbouring arms along x [m].
            columns: arms per row; further rows are drawn above.
            row_height: vertical distance between rows [m] (default: tallest arm + 0.6 m).
            labels: draw each label above its arm.

        The main arm, marker and ellipsoid are hidden; the camera is moved to
        see the whole grid.
        """
        from .gallery import singular_gallery

        entries = singular_gallery() if entries is None else list(entries)
        if not entries:
            raise InputError("the gallery has no entries")
        if columns < 1:
            raise InputError(f"columns must be ≥ 1, got {columns}")
        for name in ("arm", "marker", "ellipsoid", "path", "ghost", "ghost_path"):
            self.show(name, False)
        gal = self.root["gallery"]
        n = len(entries)
        ncol = min(columns, n)
        nrow = math.ceil(n / ncol)
        top = max(float(self.arm.position(self.arm.check_q(e.q))[2]) for e in entries)
        row_height = top + 0.55 if row_height is None else float(row_height)
        width = spacing * (ncol - 1)
        for k, e in enumerate(entries):
            row, col = divmod(k, ncol)
            node = gal[e.label]
            T = np.eye(4)
            T[0, 3] = col * spacing - width / 2 + self.centre[0]
            T[2, 3] = (nrow - 1 - row) * row_height
            node.set_transform(T)
            key = f"gallery/{e.label}"
            robot = self._robots.get(key) or self._add_robot("robot", node)
            self._robots[key] = robot
            robot.display(self.arm.check_q(e.q))
            if labels:
                self._label(node["label"], e.label, height=-0.22, size=0.6)
        # Frame the grid: middle of the content on the orbit centre (fov 75°, aspect ≈ 1.6).
        self.vis["/Grid"].set_property("visible", False)  # rows float above each other
        mid = np.array([self.centre[0], 0.0, 0.5 * ((nrow - 1) * row_height + top) - 0.1])
        T = np.eye(4)
        T[:3, 3] = -mid
        self.root.set_transform(T)
        self.vis["/Grid"].set_transform(T)
        half_w = 0.5 * (width + spacing)
        half_h = 0.5 * ((nrow - 1) * row_height + top) + 0.6
        d = 1.12 * max(half_h / math.tan(math.radians(37.5)), half_w / (1.5 * math.tan(math.radians(37.5))))
        az = math.radians(8.0)  # slightly from the side, so arms pointing at the camera (L3) read in depth
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [d * math.sin(az), 0.1 * half_h, d * math.cos(az)])
        return entries

    def _label(self, node, text: str, height: float, size: float = 0.8) -> None:
        import meshcat.geometry as mg

        texture = mg.GenericTexture({"type": "_text", "text": text, "font_size": 96, "font_face": "sans-serif"})
        material = mg.MeshBasicMaterial(map=texture, transparent=True, side=2)
        node.set_object(_Plane(size, size), material)
        T = np.eye(4)
        T[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]  # plane's +z normal → −y (the camera)
        T[2, 3] = height
        node.set_transform(T)

    # ---------------------------------------------------------------- export
    def html(self, title: str = "pnskit") -> str:
        """The scene as one self-contained HTML page (viewer JS inlined, no server, no network)."""
        if self.offline:
            return standalone_html(self.vis.window.commands(), title=title)
        return html_from_static(self.vis.static_html(), title=title)

    def export_html(self, path, title: str | None = None) -> Path:
        """Write :meth:`html` to ``path`` (parents created); returns the path.

        Raises:
            InputError: ``path`` is not a str or a Path, is a directory or cannot be written there (the
                OS's reason named), or ``title`` is not a str.
        """
        if not isinstance(path, (str, Path)):
            raise InputTypeError(f"path must be a str or a Path, got {type(path).__name__}")
        if title is not None and not isinstance(title, str):
            raise InputTypeError(f"title must be a str, got {type(title).__name__}")
        path = Path(path)
        if path.is_dir():
            raise InputError(f"{path} is a directory: export_html writes one .html file")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(self.html(title or path.stem), encoding="utf-8")
        except OSError as exc:  # a parent that is a file, a read-only place
            raise InputError(f"cannot write {path}: {exc.strerror or exc}") from None
        return path

    def serve_forever(self, poll: float = 0.5) -> None:
        """Keep the live server up until Ctrl-C (for ``pnskit demo --serve``); then close it."""
        import time

        if self.offline:
            raise RuntimeError("this viewer has no server (serve=False)")
        try:
            while self.vis.window.server_proc is None or self.vis.window.server_proc.poll() is None:
                time.sleep(poll)
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def close(self) -> None:
        """Stop the meshcat server this viewer started (if any)."""
        proc = getattr(self.vis.window, "server_proc", None)
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except Exception:  # noqa: BLE001
                proc.kill()
        self.vis.window.server_proc = None

    def __enter__(self) -> ArmViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
