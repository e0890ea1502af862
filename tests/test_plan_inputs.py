"""Bad input to the planning API as a newcomer writes it: an Obstacle built by hand, one obstacle
where a list is expected, a file that is not a trajectory. Each is refused (or accepted) in words."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("ompl")
pytest.importorskip("toppra")

from pnskit.collision import Obstacle, as_obstacles  # noqa: E402
from pnskit.errors import InputError  # noqa: E402
from pnskit.plan import MotionOptions, Trajectory, ValidityChecker, plan_motion, plan_path  # noqa: E402

FAR = pin.SE3(np.eye(3), np.array([5.0, 5.0, 5.0]))  # nowhere near the arm


@pytest.mark.parametrize("args, words", [
    (("sphere", (-0.1,), FAR), "sphere size must be a positive finite length"),
    (("sphere", (0.0,), FAR), "sphere size must be a positive"),
    (("sphere", (float("nan"),), FAR), "sphere size must be a positive"),
    (("sphere", (0.1, 0.2), FAR), r"sphere size must be \(radius,\)"),
    (("box", (0.1, 0.1), FAR), "box size must be three edge lengths"),
    (("cylinder", (0.1,), FAR), r"cylinder size must be \(radius, length\)"),
    (("cone", (0.1,), FAR), "unknown obstacle kind 'cone'; valid: box, sphere, cylinder, mesh"),
    (("box", (0.1, 0.1, 0.1), "here"), "placement must be a finite pinocchio.SE3"),
    (("mesh", (1.0, 1.0, 1.0), FAR), "a mesh needs vertices"),
    (("sphere", (0.1,), FAR, "", np.zeros((3, 3)), np.zeros((1, 3), int)), "only a mesh"),
])
def test_obstacle_constructor_validates(args, words):
    with pytest.raises(InputError, match=words):
        Obstacle(*args)


def test_obstacle_constructor_normalises_what_it_accepts():
    ob = Obstacle("cylinder", [np.float32(0.1), 2], FAR)
    assert ob.size == (pytest.approx(0.1), 2.0) and all(type(x) is float for x in ob.size)
    assert ob == Obstacle.cylinder(float(np.float32(0.1)), 2.0, [5.0, 5.0, 5.0])
    tri = Obstacle("mesh", (1, 1, 1), FAR, "t", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    assert tri.vertices.shape == (3, 3) and tri.triangles.dtype.kind == "i"


def test_obstacle_factories_take_a_placement_or_a_file_name(tmp_path):
    """A Pinocchio user passes an SE3 (or a 4 × 4 matrix) where a position is asked, and a mesh's file
    name as its first argument: both mean what they say; a contradiction is refused in words."""
    R = pin.rpy.rpyToMatrix(0.1, -0.2, 0.3)
    M = pin.SE3(R, np.array([0.4, -0.1, 0.9]))
    by_parts = Obstacle.box((0.1, 0.2, 0.3), M.translation, R)
    for placed in (Obstacle.box((0.1, 0.2, 0.3), M), Obstacle.box((0.1, 0.2, 0.3), M.homogeneous)):
        assert np.allclose(placed.placement.homogeneous, by_parts.placement.homogeneous, atol=0, rtol=0)
    assert np.allclose(Obstacle.sphere(0.1, M).placement.translation, M.translation)
    with pytest.raises(InputError, match="not both"):
        Obstacle.cylinder(0.1, 0.2, M, R)
    bad = M.homogeneous.copy()
    bad[3, 0] = 1.0
    with pytest.raises(InputError, match="homogeneous"):
        Obstacle.box((0.1, 0.1, 0.1), bad)
    stl = tmp_path / "tri.stl"
    stl.write_text("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
                   "endloop\nendfacet\nendsolid t\n")
    a, b = Obstacle.mesh(stl), Obstacle.mesh(path=stl)
    assert a.vertices.shape == b.vertices.shape == (3, 3) and np.array_equal(a.vertices, b.vertices)
    with pytest.raises(InputError, match="not found|cannot read|no such"):
        Obstacle.mesh(str(tmp_path / "missing.stl"))


def test_one_obstacle_is_a_list_of_one(arm):
    ball = Obstacle.sphere(0.05, [5.0, 5.0, 5.0], name="ball")
    assert as_obstacles(ball) == (ball,) and as_obstacles(None) == () and as_obstacles([ball]) == (ball,)
    assert ValidityChecker(arm, ball).obstacles == (ball,)
    checker = ValidityChecker(arm)
    rng = np.random.default_rng(4)
    q = next(q for q in arm.random_configuration(rng, 200) if checker.is_valid(q))
    traj = plan_motion(arm, q, q, ball)  # start = goal: answered without a search
    assert traj.success and traj.obstacles == (ball,)


@pytest.mark.parametrize("bad, words", [
    (0.05, "obstacles must be a list of Obstacle (or one Obstacle), got a float"),
    ("sphere", "got a str"),
    ([Obstacle.sphere(0.05, [5, 5, 5]), (0.1, [0, 0, 0])], "obstacles[1] is a tuple"),
])
def test_not_obstacles_are_refused_by_both_planners(arm, bad, words):
    q = arm.neutral()
    with pytest.raises(InputError, match=re.escape(words)):
        plan_motion(arm, q, q, bad)
    with pytest.raises(InputError, match="obstacles must be a list of Obstacle"):
        plan_path(arm, None, None, bad)  # refused before the path is looked at


@pytest.mark.parametrize("content", [
    b"just some text\n",
    b"",
    b"PK\x03\x04 not really a zip",
])
def test_a_file_that_is_not_a_trajectory(tmp_path, content):
    path = tmp_path / "garbage.npz"
    path.write_bytes(content)
    with pytest.raises(InputError, match=r"garbage\.npz is not a pnskit trajectory") as info:
        Trajectory.load(path)
    assert "pickle" not in str(info.value)


def test_npz_with_object_arrays_or_one_array_is_not_a_trajectory(tmp_path):
    objects = tmp_path / "objects.npz"
    np.savez(objects, meta=np.array([{"format": "x"}], dtype=object))
    single = tmp_path / "single.npz"
    with open(single, "wb") as f:
        np.save(f, np.arange(3.0))
    for path in (objects, single):
        with pytest.raises(InputError, match=f"{path.name} is not a pnskit trajectory"):
            Trajectory.load(path)


#: What neither ``import pnskit.plan`` nor a ``plan_motion`` call may import: the optional extras
#: (figures, viewer, simulation, the mapper's cluster, the CLI) and the parts of pnskit a joint-space
#: plan does not use (the control loop, Cartesian planning, scene files).
NOT_ON_THE_PLAN_PATH = ("matplotlib", "matplotlib.pyplot", "meshcat", "mujoco", "dask", "typer", "rich",
                        "pnskit.viewer", "pnskit.sim", "pnskit.cli", "pnskit.figures", "pnskit.control.planner",
                        "pnskit.plan.cartesian", "pnskit.plan.scene")

_FRESH = """
import json, sys
import numpy as np
import pnskit
from pnskit.plan import MotionOptions, ValidityChecker, plan_motion
names = NAMES
after_import = [m for m in names if m in sys.modules]
arm = pnskit.load_arm()
checker = ValidityChecker(arm)
near = lambda q: np.clip(q + 0.05, arm.lower, arm.upper)
q0 = next(q for q in arm.random_configuration(np.random.default_rng(4), 200)
          if checker.is_valid(q) and checker.is_valid(near(q)))
traj = plan_motion(arm, q0, near(q0), options=MotionOptions(seed=0))
after_plan = [m for m in names if m in sys.modules]
used = "ompl" in sys.modules
toppra_on_the_path = "toppra" in sys.modules
from pnskit.plan._extras import import_toppra
import_toppra()  # as time_optimal(solver=ToppSolver.TOPPRA) imports it
import toppra.algorithm.algorithm as a, toppra.parametrizer as p
proxies = [repr(a.plt), repr(p.plt)]
import matplotlib
print(json.dumps({"after_import": after_import, "after_plan": after_plan, "success": traj.success, "used": used,
                  "toppra_on_the_path": toppra_on_the_path,
                  "timing": traj.info.get("timing_method"), "proxies": proxies,
                  "real_matplotlib": matplotlib.__file__.endswith("__init__.py")}))
"""


@pytest.fixture(scope="module")
def fresh_plan():
    """What a fresh process imported: after ``import pnskit.plan``, after a first ``plan_motion`` (search
    and the compiled TOPP-RA passes), and, after pnskit's import of the toppra package, TOPP-RA's pyplot
    and the real matplotlib (one process for the tests below: a fresh interpreter costs seconds)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    src = str(Path(__file__).resolve().parents[1] / "src")
    env = dict(os.environ, PYTHONPATH=src + os.pathsep + os.environ.get("PYTHONPATH", ""))
    code = _FRESH.replace("NAMES", repr(NOT_ON_THE_PLAN_PATH))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_toppra_is_imported_without_pyplot(fresh_plan):
    """pnskit's import of TOPP-RA loads no matplotlib, its plotting helpers hold a proxy of pyplot
    (imported on first use), and matplotlib is not left shadowed afterwards."""
    assert "matplotlib" not in fresh_plan["after_plan"] and "matplotlib.pyplot" not in fresh_plan["after_plan"]
    assert fresh_plan["proxies"] == ["<lazy module 'matplotlib.pyplot'>"] * 2
    assert fresh_plan["real_matplotlib"]


def test_a_first_plan_imports_nothing_optional(fresh_plan):
    """``import pnskit.plan`` and a first ``plan_motion`` load none of :data:`NOT_ON_THE_PLAN_PATH`;
    the plan did use OMPL and TOPP-RA (the compiled passes: the toppra package is not imported)."""
    assert fresh_plan["after_import"] == [] and fresh_plan["after_plan"] == [], fresh_plan
    assert fresh_plan["success"] and fresh_plan["used"] and fresh_plan["timing"] == "toppra", fresh_plan
    assert not fresh_plan["toppra_on_the_path"], fresh_plan


def test_a_start_in_self_contact_names_the_way_out():
    """Z1's home pose (example-robot-data's SRDF state "home", all zeros) has two of its collision meshes
    overlapping by 8 mm: the refusal names the pair and how to allow it, and the hint, followed as
    written, gets the start past the collision check."""
    pytest.importorskip("example_robot_data")
    import pnskit
    from pnskit.collision import CollisionModel
    from pnskit.plan import PlanStatus

    z1 = pnskit.load_robot("z1")
    home, goal = np.zeros(z1.nq), np.array([0.3, 1.0, -1.0, 0.2, 0.3, 0.1])
    refused = plan_motion(z1, home, goal, options=MotionOptions(time_limit=1.0))
    assert refused.status is PlanStatus.START_INVALID and "in contact" in refused.message
    pair = re.search(r"allowed_pairs=\[\('([^']+)', '([^']+)'\)\]", refused.message)
    assert pair is not None, refused.message
    checker = ValidityChecker(z1, collision=CollisionModel(z1, allowed_pairs=[pair.groups()]), clearance=0.005)
    assert not checker.collision.in_collision(home, 0.0)  # (another pair lies inside the margin: escaped)
    allowed = plan_motion(z1, home, goal, options=MotionOptions(time_limit=1.0), validity=checker)
    assert allowed.status is not PlanStatus.START_INVALID


def test_an_endpoint_on_the_map_and_in_contact_is_refused_for_its_contact():
    """UR5 at its lower limits is both singular (σ ratio 1e-25) and in contact (forearm on the base):
    no escape leaves a contact, so both planners refuse it as a collision and say so, where the reason
    was "start on the singular map" / "unavoidable singularity" beside a message "(in contact)"."""
    pytest.importorskip("example_robot_data")
    import pnskit
    from pnskit.plan import PlanStatus

    ur5 = pnskit.load_robot("ur5")
    q, free = ur5.lower.copy(), np.array([0.3, -1.2, 1.4, -1.7, -1.5, 0.2])
    checker = ValidityChecker(ur5, clearance=0.005)
    assert checker.ratio(q)[0] < checker.ratio_min and checker.collision.in_collision(q, 0.0)
    for start, goal, which in ((q, free, "start"), (free, q, "goal")):
        out = plan_motion(ur5, start, goal, options=MotionOptions(time_limit=1.0), validity=checker)
        assert out.status is (PlanStatus.START_INVALID if which == "start" else PlanStatus.GOAL_INVALID)
        assert out.reason == f"{which} in collision", out.reason
        assert out.message.startswith(f"the {which} is in collision: ") and "singular map" in out.message
    M = ur5.placement(q)
    line = [M, pin.SE3(M.rotation, M.translation + np.array([0.0, 0.0, 0.02]))]
    path = plan_path(ur5, q, line, validity=checker)
    assert path.status is PlanStatus.START_INVALID and path.reason == "collision", path.reason
    assert path.message.startswith("the start is in collision: ") and "singular map" in path.message


def test_obstacles_or_criteria_beside_a_prebuilt_checker_are_refused_not_ignored(arm):
    """plan_motion / plan_path with validity= used the checker alone: a ball passed beside it, or a 5 cm
    clearance in the options, was silently dropped (never checked). Now an InputError
    says so; the checker's own obstacles and criteria beside it are accepted."""
    from pnskit.plan import PathOptions, ValidityOptions

    q = np.clip(arm.neutral() + 0.2, arm.lower, arm.upper)
    ball = Obstacle.sphere(0.1, arm.position(q) + np.array([0.0, 0.0, 0.3]))
    bare = ValidityChecker(arm, clearance=0.005)
    with pytest.raises(InputError, match="does not hold"):
        plan_motion(arm, q, q, [ball], validity=bare)
    with pytest.raises(InputError, match="differ from those of the checker"):
        plan_motion(arm, q, q, options=MotionOptions(validity=ValidityOptions(clearance=0.05)), validity=bare)
    M = arm.placement(q)
    line = [M, pin.SE3(M.rotation, M.translation + np.array([0.0, 0.0, 0.01]))]
    with pytest.raises(InputError, match="does not hold"):
        plan_path(arm, q, line, [ball], validity=bare)
    with pytest.raises(InputError, match="validity must be a ValidityChecker"):
        plan_path(arm, q, line, validity=ValidityOptions())
    held = ValidityChecker.from_options(arm, [ball], ValidityOptions(clearance=0.005))
    same = plan_motion(arm, q, q, [Obstacle.sphere(0.1, ball.placement.translation)],
                       MotionOptions(validity=ValidityOptions(clearance=0.005)), validity=held)
    assert same.success and same.obstacles == held.obstacles
    assert plan_path(arm, q, line, validity=held, options=PathOptions(step_length=0.005)).info["clearance"] == 0.005
