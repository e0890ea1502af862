"""MoveIt planning-scene files as pnskit obstacles: :func:`load_scene`.

Users who come from MoveIt keep their scenes as planning-scene YAML (``moveit_msgs/PlanningScene``
written out as YAML, as MotionBenchMaker and robowflex do) and their arms as URDF + SRDF
(:func:`pnskit.load_arm` and the SRDF beside the URDF, read by :class:`~pnskit.collision.CollisionModel`).
One call turns a scene into :class:`~pnskit.collision.Obstacle` objects in the world frame:

* ``world.collision_objects[*]``: ``primitives`` (``BOX`` = 1, ``SPHERE`` = 2, ``CYLINDER`` = 3, by
  number or name) at ``primitive_poses``, ``meshes`` (``vertices`` and ``triangles``) at ``mesh_poses``,
  both relative to the object's ``pose`` (identity if absent) in ``header.frame_id``. MoveIt's
  dimensions: a box's edge lengths (x, y, z), a sphere's ``[radius]``, a cylinder's
  ``[height, radius]`` along its local z. A pose is ``position`` (x, y, z) [m] and ``orientation``
  (quaternion x, y, z, w; normalised), each a mapping or a list.
* frames: ``world`` (also ``/world`` and an empty ``frame_id``), the entries of the scene's
  ``fixed_frame_transforms`` (chained from the world), and any given by ``frames=``.
* ``allowed_collision_matrix``: the pairs whose entry is ``true`` become :attr:`Scene.allowed`
  (pass them to :class:`~pnskit.collision.CollisionModel` as ``allowed_pairs``; pairs of two arm links).
* the MotionBenchMaker problem layout of ``benchmarks/data/mbm`` (a mapping with ``obstacles``:
  ``{type, dims, position, quat_xyzw}``, the same conventions) is read too.

Not supported, and refused with an :class:`~pnskit.errors.InputError` naming the element: cones,
planes, octomaps, objects attached to the robot (``robot_state.attached_collision_objects``), a
``frame_id`` that is neither the world nor a known fixed frame, an ``operation`` other than ADD,
``default_entry_values`` that allow collisions, and allowed-collision entries between an obstacle
and anything (pnskit checks every obstacle against every moving body).
"""

from __future__ import annotations

import gzip
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..collision import Obstacle
from ..errors import InputError, InputTypeError

__all__ = ["Scene", "load_scene", "WORLD_FRAMES"]

#: ``frame_id`` values that name the world frame.
WORLD_FRAMES = ("world", "/world", "")
_PRIMITIVES = {1: "box", 2: "sphere", 3: "cylinder", 4: "cone"}
_ADD = (0, "ADD", "add", None)


@dataclass(frozen=True)
class Scene:
    """A planning scene read by :func:`load_scene`.

    Attributes:
        name: the scene's ``name`` (or the file's stem).
        obstacles: every collision object's shapes, world frame, named ``id`` (``id/k`` for the
            k-th shape of an object with several).
        allowed: pairs whose collision the scene's allowed-collision matrix allows.
    """

    name: str
    obstacles: tuple[Obstacle, ...]
    allowed: tuple[tuple[str, str], ...] = ()

    def __len__(self) -> int:
        return len(self.obstacles)

    def __iter__(self):
        return iter(self.obstacles)


def load_scene(source: str | Path | Mapping, *, frames: Mapping[str, pin.SE3] | None = None) -> Scene:
    """Read a MoveIt planning scene (YAML or JSON file, or the parsed mapping) into a :class:`Scene`.

    Args:
        source: a ``.yaml``/``.yml``/``.json``/``.json.gz`` file, or a mapping (module doc).
        frames: extra fixed frames by name (their world placement), for ``header.frame_id``.

    Raises:
        InputError: the file is missing or unreadable, or an element is malformed or not supported
            (the message names it, e.g. ``world.collision_objects[2].primitives[0]``).
    """
    name = ""
    if isinstance(source, Mapping):
        data: object = source
    else:
        if not isinstance(source, (str, Path)):
            raise InputError(f"a planning scene is a path or a mapping (PlanningScene fields), got "
                             f"{type(source).__name__}")
        path = Path(source)
        data, name = _read(path), path.name.split(".")[0]
    if not isinstance(data, Mapping):
        raise InputError(f"a planning scene must be a mapping (PlanningScene fields), got {type(data).__name__}")
    if frames is not None and not isinstance(frames, Mapping):
        raise InputTypeError(f"frames must be a mapping of frame names to pinocchio.SE3 placements, got "
                             f"{type(frames).__name__}")
    name = str(data.get("name") or name or "scene")
    if "obstacles" in data and "world" not in data:
        listed = tuple(_mbm_obstacle(o, f"obstacles[{i}]") for i, o in enumerate(_list(data, "obstacles")))
        _check_unique([o.name for o in listed], "obstacles")
        return Scene(name, listed)
    known = _frames(data, frames)
    state = data.get("robot_state")
    if isinstance(state, Mapping) and state.get("attached_collision_objects"):
        raise InputError("robot_state.attached_collision_objects: objects attached to the robot are not supported")
    world = data.get("world") or {}
    if not isinstance(world, Mapping):
        raise InputError(f"world must be a mapping, got {type(world).__name__}")
    if world.get("octomap") and _octomap_has_data(world["octomap"]):
        raise InputError("world.octomap: octomaps are not supported (give the obstacles as shapes or meshes)")
    obstacles: list[Obstacle] = []
    for i, obj in enumerate(_list(world, "collision_objects")):
        obstacles.extend(_collision_object(obj, f"world.collision_objects[{i}]", known))
    names = [o.name for o in obstacles]
    _check_unique(names, "world.collision_objects")
    allowed = _allowed(data.get("allowed_collision_matrix"), set(names))
    return Scene(name, tuple(obstacles), allowed)


def _check_unique(names: list[str], where: str) -> None:
    """An obstacle's id names it in the collision pairs and the allowed-collision matrix: one each."""
    seen: set[str] = set()
    for n in names:
        if n and n in seen:  # an obstacle without an id is named by its index later (CollisionChecker)
            raise InputError(f"{where}: duplicate id {n!r}")
        seen.add(n)


# ------------------------------------------------------------------ reading
def _read(path: Path) -> object:
    if not path.is_file():
        raise InputError(f"planning-scene file not found: {path}")
    suffixes = "".join(path.suffixes[-2:]).lower()
    try:
        if suffixes.endswith(".json.gz"):
            with gzip.open(path, "rt") as fh:
                return json.load(fh)
        text = path.read_text()
        if path.suffix.lower() == ".json":
            return json.loads(text)
        if path.suffix.lower() in (".yaml", ".yml"):
            import yaml  # type: ignore[import-untyped]  # a dependency of dask, hence always installed

            return yaml.safe_load(text)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, EOFError) as exc:
        raise InputError(f"cannot read planning scene {path}: {exc}") from None
    except Exception as exc:  # yaml.YAMLError (yaml imported lazily)
        raise InputError(f"cannot parse planning scene {path}: {exc}") from None
    if path.suffix.lower() == ".scene":
        raise InputError(f"{path}: MoveIt's text .scene format is not supported; save the scene as YAML")
    raise InputError(f"{path}: unknown planning-scene file type (.yaml, .yml, .json, .json.gz)")


def _list(d: Mapping, key: str) -> list:
    value = d.get(key) or []
    if not isinstance(value, list):
        raise InputError(f"{key} must be a list, got {type(value).__name__}")
    return value


def _octomap_has_data(octomap) -> bool:
    if not isinstance(octomap, Mapping):
        return True
    inner = octomap.get("octomap", octomap)
    return bool(inner.get("data")) if isinstance(inner, Mapping) else True


def _numbers(value, n: int, where: str, keys: str) -> np.ndarray:
    if isinstance(value, Mapping):
        missing = [k for k in keys if k not in value]
        if missing:
            raise InputError(f"{where} lacks {', '.join(missing)}")
        value = [value[k] for k in keys]
    items = value if isinstance(value, (list, tuple)) else [value]
    if any(isinstance(x, (bool, np.bool_)) for x in items):  # YAML's true/false would read as 1 m / 0 m
        raise InputError(f"{where} must be {n} numbers, got {value!r} (true/false is not a number)")
    try:
        out = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{where} must be {n} numbers, got {value!r}") from None
    if out.shape != (n,) or not np.isfinite(out).all():
        raise InputError(f"{where} must be {n} finite numbers, got {value!r}")
    return out


def _rotation(quat_xyzw: np.ndarray, where: str) -> np.ndarray:
    big = float(np.abs(quat_xyzw).max())
    scaled = quat_xyzw / big if big > 0.0 else quat_xyzw  # a norm of 1e300-entries overflows to inf, its unit to 0
    norm = float(np.linalg.norm(scaled)) * big if big > 0.0 else 0.0
    if not norm > 1e-9:
        raise InputError(f"{where} is not a rotation (quaternion of norm {norm:.3g})")
    x, y, z, w = scaled / float(np.linalg.norm(scaled))
    return np.array(pin.Quaternion(w, x, y, z).toRotationMatrix())


def _pose(value, where: str) -> pin.SE3:
    if value is None:
        return pin.SE3.Identity()
    if not isinstance(value, Mapping):
        raise InputError(f"{where} must be a pose (position, orientation), got {value!r}")
    p = _numbers(value.get("position", (0.0, 0.0, 0.0)), 3, f"{where}.position", "xyz")
    q = _numbers(value.get("orientation", (0.0, 0.0, 0.0, 1.0)), 4, f"{where}.orientation", "xyzw")
    return pin.SE3(_rotation(q, f"{where}.orientation"), p)


def _frame_id(obj: Mapping, where: str) -> str:
    """``obj.header.frame_id`` ("" without a header); InputError if the header is not a mapping."""
    header = obj.get("header") or {}
    if not isinstance(header, Mapping):
        raise InputError(f"{where}.header must be a mapping (frame_id), got {header!r}")
    return str(header.get("frame_id", ""))


def _frames(data: Mapping, extra: Mapping[str, pin.SE3] | None) -> dict[str, pin.SE3]:
    known = {f: pin.SE3.Identity() for f in WORLD_FRAMES}
    for name, M in (extra or {}).items():
        if not isinstance(M, pin.SE3):
            raise InputError(f"frames[{name!r}] must be a pinocchio.SE3 (its world placement)")
        known[str(name)] = M
    pending = list(enumerate(_list(data, "fixed_frame_transforms")))
    while pending:  # parents may be listed after their children
        left = []
        for i, t in pending:
            where = f"fixed_frame_transforms[{i}]"
            if not isinstance(t, Mapping) or "child_frame_id" not in t:
                raise InputError(f"{where} needs header.frame_id, child_frame_id and transform")
            parent = _frame_id(t, where)
            if parent not in known:
                left.append((i, t))
                continue
            tf = t.get("transform") or {}
            if not isinstance(tf, Mapping):
                raise InputError(f"{where}.transform must be a mapping (translation, rotation)")
            p = _numbers(tf.get("translation", (0.0, 0.0, 0.0)), 3, f"{where}.transform.translation", "xyz")
            q = _numbers(tf.get("rotation", (0.0, 0.0, 0.0, 1.0)), 4, f"{where}.transform.rotation", "xyzw")
            known.setdefault(str(t["child_frame_id"]), known[parent] * pin.SE3(_rotation(q, where), p))
        if len(left) == len(pending):
            i, t = left[0]
            raise InputError(f"fixed_frame_transforms[{i}]: parent frame "
                             f"{_frame_id(t, f'fixed_frame_transforms[{i}]')!r} is not the world nor a known frame")
        pending = left
    return known


def _shape(kind: str, dims, M: pin.SE3, name: str, where: str) -> Obstacle:
    try:
        if kind == "box":
            return Obstacle.box(dims, M.translation, M.rotation, name)
        if kind == "sphere":
            return Obstacle.sphere(dims[0], M.translation, name)
        return Obstacle.cylinder(dims[1], dims[0], M.translation, M.rotation, name)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


_DIMS = {"box": 3, "sphere": 1, "cylinder": 2}


def _primitive(p, where: str) -> tuple[str, np.ndarray]:
    if not isinstance(p, Mapping) or "type" not in p:
        raise InputError(f"{where} must be a SolidPrimitive (type, dimensions), got {p!r}")
    t = p["type"]
    kind = _PRIMITIVES.get(t) if isinstance(t, int) and not isinstance(t, bool) else str(t).lower()
    if kind not in _DIMS:
        shown = kind if kind == "cone" else repr(t)
        raise InputError(f"{where}: primitive type {shown} is not supported (box, sphere, cylinder)")
    return kind, _numbers(p.get("dimensions"), _DIMS[kind], f"{where}.dimensions", "")


def _collision_object(obj, where: str, frames: dict[str, pin.SE3]) -> list[Obstacle]:
    if not isinstance(obj, Mapping):
        raise InputError(f"{where} must be a CollisionObject mapping, got {type(obj).__name__}")
    oid = str(obj.get("id") or "")
    if not oid:
        raise InputError(f"{where} has no id")
    if obj.get("operation", None) not in _ADD:
        raise InputError(f"{where} ({oid}): operation {obj.get('operation')!r} is not supported (only ADD)")
    if obj.get("planes"):
        raise InputError(f"{where} ({oid}): planes are not supported (use a thin box)")
    frame = _frame_id(obj, where)
    if frame not in frames:
        raise InputError(f"{where} ({oid}): frame_id {frame!r} is neither the world nor a known fixed frame "
                         f"({', '.join(repr(f) for f in frames if f)}); pass frames={{{frame!r}: placement}}")
    base = frames[frame] * _pose(obj.get("pose"), f"{where}.pose")
    shapes: list[tuple[str, pin.SE3, Any]] = []
    prims, prim_poses = _list(obj, "primitives"), _list(obj, "primitive_poses")
    if len(prims) != len(prim_poses):
        raise InputError(f"{where} ({oid}): {len(prims)} primitives but {len(prim_poses)} primitive_poses")
    for k, (p, pose) in enumerate(zip(prims, prim_poses, strict=True)):
        kind, dims = _primitive(p, f"{where}.primitives[{k}]")
        shapes.append((kind, base * _pose(pose, f"{where}.primitive_poses[{k}]"), dims))
    meshes, mesh_poses = _list(obj, "meshes"), _list(obj, "mesh_poses")
    if len(meshes) != len(mesh_poses):
        raise InputError(f"{where} ({oid}): {len(meshes)} meshes but {len(mesh_poses)} mesh_poses")
    for k, (m, pose) in enumerate(zip(meshes, mesh_poses, strict=True)):
        shapes.append(("mesh", base * _pose(pose, f"{where}.mesh_poses[{k}]"), _mesh(m, f"{where}.meshes[{k}]")))
    if not shapes:
        raise InputError(f"{where} ({oid}) has no primitives and no meshes")
    out = []
    for k, (kind, M, body) in enumerate(shapes):
        name = oid if len(shapes) == 1 else f"{oid}/{k}"
        if kind == "mesh":
            V, T = body
            try:
                out.append(Obstacle.mesh(V, T, position=M.translation, rotation=M.rotation, name=name))
            except InputError as exc:
                raise InputError(f"{where} ({oid}): {exc}") from None
        else:
            out.append(_shape(kind, body, M, name, f"{where} ({oid})"))
    return out


def _mesh(m, where: str) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(m, Mapping):
        raise InputError(f"{where} must be a Mesh (vertices, triangles), got {type(m).__name__}")
    V = np.array([_numbers(v, 3, f"{where}.vertices[{i}]", "xyz") for i, v in enumerate(_list(m, "vertices"))])
    tris = []
    for i, t in enumerate(_list(m, "triangles")):
        idx = t.get("vertex_indices") if isinstance(t, Mapping) else t
        if not (isinstance(idx, (list, tuple, np.ndarray)) and all(_is_index(x) for x in idx)):
            raise InputError(f"{where}.triangles[{i}] must be 3 integer vertex indices, got {t!r}")
        tri = [int(x) for x in idx]
        if len(tri) != 3 or not all(0 <= x < len(V) for x in tri):
            raise InputError(f"{where}.triangles[{i}] must be 3 indices of its {len(V)} vertices, got {t!r}")
        tris.append(tri)
    return V.reshape(-1, 3), np.array(tris, dtype=int).reshape(-1, 3)


def _is_index(x) -> bool:
    """An integer (or a float of integral value, as YAML may write it), not a bool and not a string."""
    if isinstance(x, (bool, np.bool_)):
        return False
    if isinstance(x, (int, np.integer)):
        return True
    return isinstance(x, (float, np.floating)) and math.isfinite(x) and float(x).is_integer()


def _mbm_obstacle(o, where: str) -> Obstacle:
    if not isinstance(o, Mapping) or "type" not in o:
        raise InputError(f"{where} must be a mapping with type, dims, position, quat_xyzw; got {o!r}")
    kind = str(o["type"]).lower()
    if kind not in _DIMS:
        raise InputError(f"{where}: obstacle type {o['type']!r} is not supported (box, sphere, cylinder)")
    dims = _numbers(o.get("dims"), _DIMS[kind], f"{where}.dims", "")
    p = _numbers(o.get("position"), 3, f"{where}.position", "xyz")
    q = _numbers(o.get("quat_xyzw", (0.0, 0.0, 0.0, 1.0)), 4, f"{where}.quat_xyzw", "xyzw")
    return _shape(kind, dims, pin.SE3(_rotation(q, f"{where}.quat_xyzw"), p), str(o.get("id", "")), where)


def _allowed(acm, obstacles: set[str]) -> tuple[tuple[str, str], ...]:
    if not acm:
        return ()
    if not isinstance(acm, Mapping):
        raise InputError("allowed_collision_matrix must be a mapping (entry_names, entry_values)")
    defaults = _list(acm, "default_entry_values")
    if not all(isinstance(v, (bool, np.bool_)) for v in defaults):
        raise InputError("allowed_collision_matrix.default_entry_values must be booleans (true/false)")
    if any(defaults):
        raise InputError("allowed_collision_matrix.default_entry_values: default-allowed entries are not supported")
    names = [str(n) for n in _list(acm, "entry_names")]
    rows = _list(acm, "entry_values")
    if len(rows) != len(names):
        raise InputError(f"allowed_collision_matrix: {len(names)} entry_names but {len(rows)} entry_values")
    table = []
    for i, row in enumerate(rows):
        enabled = row.get("enabled") if isinstance(row, Mapping) else row
        if (not isinstance(enabled, Sequence) or isinstance(enabled, str) or len(enabled) != len(names)
                or not all(isinstance(x, (bool, np.bool_)) for x in enabled)):  # "false" would read as True
            raise InputError(f"allowed_collision_matrix.entry_values[{i}].enabled must be {len(names)} booleans "
                             f"(true/false), got {enabled!r:.80}")
        table.append([bool(x) for x in enabled])
    out: list[tuple[str, str]] = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if table[i][j] or table[j][i]:
                a, b = names[i], names[j]
                if a in obstacles or b in obstacles:
                    ob = a if a in obstacles else b
                    raise InputError(f"allowed_collision_matrix allows {a!r}–{b!r}: allowed collisions of an "
                                     f"obstacle ({ob!r}) are not supported")
                out.append((a, b))
    return tuple(out)
