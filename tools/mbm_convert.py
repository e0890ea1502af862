"""Convert a MotionBenchMaker problem archive (as shipped with KavrakiLab/vamp) to pnskit's JSON problem set.

VAMP ships each arm's MotionBenchMaker set as ``resources/<robot>/problems.tar.bz2``: per scene
directory ``problems/<scene>_<robot>/`` a MoveIt planning scene ``sceneNNNN.yaml``
(``moveit_msgs/PlanningScene``: ``world.collision_objects``, each with an optional ``pose``,
``primitives`` and ``primitive_poses``) and a motion plan request ``requestNNNN.yaml``
(``start_state.joint_state`` names/positions, ``goal_constraints[0].joint_constraints``). This tool
writes ``mbm_<robot>.json.gz`` in the schema of ``benchmarks/data/mbm/mbm_panda.json.gz``:

``{"robot", "source", "problems": [{"scene", "index", "joint_names", "q_start", "q_goal",
"obstacles": [{"id", "type": box|cylinder|sphere, "dims", "position", "quat_xyzw"}]}]}``

* ``joint_names``: the goal constraint's joints in the order given (the planning group: Panda
  ``panda_joint1…7``, UR5's six, Fetch ``torso_lift_joint`` + seven arm joints); the same in every
  request of the archive, else an error. ``q_start`` picks them from the full start state (a
  Fetch start also sets wheels, head, bellows and fingers, which the spherized model has fixed).
* Obstacles in the scene's root frame (the robot's root: the world of the Panda and UR5 files,
  ``base_link`` for Fetch — the root link of its URDF): world placement = the object's ``pose``
  (identity if absent) ∘ the primitive's pose, so the UR5 ``table_pick`` scenes, whose objects
  carry a ``pose``, compose both. MoveIt's conventions kept: a box's ``dims`` are its edge lengths,
  a cylinder's ``[height, radius]`` (axis along local z), a sphere's ``[radius]``; quaternions
  ``[x, y, z, w]`` with w ≥ 0. An object with several primitives gives one obstacle per primitive
  (``id/k``); meshes, planes, cones and other frames are refused with the element named.
* ``--urdf`` / ``--srdf``: also copy the robot's spherized URDF with its ``<visual>`` elements removed
  (their meshes are not vendored; collision is spheres only, checked) and its SRDF, as
  ``<robot>_spherized.urdf`` / ``.srdf`` (pnskit finds the SRDF beside the URDF).
* ``--compare FILE.json.gz``: compare the converted problems with an existing set (e.g. the Panda
  archive against the vendored ``mbm_panda.json.gz``) and print the largest differences.

Usage (the archives come from the public KavrakiLab/vamp repository)::

    git -C vamp show HEAD:resources/ur5/problems.tar.bz2 > /tmp/ur5.tar.bz2
    git -C vamp show HEAD:resources/ur5/ur5_spherized.urdf > /tmp/ur5_spherized.urdf
    git -C vamp show HEAD:resources/ur5/ur5.srdf > /tmp/ur5.srdf
    python tools/mbm_convert.py ur5 /tmp/ur5.tar.bz2 --urdf /tmp/ur5_spherized.urdf --srdf /tmp/ur5.srdf
    python tools/mbm_convert.py fetch /tmp/fetch.tar.bz2 --urdf /tmp/fetch_spherized.urdf --srdf /tmp/fetch.srdf
    python tools/mbm_convert.py panda /tmp/panda.tar.bz2 --out /tmp --compare benchmarks/data/mbm/mbm_panda.json.gz

The output is deterministic (problems sorted by scene and index; a fixed gzip mtime).
"""

from __future__ import annotations

import argparse
import gzip
import io
import json
import re
import sys
import tarfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "benchmarks" / "data" / "mbm"
SOURCE = "MotionBenchMaker via KavrakiLab/vamp resources"
#: SolidPrimitive type numbers (MoveIt writes either the number or the name).
PRIMITIVES = {1: "box", 2: "sphere", 3: "cylinder", "box": "box", "sphere": "sphere", "cylinder": "cylinder"}
DIMS = {"box": 3, "sphere": 1, "cylinder": 2}
#: Frames that mean the scene's root (the robot's root link is added per file).
ROOT_FRAMES = {"", "world", "/world"}


class ConvertError(ValueError):
    """The archive holds something this converter does not translate (the message names it)."""


def _vector(value, keys: str, where: str) -> np.ndarray:
    if isinstance(value, dict):
        value = [value[k] for k in keys]
    out = np.asarray(value, dtype=float).reshape(-1)
    if out.shape != (len(keys),) or not np.isfinite(out).all():
        raise ConvertError(f"{where}: expected {len(keys)} finite numbers, got {value!r}")
    return out


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions given as [x, y, z, w]."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v rotated by the unit quaternion q = [x, y, z, w] (q v q*)."""
    u, w = q[:3], q[3]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def _pose(value, where: str) -> tuple[np.ndarray, np.ndarray]:
    if value is None:
        return np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
    p = _vector(value.get("position", [0, 0, 0]), "xyz", f"{where}.position")
    q = _vector(value.get("orientation", [0, 0, 0, 1]), "xyzw", f"{where}.orientation")
    n = float(np.linalg.norm(q))
    if not n > 1e-9:
        raise ConvertError(f"{where}.orientation: not a rotation (norm {n:.3g})")
    return p, q / n


def obstacles(scene: dict, root_frames: set[str], where: str) -> list[dict]:
    """The collision objects of a MoveIt planning scene, each primitive in the root frame (module doc)."""
    out = []
    for i, co in enumerate((scene.get("world") or {}).get("collision_objects") or []):
        w = f"{where}: world.collision_objects[{i}] ({co.get('id')!r})"
        frame = str((co.get("header") or {}).get("frame_id", ""))
        if frame not in root_frames:
            raise ConvertError(f"{w}: frame {frame!r} is not the scene's root ({sorted(root_frames)})")
        for key in ("meshes", "planes"):
            if co.get(key):
                raise ConvertError(f"{w}: {key} are not converted")
        if co.get("operation", 0) not in (0, "0", "ADD"):
            raise ConvertError(f"{w}: operation {co['operation']!r} is not ADD")
        p0, q0 = _pose(co.get("pose"), f"{w}.pose")
        prims, poses = co.get("primitives") or [], co.get("primitive_poses") or []
        if len(prims) != len(poses):
            raise ConvertError(f"{w}: {len(prims)} primitives but {len(poses)} primitive_poses")
        for k, (prim, pose) in enumerate(zip(prims, poses, strict=True)):
            kind = PRIMITIVES.get(prim.get("type"))
            if kind is None:
                raise ConvertError(f"{w}.primitives[{k}]: type {prim.get('type')!r} is not box, sphere or cylinder")
            dims = [float(x) for x in prim.get("dimensions") or []]
            if len(dims) != DIMS[kind] or not all(np.isfinite(dims)) or min(dims) <= 0:
                raise ConvertError(f"{w}.primitives[{k}]: {kind} dimensions {dims!r}")
            p1, q1 = _pose(pose, f"{w}.primitive_poses[{k}]")
            q = _quat_mul(q0, q1)
            q = q / np.linalg.norm(q)
            if q[3] < 0:
                q = -q
            out.append({"id": str(co["id"]) if len(prims) == 1 else f"{co['id']}/{k}", "type": kind,
                        "dims": dims, "position": (p0 + _rotate(q0, p1)).tolist(), "quat_xyzw": q.tolist()})
    return out


def request(req: dict, where: str) -> tuple[list[str], list[float], list[float]]:
    """(joint_names, q_start, q_goal) of a motion plan request (module doc)."""
    goal = req["goal_constraints"][0]["joint_constraints"]
    names = [str(c["joint_name"]) for c in goal]
    q_goal = [float(c["position"]) for c in goal]
    js = req["start_state"]["joint_state"]
    if len(js["name"]) != len(js["position"]):
        raise ConvertError(f"{where}: start_state has {len(js['name'])} names but {len(js['position'])} positions")
    start = dict(zip(js["name"], js["position"], strict=True))
    missing = [n for n in names if n not in start]
    if missing:
        raise ConvertError(f"{where}: start_state lacks {missing}")
    return names, [float(start[n]) for n in names], q_goal


def convert(robot: str, archive: Path, root_link: str | None = None) -> dict:
    """The problem set of one archive (module doc)."""
    scenes: dict[tuple[str, int], dict] = {}
    requests: dict[tuple[str, int], tuple] = {}
    roots = ROOT_FRAMES | ({root_link} if root_link else set())
    with tarfile.open(archive, "r:bz2") as tar:
        for member in tar.getmembers():
            if not member.isfile():
                continue
            parts = member.name.split("/")
            m = re.fullmatch(r"(scene|request)(\d+)\.yaml", parts[-1])
            if len(parts) != 3 or m is None:
                raise ConvertError(f"{archive}: unexpected member {member.name}")
            fh = tar.extractfile(member)
            assert fh is not None
            data = yaml.load(fh.read(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
            key = (parts[1], int(m.group(2)))
            if m.group(1) == "scene":
                scenes[key] = {"obstacles": obstacles(data, roots, member.name)}
            else:
                requests[key] = request(data, member.name)
    if set(scenes) != set(requests):
        raise ConvertError(f"{archive}: scenes without requests or requests without scenes: "
                           f"{sorted(set(scenes) ^ set(requests))[:5]}")
    names = {tuple(r[0]) for r in requests.values()}
    if len(names) != 1:
        raise ConvertError(f"{archive}: the requests plan different joint groups: {sorted(names)}")
    problems = []
    for key in sorted(scenes):
        joint_names, qs, qg = requests[key]
        problems.append({"scene": key[0], "index": key[1], "joint_names": joint_names, "q_start": qs,
                         "q_goal": qg, "obstacles": scenes[key]["obstacles"]})
    return {"robot": robot, "source": SOURCE, "problems": problems}


def strip_visuals(urdf_text: str, where: str) -> str:
    """The URDF without its ``<visual>`` elements; refuses one whose collision geometry is not all spheres."""
    root = ET.fromstring(urdf_text.encode())
    geometries = [c.find("geometry") for c in root.iter("collision")]
    kinds = {g.tag for geometry in geometries if geometry is not None for g in geometry}
    if kinds - {"sphere"}:
        raise ConvertError(f"{where}: collision geometry {sorted(kinds - {'sphere'})} besides spheres")
    return re.sub(r"\s*<visual\b.*?</visual>", "", urdf_text, flags=re.S)


def root_link_of(urdf_text: str) -> str:
    root = ET.fromstring(urdf_text.encode())
    links = {link.get("name") for link in root.findall("link")}
    children = {j.find("child").get("link") for j in root.findall("joint")}  # type: ignore[union-attr]
    (only,) = links - children
    return str(only)


def write_json_gz(data: dict, path: Path) -> None:
    raw = json.dumps(data, separators=(",", ":")).encode()
    buf = io.BytesIO()
    with gzip.GzipFile(fileobj=buf, mode="wb", compresslevel=9, mtime=0) as gz:
        gz.write(raw)
    path.write_bytes(buf.getvalue())


def compare(new: dict, old_path: Path) -> dict:
    """Largest differences between the converted set and an existing one (same scene/index)."""
    old = {(p["scene"], p["index"]): p for p in json.load(gzip.open(old_path, "rt"))["problems"]}
    worst = {"problems": 0, "missing": 0, "q": 0.0, "position": 0.0, "rotation": 0.0, "dims": 0.0, "mismatch": 0}
    for p in new["problems"]:
        o = old.get((p["scene"], p["index"]))
        if o is None:
            worst["missing"] += 1
            continue
        worst["problems"] += 1
        if o["joint_names"] != p["joint_names"] or len(o["obstacles"]) != len(p["obstacles"]):
            worst["mismatch"] += 1
            continue
        worst["q"] = max(worst["q"], float(np.abs(np.subtract(o["q_start"], p["q_start"])).max()),
                         float(np.abs(np.subtract(o["q_goal"], p["q_goal"])).max()))
        by_id = {b["id"]: b for b in o["obstacles"]}
        for a in p["obstacles"]:
            b = by_id.get(a["id"])
            if b is None or b["type"] != a["type"]:
                worst["mismatch"] += 1
                continue
            worst["position"] = max(worst["position"], float(np.abs(np.subtract(a["position"], b["position"])).max()))
            worst["dims"] = max(worst["dims"], float(np.abs(np.subtract(a["dims"], b["dims"])).max()))
            dot = abs(float(np.dot(a["quat_xyzw"], b["quat_xyzw"])))  # q and −q are one rotation
            worst["rotation"] = max(worst["rotation"], 2 * float(np.arccos(min(1.0, dot))))
    return worst


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("robot", help="the name written into the set and its files (panda, ur5, fetch)")
    ap.add_argument("archive", type=Path, help="problems.tar.bz2 of that robot")
    ap.add_argument("--urdf", type=Path, help="its spherized URDF, copied without visuals")
    ap.add_argument("--srdf", type=Path, help="its SRDF, copied beside the URDF")
    ap.add_argument("--out", type=Path, default=DATA, help=f"output folder (default {DATA.relative_to(ROOT)})")
    ap.add_argument("--compare", type=Path, help="an existing set to compare with")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    root_link = None
    if args.urdf is not None:
        text = args.urdf.read_text()
        root_link = root_link_of(text)
        (args.out / f"{args.robot}_spherized.urdf").write_text(strip_visuals(text, str(args.urdf)))
    if args.srdf is not None:
        (args.out / f"{args.robot}_spherized.srdf").write_bytes(args.srdf.read_bytes())
    data = convert(args.robot, args.archive, root_link)
    target = args.out / f"mbm_{args.robot}.json.gz"
    write_json_gz(data, target)
    print(f"{target}: {len(data['problems'])} problems, {target.stat().st_size} bytes, "
          f"joints {data['problems'][0]['joint_names']}")
    if args.compare is not None:
        print("compared with", args.compare, json.dumps(compare(data, args.compare)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
