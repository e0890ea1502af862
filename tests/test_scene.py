"""pnskit.plan.load_scene: MoveIt planning-scene files (the vendored MotionBenchMaker scenes) and malformed ones."""

from __future__ import annotations

import copy
import gzip
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from pnskit.errors import InputError
from pnskit.plan.scene import load_scene

DATA = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / "mbm"
SCENES = sorted((DATA / "scenes").glob("*.yaml"))


def _problems():
    return json.load(gzip.open(DATA / "mbm_panda.json.gz", "rt"))["problems"]


def test_every_vendored_scene_loads_as_its_problem_says():
    problems = {f"{p['scene']}_{p['index']}": p for p in _problems()}
    assert len(SCENES) == 7
    for path in SCENES:
        scene = load_scene(path)
        p = problems[path.stem]
        assert scene.name == path.stem and len(scene) == len(p["obstacles"]) > 0
        for ob, raw in zip(scene, p["obstacles"], strict=True):
            assert ob.name == raw["id"] and ob.kind == raw["type"]
            assert np.allclose(ob.placement.translation, raw["position"], atol=1e-12)
            x, y, z, w = raw["quat_xyzw"]
            R = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
            assert np.allclose(ob.placement.rotation, R, atol=1e-12)
            # MoveIt's dims: box edges (x, y, z); cylinder [height, radius]; pnskit's cylinder is (radius, length)
            want = tuple(raw["dims"]) if ob.kind == "box" else (raw["dims"][1], raw["dims"][0])
            assert ob.size == pytest.approx(want)
        flat = load_scene(p)  # the problem's own obstacle list reads the same
        assert [(o.name, o.kind, o.size) for o in flat] == [(o.name, o.kind, o.size) for o in scene]
        assert all(np.allclose(a.placement.homogeneous, b.placement.homogeneous) for a, b in zip(flat, scene))


def test_a_point_inside_a_loaded_box_is_inside_by_coal():
    """Independent check of pose and size: coal's distance of a tiny sphere at the box's corner-ward points."""
    import coal

    scene = load_scene(DATA / "scenes" / "box_panda_1.yaml")
    box = next(o for o in scene if o.kind == "box")
    probe = coal.Sphere(1e-4)
    half = np.array(box.size) / 2
    for sign, expect_inside in ((0.9, True), (1.1, False)):
        p_local = sign * half
        p_world = box.placement.act(p_local)
        d = coal.distance(box.geometry(), box.placement, probe, pin.SE3(np.eye(3), p_world),
                          coal.DistanceRequest(), coal.DistanceResult())
        assert (d < 0) == expect_inside


def _scene_dict():
    return yaml.safe_load(SCENES[0].read_text())


def test_object_pose_fixed_frames_lists_meshes_and_the_acm():
    d = {"name": "mine",
         "fixed_frame_transforms": [{"header": {"frame_id": "table"}, "child_frame_id": "cup_frame",
                                     "transform": {"translation": [0, 0, 0.1], "rotation": [0, 0, 0, 1]}},
                                    {"header": {"frame_id": "world"}, "child_frame_id": "table",
                                     "transform": {"translation": {"x": 1, "y": 0, "z": 0},
                                                   "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}}}],
         "world": {"collision_objects": [
             {"id": "cup", "header": {"frame_id": "cup_frame"}, "pose": {"position": [0, 1, 0]},
              "primitives": [{"type": "sphere", "dimensions": [0.05]}, {"type": 1, "dimensions": [1, 2, 3]}],
              "primitive_poses": [{"position": [0, 0, 0.5], "orientation": [0, 0, 0, 2]}, {}]},
             {"id": "tri", "header": {"frame_id": "world"},
              "meshes": [{"vertices": [{"x": 0, "y": 0, "z": 0}, [1, 0, 0], [0, 1, 0]],
                          "triangles": [{"vertex_indices": [0, 1, 2]}]}], "mesh_poses": [{"position": [0, 0, 2]}]}]},
         "allowed_collision_matrix": {"entry_names": ["panda_link1", "panda_link5"],
                                      "entry_values": [{"enabled": [False, True]}, {"enabled": [True, False]}]}}
    scene = load_scene(d)
    assert [o.name for o in scene] == ["cup/0", "cup/1", "tri"]
    assert np.allclose(scene.obstacles[0].placement.translation, [1, 1, 0.6])
    assert np.allclose(scene.obstacles[1].placement.translation, [1, 1, 0.1])
    assert scene.obstacles[2].kind == "mesh" and np.allclose(scene.obstacles[2].placement.translation, [0, 0, 2])
    assert scene.allowed == (("panda_link1", "panda_link5"),)


@pytest.mark.parametrize(("edit", "words"), [
    (lambda d: d["world"]["collision_objects"][0]["primitives"][0].update(type=4), "cone is not supported"),
    (lambda d: d["world"]["collision_objects"][0]["primitives"][0].update(dimensions=[0.1]), "2 finite numbers"),
    (lambda d: d["world"]["collision_objects"][0]["primitives"][0].update(dimensions=[-1, 0.1]), "positive"),
    # YAML's true read as 1 m (a cylinder 1 m high), and as primitive type 1 (a box)
    (lambda d: d["world"]["collision_objects"][0]["primitives"][0].update(dimensions=[True, 0.1]), "not a number"),
    (lambda d: d["world"]["collision_objects"][0]["primitive_poses"][0].update(position=[0, False, 0]),
     "not a number"),
    (lambda d: d["world"]["collision_objects"][0]["primitives"][0].update(type=True), "True is not supported"),
    (lambda d: d["world"]["collision_objects"][0]["header"].update(frame_id="camera"), "'camera' is neither"),
    # a header that is not a mapping was an AttributeError ('float' object has no attribute 'get')
    (lambda d: d["world"]["collision_objects"][2].update(header=3.5),
     r"world.collision_objects\[2\].header must be a mapping"),
    (lambda d: d["fixed_frame_transforms"][0].update(header="world"),
     r"fixed_frame_transforms\[0\].header must be a mapping"),
    (lambda d: d["world"]["collision_objects"][0].update(operation=1), "only ADD"),
    (lambda d: d["world"]["collision_objects"][0]["primitive_poses"].clear(), "1 primitives but 0"),
    (lambda d: d["world"]["collision_objects"][0]["primitive_poses"][0].update(
        orientation={"x": 0, "y": 0, "z": 0, "w": 0}), "not a rotation"),
    (lambda d: d["world"]["collision_objects"][1].update(id="Can1"), "duplicate id 'Can1'"),
    (lambda d: d["world"]["collision_objects"][0].pop("id"), "has no id"),
    (lambda d: d["world"]["collision_objects"][0].update(planes=[{"coef": [0, 0, 1, 0]}]), "planes"),
    (lambda d: d.update(robot_state={"attached_collision_objects": [{"object": {}}]}), "attached"),
    (lambda d: d["world"].update(octomap={"octomap": {"data": [1, 2]}}), "octomaps"),
    (lambda d: d.update(allowed_collision_matrix={"entry_names": ["Can1", "panda_link1"],
                                                  "entry_values": [[False, True], [True, False]]}), "obstacle"),
    (lambda d: d.update(allowed_collision_matrix={"entry_names": ["a"], "entry_values": []}), "entry_values"),
])
def test_malformed_or_unsupported_scenes_name_the_element(edit, words):
    d = copy.deepcopy(_scene_dict())
    edit(d)
    with pytest.raises(InputError, match=words):
        load_scene(d)


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_scene(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("world: [unclosed\n")
    with pytest.raises(InputError, match="cannot parse"):
        load_scene(bad)
    text = tmp_path / "s.scene"
    text.write_text("(noname)+\n.\n")
    with pytest.raises(InputError, match="text .scene format"):
        load_scene(text)
    lst = tmp_path / "l.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(InputError, match="must be a mapping"):
        load_scene(lst)
