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
