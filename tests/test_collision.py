"""The collision model (pnskit.collision) and its PNS rows (pnskit.avoidance.CollisionAvoidance).

Oracles: the URDF's own XML (collision bodies = visuals grown by 1 cm), analytic point–cylinder
distances on Pinocchio's body placements, central differences of coal's distance, and a PNS run
that penetrates an obstacle without the rows.
"""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pnskit import PNS, InputError, load_arm
from pnskit.avoidance import CollisionAvoidance
from pnskit.collision import CollisionModel, Obstacle, read_srdf_disabled

ROOT = Path(__file__).resolve().parents[1]
MARGIN = 0.01  # tools/make_urdf.py's COLLISION_MARGIN, restated


@pytest.fixture(scope="module")
def arm():
    return load_arm()


def test_urdf_collision_bodies_are_the_visuals_grown_by_the_margin():
    root = ET.parse(ROOT / "robot" / "rtr6.urdf").getroot()
    checked = 0
    for link in root.iter("link"):
        vis, col = link.find("visual"), link.find("collision")
        if vis is None:
            assert col is None, link.get("name")
            continue
        assert col is not None, f"link {link.get('name')} has a visual but no collision body"
        assert vis.find("origin").attrib == col.find("origin").attrib
        vg, cg = vis.find("geometry")[0], col.find("geometry")[0]
        assert vg.tag == cg.tag
        if vg.tag == "cylinder":
            assert float(cg.get("radius")) == pytest.approx(float(vg.get("radius")) + MARGIN)
            assert float(cg.get("length")) == pytest.approx(float(vg.get("length")) + 2 * MARGIN)
        else:
            sv = np.array(vg.get("size").split(), float)
            assert np.allclose(np.array(cg.get("size").split(), float), sv + 2 * MARGIN)
        checked += 1
    assert checked == 10


def test_srdf_is_the_generated_one(tmp_path):
    out = tmp_path / "rtr6.urdf"
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_urdf.py"), str(out)], check=True, capture_output=True)
    assert out.with_suffix(".srdf").read_text() == (ROOT / "robot" / "rtr6.srdf").read_text()
    assert (ROOT / "src" / "pnskit" / "data" / "rtr6.srdf").read_text() == (ROOT / "robot" / "rtr6.srdf").read_text()


def test_checked_pairs_skip_adjacent_links_and_the_srdf(arm):
    cm = CollisionModel(arm)
    disabled = read_srdf_disabled(ROOT / "robot" / "rtr6.srdf")
    gm = cm.geometry_model
    parents = arm.model.parents
    links = {g.name: arm.model.frames[g.parentFrame].name for g in gm.geometryObjects}
    joint = {g.name: g.parentJoint for g in gm.geometryObjects}
    for a, b in cm.pairs:
        assert frozenset((links[a], links[b])) not in disabled
        ja, jb = joint[a], joint[b]
        assert ja != jb and parents[ja] != jb and parents[jb] != ja, (a, b)
    n = gm.ngeoms
    all_pairs = n * (n - 1) // 2 - 1  # flange and E share a joint
    assert len(cm.pairs) == all_pairs - (len(disabled) - 1)  # flange–E is in the SRDF too
    # the home pose is collision-free, and folding the lower arm onto the tower is not
    home = arm.neutral()
    home[arm.joint_index("TL")] = 0.3
    assert not cm.in_collision(home)
    assert cm.min_distance(home)[0] > 0.05


def _cylinder_distance(M: pin.SE3, radius: float, length: float, point: np.ndarray) -> float:
    """Distance from a world point to a solid cylinder (axis z of M), analytic."""
    x = M.rotation.T @ (point - M.translation)
    rho, z = np.hypot(x[0], x[1]), abs(x[2]) - 0.5 * length
    if z <= 0:
        return rho - radius if rho > radius else max(rho - radius, z)
    return z if rho <= radius else float(np.hypot(rho - radius, z))


def test_distances_match_analytic_point_cylinder_distances(arm):
    rng = np.random.default_rng(3)
    centres = [np.array([0.5, 0.3, 1.1]), np.array([-0.2, 0.4, 0.7]), np.array([0.3, -0.3, 1.4])]
    R = 0.04
    cm = CollisionModel(arm, [Obstacle.sphere(R, c, name=f"s{i}") for i, c in enumerate(centres)])
    model, data = arm.model, arm.model.createData()
    gm = cm.geometry_model
    checked = 0
    for q in arm.random_configuration(rng, 25):
        d = cm.distances(q)
        pin.forwardKinematics(model, data, q)
        for k, (a, b) in enumerate(cm.pairs):
            if not b.startswith("s"):
                continue
            go = gm.geometryObjects[gm.getGeometryId(a)]
            if go.parentJoint == 0 or not hasattr(go.geometry, "halfLength"):
                continue
            M = data.oMi[go.parentJoint] * go.placement
            exact = _cylinder_distance(M, go.geometry.radius, 2 * go.geometry.halfLength, centres[int(b[1:])]) - R
            if exact > 0:
                assert d[k] == pytest.approx(exact, abs=1e-7), (a, b)
                checked += 1
    assert checked > 100


def test_distance_gradient_matches_central_differences(arm):
    rng = np.random.default_rng(0)
    cm = CollisionModel(arm, [Obstacle.box([0.2, 0.2, 0.2], [0.6, 0.3, 1.2]), Obstacle.sphere(0.1, [0.3, -0.4, 1.0])])
    h, worst, checked = 1e-5, 0.0, 0
    for q in arm.random_configuration(rng, 40):
        idx, d, G = cm.distance_gradients(q, below=0.25)
        for row, k in enumerate(idx):
            if d[row] < 2e-3:
                continue
            fd = np.array([(cm.distances(q + h * e)[k] - cm.distances(q - h * e)[k]) / (2 * h) for e in np.eye(arm.nq)])
            worst = max(worst, float(np.abs(fd - G[row]).max()))
            checked += 1
    assert checked > 50
    assert worst < 2e-4


def test_the_distance_tolerances_are_set_before_the_first_distance_query_and_the_pairs_named(arm):
    """The GJK/EPA tolerances (DISTANCE_TOLERANCE) are set at the first distance query, on every pair, by
    either query (distances, witnesses); the pairs' names follow the geometry indices."""
    from pnskit.collision import DISTANCE_TOLERANCE

    q = arm.neutral()
    for first in ("distances", "witnesses"):
        cm = CollisionModel(arm, [Obstacle.sphere(0.1, [0.3, -0.4, 1.0], name="ball")])
        cm.in_collision(q, 0.01)  # a collision query leaves the distance requests alone
        getattr(cm, first)(q)
        reqs = cm.geometry_data.distanceRequests
        assert len(reqs) == len(cm.pairs) > 0
        assert all(r.gjk_tolerance == DISTANCE_TOLERANCE == r.epa_tolerance for r in reqs)
        assert cm.pairs == tuple((cm.names[i], cm.names[j]) for i, j in cm._pair_index)
        assert cm.pairs[-1][1] == "ball"


def test_witness_query_with_a_broad_phase_agrees_with_all_pairs(arm):
    cm = CollisionModel(arm, [Obstacle.cylinder(0.05, 0.6, [0.4, 0.0, 1.0], name="post")])
    for q in arm.random_configuration(np.random.default_rng(1), 40):
        near = {w.pair: w.distance for w in cm.witnesses(q, below=0.1)}
        every = {k: v for k, v in enumerate(cm.distances(q)) if v < 0.1}
        assert set(near) == set(every)
        for k in near:  # EPA's penetration depth is an estimate: only its sign is compared
            assert abs(near[k] - every[k]) < 1e-8 if every[k] > 0 else near[k] < 0, (cm.pairs[k], near[k], every[k])
        d_min = min(cm.distances(q))
        if abs(d_min - 0.02) > 1e-6:
            assert cm.in_collision(q, clearance=0.02) == (d_min < 0.02)


def test_obstacles_are_checked(arm):
    with pytest.raises(InputError, match="size"):
        Obstacle.box([0.1, -0.1, 0.1], [0, 0, 1])
    with pytest.raises(InputError, match="rotation"):
        Obstacle.box([0.1, 0.1, 0.1], [0, 0, 1], rotation=np.ones((3, 3)))
    with pytest.raises(InputError, match="position"):
        Obstacle.sphere(0.1, [0, np.nan, 1])
    with pytest.raises(InputError, match="fixed to the world"):
        CollisionModel(arm, [Obstacle.sphere(0.1, [0.0, 0.0, 0.02])])  # inside the base
    with pytest.raises(InputError, match="unique"):
        CollisionModel(arm, [Obstacle.sphere(0.1, [1, 1, 1], "a"), Obstacle.sphere(0.1, [2, 1, 1], "a")])
    with pytest.raises(InputError, match="not a link"):
        CollisionModel(arm, allowed_pairs=[("tower", "no_such_link")])


def test_a_mesh_box_and_a_box_agree_and_obstacles_round_trip(arm):
    V = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.1, 0.1) for z in (-0.1, 0.1)])
    T = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    where = [0.5, -0.3, 1.2]
    mesh = Obstacle.mesh(V, T, position=where, name="m")
    box = Obstacle.box([0.2, 0.2, 0.2], where, name="b")
    cm_m, cm_b = CollisionModel(arm, [mesh]), CollisionModel(arm, [box])
    for q in arm.random_configuration(np.random.default_rng(2), 20):
        dm = cm_m.distances(q)[-len(cm_m.pairs) + len(CollisionModel(arm).pairs):]
        db = cm_b.distances(q)[-len(cm_b.pairs) + len(CollisionModel(arm).pairs):]
        pos = db > 1e-3
        assert np.allclose(dm[pos], db[pos], atol=1e-6)
    for ob in (mesh, box, Obstacle.cylinder(0.1, 0.3, [1, 0, 1], pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), "c")):
        back = Obstacle.from_dict(ob.to_dict())
        assert back.kind == ob.kind and back.name == ob.name and np.allclose(back.size, ob.size)
        assert np.allclose(back.placement.homogeneous, ob.placement.homogeneous)


def test_an_example_robot_data_arm_uses_its_own_collision_model():
    pytest.importorskip("example_robot_data")
    from pnskit import load_robot

    panda = load_robot("panda")
    cm = CollisionModel(panda)
    assert cm.n_arm > 7 and len(cm.pairs) > 10
    home = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])  # the Panda's usual ready pose
    assert not cm.in_collision(home)
    folded = home.copy()
    folded[3] = -3.0  # elbow folded completely: the forearm meets the upper arm's meshes
    assert cm.min_distance(folded)[0] < cm.min_distance(home)[0]


def _self_motion_run(arm, q, direction, constraints, steps=1500, dt=1e-3):
    """E held still (zero twist) while a constant preference drives the self-motion."""
    solver = PNS(arm, constraints=constraints)
    qq, qd, out = q.copy(), np.zeros(arm.nq), []
    for _ in range(steps):
        qd = solver.step(qq, np.zeros(6), z_r=0.4 * direction, qdot_prev=qd, dt=dt).qdot
        qq = qq + dt * qd
        out.append(qq.copy())
    return np.array(out)


def test_collision_rows_keep_the_null_space_motion_off_an_obstacle(arm):
    q = arm.neutral()
    for name, value in (("TL", 0.3), ("SH", 0.6), ("EL", 1.0), ("WT", 0.7)):
        q[arm.joint_index(name)] = value
    n = np.linalg.svd(arm.jacobian(q))[2][6].copy()
    free = _self_motion_run(arm, q, n, [])
    B0, B1 = arm.position(free[0], "B"), arm.position(free[-1], "B")
    sphere = Obstacle.sphere(0.05, B0 + 0.17 * (B1 - B0) / np.linalg.norm(B1 - B0))  # in the elbow's way
    cm = CollisionModel(arm, [sphere])
    d_free = min(cm.distances(x).min() for x in free[::10])
    assert cm.distances(q).min() > 0.03 and d_free < 0  # without the rows the elbow hits it
    guarded = _self_motion_run(arm, q, n, [CollisionAvoidance(cm, d_min=0.005)])
    d = np.array([cm.distances(x).min() for x in guarded[::5]])
    assert d.min() >= 0.005 - 2e-4
    e = max(np.linalg.norm(arm.position(x) - arm.position(q)) for x in guarded[::50])
    assert e < 1e-4  # the task (E still) is kept


def test_collision_rows_are_checked_inequalities(arm):
    cm = CollisionModel(arm, [Obstacle.sphere(0.05, [0.45, 0.0, 1.25])])
    rows = CollisionAvoidance(cm, d_detect=0.5).rows(arm.neutral() + 0.3, np.zeros(arm.nq))
    assert rows is not None and rows.urgency is None and rows.level == "safety" and rows.A.shape[1] == arm.nq
    assert np.all(np.isinf(rows.upper)) and np.all(np.isfinite(rows.lower))  # ∇d·q̇ ≥ b: inequalities
    assert np.allclose(np.linalg.norm(rows.A, axis=1), 1.0)
    with pytest.raises(InputError):
        CollisionAvoidance(cm, d_min=0.1, d_detect=0.05)


def test_the_geometry_data_is_built_at_the_first_query_and_the_fixed_bodies_checked_without_it(arm):
    """A model builds Pinocchio's GeometryData at its first coal query (not in the constructor); its
    verdicts equal a model's whose data was built at once; the check of the bodies fixed to the world
    reads their placements, which are their world poses (oMg) at any q."""
    box = Obstacle.box([0.3, 0.3, 0.3], [0.45, 0.0, 0.5])
    lazy, eager = CollisionModel(arm, [box]), CollisionModel(arm, [box])
    assert lazy._geometry_data is None
    assert eager.geometry_data is eager.geometry_data  # built once
    Q = arm.random_configuration(np.random.default_rng(8), 40)
    verdicts = [lazy.in_collision(q, 0.01) for q in Q]
    assert verdicts == [eager.in_collision(q, 0.01) for q in Q] and any(verdicts) and not all(verdicts)
    assert lazy._fixed
    for q in Q[:3]:
        placements = lazy.body_placements(q)
        for i in lazy._fixed:
            assert np.allclose(placements[i].homogeneous, lazy.geometry_model.geometryObjects[i].placement.homogeneous,
                               atol=1e-15)


@pytest.mark.parametrize("urdf", ["so_arm_description/urdf/so100.urdf", "talos_data/robots/talos_left_arm.urdf"])
def test_a_urdf_loaded_by_path_finds_its_package_meshes(urdf):
    """example-robot-data's URDFs name their meshes ``package://example-robot-data/robots/…``: an arm
    loaded by its path finds them under the URDF's ancestors (a ModelError "could not be found" before),
    and coal measures its pairs."""
    erd = pytest.importorskip("example_robot_data")
    import pnskit

    path = Path(erd.getModelPath(urdf)) / urdf
    arm = pnskit.load_robot(str(path))
    cm = CollisionModel(arm)
    assert cm.n_arm > 1 and len(cm.pairs) > 0
    d, _ = cm.min_distance(arm.random_configuration(np.random.default_rng(0)))
    assert np.isfinite(d)
