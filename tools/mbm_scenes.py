"""Write MotionBenchMaker scenes as MoveIt planning-scene YAML (``benchmarks/data/mbm/scenes/``).

MotionBenchMaker stores its scenes as ``moveit_msgs/PlanningScene`` YAML; the vendored problem set
(``mbm_panda.json.gz``) carries each problem's obstacles in a flat list. This tool writes the
first problem of each scene back in MoveIt's layout (one collision object per obstacle in the
``world`` frame, ``primitives`` + ``primitive_poses``, SolidPrimitive type numbers: BOX = 1,
CYLINDER = 3), so that :func:`pnskit.plan.scene.load_scene` is tested on the files a MoveIt user has.

Usage: ``.venv/bin/python tools/mbm_scenes.py``
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "benchmarks" / "data" / "mbm"
TYPES = {"box": 1, "sphere": 2, "cylinder": 3}


def moveit_scene(problem: dict) -> dict:
    objects = []
    for o in problem["obstacles"]:
        x, y, z = o["position"]
        qx, qy, qz, qw = o["quat_xyzw"]
        objects.append({
            "id": o["id"], "header": {"frame_id": "world"},
            "primitives": [{"type": TYPES[o["type"]], "dimensions": list(o["dims"])}],
            "primitive_poses": [{"position": {"x": x, "y": y, "z": z},
                                 "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}}],
            "operation": 0,
        })
    return {"name": f"{problem['scene']}_{problem['index']}", "robot_model_name": "panda",
            "fixed_frame_transforms": [{"header": {"frame_id": "world"}, "child_frame_id": "world",
                                        "transform": {"translation": {"x": 0, "y": 0, "z": 0},
                                                      "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}}}],
            "world": {"collision_objects": objects}, "is_diff": False}


def main() -> None:
    problems = json.load(gzip.open(DATA / "mbm_panda.json.gz", "rt"))["problems"]
    out = DATA / "scenes"
    out.mkdir(exist_ok=True)
    seen: set[str] = set()
    for p in problems:
        if p["scene"] in seen:
            continue
        seen.add(p["scene"])
        path = out / f"{p['scene']}_{p['index']}.yaml"
        path.write_text(yaml.safe_dump(moveit_scene(p), sort_keys=False))
        print(path.relative_to(ROOT))


if __name__ == "__main__":
    main()
