"""Scenes, the simulated plant and the viewer, on cases a probe found outside the listed ones: the viewer could
not show an arm of load_robot (its source is no file), a plant step of 1e9 s ran 1e12 MuJoCo steps, a scene's
huge quaternion became the identity, a 10**30 vertex index overflowed, a scene given as a number raised a
TypeError, and a string was read as a true flag."""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from pnskit.errors import InputError
from pnskit.plan import load_scene

BOX = {"type": "box", "dims": [0.1, 0.2, 0.3], "position": [0.0, 0.0, 0.0]}


@pytest.mark.parametrize("robot", ["panda", "ur5"])
def test_the_viewer_shows_an_arm_of_load_robot(tmp_path, robot):
    from pnskit.viewer import ArmViewer

    arm = pnskit.load_robot(robot)
    viewer = ArmViewer(arm, serve=False)
    assert len(viewer.visual_model.geometryObjects) > 0
    viewer.display(np.clip(np.zeros(arm.nq), arm.lower, arm.upper))
    assert viewer.export_html(tmp_path / "arm.html").stat().st_size > 0
    with pytest.raises(InputError, match="is a directory"):
        viewer.export_html(tmp_path)


def test_the_viewer_takes_serve_as_a_bool(arm):
    from pnskit.viewer import ArmViewer

    with pytest.raises(InputError, match="serve must be True or False"):
        ArmViewer(arm, serve="no")  # a truthy string started a server


def test_a_huge_quaternion_is_the_rotation_it_names():
    rotation = load_scene({"obstacles": [{**BOX, "quat_xyzw": [1e300, 1e300, 0.0, 0.0]}]}).obstacles[0].placement.rotation
    expected = load_scene({"obstacles": [{**BOX, "quat_xyzw": [1.0, 1.0, 0.0, 0.0]}]}).obstacles[0].placement.rotation
    np.testing.assert_allclose(rotation, expected, atol=1e-15)
    assert not np.allclose(rotation, np.eye(3))


@pytest.mark.parametrize("source", [123, None, 1.5])
def test_a_scene_that_is_neither_a_path_nor_a_mapping_is_refused(source):
    with pytest.raises(InputError, match="path or a mapping"):
        load_scene(source)


def _mesh_scene(triangle):
    mesh = {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [{"vertex_indices": triangle}]}
    return {"world": {"collision_objects": [{"id": "m", "meshes": [mesh], "mesh_poses": [
        {"position": [0, 0, 0], "orientation": [0, 0, 0, 1]}]}]}}


@pytest.mark.parametrize("triangle", [[0, 1, 10**30], [0, 1, 3], "012", [0, 1, 1.7], [0, 1, True]])
def test_a_mesh_triangle_must_index_its_vertices(triangle):
    with pytest.raises(InputError, match=r"triangles\[0\]"):
        load_scene(_mesh_scene(triangle))


def test_a_mesh_triangle_of_integral_floats_is_read():
    assert len(load_scene(_mesh_scene([0.0, 1.0, 2.0])).obstacles) == 1


def test_a_plant_step_longer_than_a_control_period_is_refused(arm):
    pytest.importorskip("mujoco")
    from pnskit.sim import MujocoPlant

    plant = MujocoPlant(arm, gravity=False)
    q = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    plant.reset(q)
    with pytest.raises(InputError, match="longer than a control period"):
        plant.step(q, np.zeros(8), 1e9)  # 1e12 MuJoCo steps: it ran for minutes
    with pytest.raises(InputError, match="gravity must be True or False"):
        MujocoPlant(arm, gravity="yes")


def test_a_plant_refuses_a_start_outside_the_joint_limits(arm):
    pytest.importorskip("mujoco")
    from pnskit.sim import MujocoPlant

    plant = MujocoPlant(arm, gravity=False)
    q = np.clip(np.zeros(arm.nq), arm.lower, arm.upper)
    plant.reset(q)  # inside: accepted
    q[3] = arm.upper[3] + 1.0
    with pytest.raises(InputError, match=f"outside the joint limits.*{arm.joint_names[3]}"):
        plant.reset(q)  # MuJoCo placed it there and its joint range pushed it back


def test_the_viewer_shows_only_parts_it_has(arm):
    from pnskit.viewer import ArmViewer

    viewer = ArmViewer(arm, serve=False)
    viewer.show("ellipsoid", False)
    with pytest.raises(InputError, match="no part 'nosuch'.*ellipsoid"):
        viewer.show("nosuch")  # it did nothing
    with pytest.raises(InputError, match="visible"):
        viewer.show("arm", "no")
    viewer.draw_path(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]), name="mine")
    viewer.show("mine", False)  # a drawn path is a part
    q = np.clip(np.zeros(arm.nq), arm.lower, arm.upper)
    for bad in ("x", -1.0, float("nan"), [0.1]):
        with pytest.raises(InputError, match="distance"):
            viewer.display(q, distance=bad)  # "x" raised numpy's ValueError
    viewer.display(q, distance=float("inf"))  # a map without a family: far from every one


def test_a_constraint_without_rows_is_a_pnskit_error(arm):
    for bad in (3, "limits", None):
        with pytest.raises(pnskit.InputTypeError, match="no rows"):
            pnskit.PNS(arm, constraints=[bad])
    assert issubclass(pnskit.InputTypeError, TypeError)  # callers that caught the TypeError still do


@pytest.mark.parametrize("field", ["obstacles", "world"])
def test_a_scene_with_two_obstacles_of_one_id_is_refused(field):
    two = [{**BOX, "id": "shelf"}, {**BOX, "id": "shelf", "position": [1.0, 0.0, 0.0]}]
    if field == "world":
        prim = {"type": "box", "dimensions": [0.1, 0.2, 0.3]}
        pose = {"position": [0, 0, 0], "orientation": [0, 0, 0, 1]}
        scene = {"world": {"collision_objects": [{"id": "shelf", "primitives": [prim], "primitive_poses": [pose]},
                                                 {"id": "shelf", "primitives": [prim], "primitive_poses": [pose]}]}}
    else:
        scene = {"obstacles": two}
    with pytest.raises(InputError, match="duplicate id 'shelf'"):
        load_scene(scene)
    unnamed = [{k: v for k, v in o.items() if k != "id"} for o in two]
    assert len(load_scene({"obstacles": unnamed}).obstacles) == 2  # no id: named by index later
