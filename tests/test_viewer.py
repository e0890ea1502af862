"""Viewer: scene content, replay animation, ellipsoid, nearness, gallery, standalone HTML."""

from __future__ import annotations

import base64
import math
import re
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from meshcat.servers.tree import find_node

from pnskit import load_arm
from pnskit.singularity import PUBLISHED, arm_lengths
from pnskit.viewer import (
    ArmViewer,
    default_manifolds,
    manifold_distance,
    nearness_colours,
    sigma_ratio,
    singular_gallery,
    translational_ellipsoid,
)
from pnskit.viewer.ellipsoid import ellipsoid_transform
from pnskit.viewer.scene import html_from_static, meshcat_viewer_js


@pytest.fixture(scope="module")
def arm():
    return load_arm()


@pytest.fixture()
def viewer(arm):
    return ArmViewer(arm, serve=False)


def _trajectory(n=40):
    t = np.linspace(0.0, 2.0, n)
    Q = np.tile(np.array([0.1, 0.2, 0.3, 0.5, -0.8, 0.3, 0.7, 0.0]), (n, 1))
    Q[:, 3] = np.linspace(0.5, 1.5, n)
    Q[:, 2] = np.linspace(0.3, -0.2, n)
    return t, Q


def _node(viewer, path):
    return find_node(viewer.vis.window.tree, [p for p in path.split("/") if p])


def _unpack(blob):
    return umsgpack.unpackb(blob)


def _animation(viewer):
    root = viewer.vis.window.tree
    assert root.animation is not None, "no animation recorded"
    return _unpack(root.animation)


# ------------------------------------------------------------------ scene
def test_scene_has_every_visual_of_the_urdf(viewer, arm):
    vm = pin.buildGeomFromUrdf(arm.model, arm.source, pin.GeometryType.VISUAL)
    assert len(vm.geometryObjects) >= 8
    for g in vm.geometryObjects:
        node = _node(viewer, f"meshcat/pnskit/arm/visuals/{g.name}")
        assert node.object is not None, g.name
        assert node.transform is not None, g.name
    assert _node(viewer, "meshcat/pnskit/marker").object is not None
    assert _node(viewer, "meshcat/pnskit/ellipsoid").object is not None


def test_display_places_visuals_as_pinocchio_does(viewer, arm):
    q = np.array([0.4, 0.3, -0.5, 1.1, 0.7, -0.4, 0.9, 0.2])
    viewer.display(q)
    vm = viewer.visual_model
    vd = vm.createData()
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, q)
    pin.updateGeometryPlacements(arm.model, data, vm, vd)
    for k, g in enumerate(vm.geometryObjects):
        T = np.array(_unpack(_node(viewer, f"meshcat/pnskit/arm/visuals/{g.name}").transform)["matrix"])
        T = T.reshape(4, 4).T  # column-major
        assert np.allclose(T[:3, 3], vd.oMg[k].translation, atol=1e-6), g.name
    # marker at E
    T = np.array(_unpack(_node(viewer, "meshcat/pnskit/marker").transform)["matrix"]).reshape(4, 4).T
    assert np.allclose(T[:3, 3], arm.position(q), atol=1e-6)


@pytest.mark.parametrize("bad", [np.zeros(7), np.full(8, np.nan), np.r_[np.zeros(7), np.inf]])
def test_display_rejects_bad_q(viewer, bad):
    with pytest.raises(ValueError):
        viewer.display(bad)


# ------------------------------------------------------------------ replay
def test_replay_animates_every_visual_at_the_log_times(viewer, arm):
    t, Q = _trajectory()
    viewer.replay(t, Q)
    anim = _animation(viewer)
    assert anim["type"] == "set_animation"
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    vm = viewer.visual_model
    vd = vm.createData()
    data = arm.model.createData()
    for g in vm.geometryObjects:
        clip = clips[f"/meshcat/pnskit/arm/visuals/{g.name}"]
        tracks = {tr["name"]: tr for tr in clip["tracks"]}
        keys = tracks[".position"]["keys"]
        assert len(keys) == len(t)
        times = np.array([k["time"] for k in keys]) / clip["fps"]
        assert np.allclose(times, t - t[0])
        # independent: placements from Pinocchio at a middle sample
        i = len(t) // 2
        pin.forwardKinematics(arm.model, data, Q[i])
        pin.updateGeometryPlacements(arm.model, data, vm, vd)
        k = vm.getGeometryId(g.name)
        assert np.allclose(keys[i]["value"], vd.oMg[k].translation, atol=1e-6)
        quat = np.array(tracks[".quaternion"]["keys"][i]["value"])  # x y z w
        R = pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix()
        assert np.allclose(R, vd.oMg[k].rotation, atol=1e-6)


def test_replay_draws_path_of_E_and_animates_ellipsoid_and_colour(viewer, arm):
    t, Q = _trajectory()
    dist = np.linspace(0.0, 1.0, len(t))
    viewer.replay(t, Q, distance=dist)
    line = _unpack(_node(viewer, "meshcat/pnskit/path/line").object)
    assert line["object"]["object"]["type"] == "Line"
    dots = _unpack(_node(viewer, "meshcat/pnskit/path/dots").object)["object"]
    assert dots["object"]["type"] == "Points"
    clips = {a["path"]: a["clip"] for a in _animation(viewer)["animations"]}
    colour = {tr["name"]: tr for tr in clips["/meshcat/pnskit/marker/<object>"]["tracks"]}[".material.color"]
    rgb = np.array([k["value"] for k in colour["keys"]])
    assert np.allclose(rgb, nearness_colours(dist, viewer.distance_scale))
    assert rgb[0, 0] > rgb[0, 1] and rgb[-1, 1] > rgb[-1, 0]  # red first, green last
    ell = {tr["name"]: tr for tr in clips["/meshcat/pnskit/ellipsoid"]["tracks"]}
    i = 7
    scale = np.array(ell[".scale"]["keys"][i]["value"])
    Jv = arm.jacobian(Q[i])[:3]
    sv = np.linalg.svd(Jv, compute_uv=False)  # independent of the eigen-decomposition
    assert np.allclose(np.sort(scale), np.sort(np.maximum(viewer.ellipsoid_scale * sv, 1e-4)), rtol=1e-6)
    assert np.allclose(ell[".position"]["keys"][i]["value"], arm.position(Q[i]), atol=1e-9)


def test_replay_accepts_a_log_object_and_subsamples(viewer, arm):
    t, Q = _trajectory(500)
    log = SimpleNamespace(t=t, q=Q, qdot=np.zeros_like(Q), distance=np.full(len(t), 0.3),
                          singular_values=np.ones((len(t), 6)))
    traj = viewer.replay(log, max_frames=50)
    assert len(traj) == 500 and traj.distance is not None
    clips = {a["path"]: a["clip"] for a in _animation(viewer)["animations"]}
    keys = clips["/meshcat/pnskit/marker"]["tracks"][0]["keys"]
    assert len(keys) == 50
    assert math.isclose(keys[-1]["time"] / 30.0, t[-1] - t[0])
    viewer.replay({"t": t[:5], "q": Q[:5]})  # a mapping works too


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(t=np.linspace(0, 1, 5), q=np.zeros((5, 7))),  # wrong width
        dict(t=np.linspace(0, 1, 4), q=np.zeros((5, 8))),  # t/q mismatch
        dict(t=np.r_[0.0, 0.5, 0.5, 1.0, 2.0], q=np.zeros((5, 8))),  # not increasing
        dict(t=np.linspace(0, 1, 5), q=np.r_[np.zeros((4, 8)), np.full((1, 8), np.nan)]),  # NaN
        dict(t=np.linspace(0, 1, 5), q=np.zeros((5, 8)), distance=np.r_[np.zeros(4), np.nan]),
    ],
)
def test_replay_rejects_bad_input(viewer, kwargs):
    t = kwargs.pop("t")
    q = kwargs.pop("q")
    with pytest.raises(ValueError):
        viewer.replay(t, q, **kwargs)


def test_replay_rejects_log_without_q(viewer):
    with pytest.raises(ValueError, match="t and q"):
        viewer.replay(SimpleNamespace(t=np.arange(3.0)))


# --------------------------------------------------------------- ellipsoid
def test_ellipsoid_matches_svd_and_is_a_rotation(arm):
    rng = np.random.default_rng(3)
    for q in arm.random_configuration(rng, n=20):
        J = arm.jacobian(q)
        ell = translational_ellipsoid(J, arm.position(q))
        assert np.allclose(ell.radii, np.linalg.svd(J[:3], compute_uv=False), atol=1e-10)
        assert np.isclose(np.linalg.det(ell.axes), 1.0)
        T = ellipsoid_transform(ell, scale=0.5)
        A = T[:3, :3]
        assert np.allclose(A @ A.T, 0.25 * J[:3] @ J[:3].T, atol=1e-9)


def test_ellipsoid_flattens_on_L2(arm):
    q = np.zeros(arm.nq)  # L2: SH = UA = EL = 0 (straight up)
    assert "L2" in [m.name for m in PUBLISHED if m.contains(q)]
    ell = translational_ellipsoid(arm.jacobian(q), arm.position(q))
    assert ell.radii[-1] < 1e-12 < ell.radii[0]


def test_ellipsoid_rejects_bad_jacobian():
    with pytest.raises(ValueError):
        translational_ellipsoid(np.full((6, 8), np.nan), np.zeros(3))
    with pytest.raises(ValueError):
        translational_ellipsoid(np.zeros((2, 8)), np.zeros(3))


# ----------------------------------------------------------------- nearness
def test_manifold_distance_is_min_over_manifolds(arm):
    Q = arm.random_configuration(5, n=30)
    for manifolds in (PUBLISHED, default_manifolds()):
        d, names = manifold_distance(Q, manifolds)
        brute = np.stack([m.distance(Q)[0] for m in manifolds], axis=1)
        assert np.allclose(d, brute.min(axis=1))
        assert names == [manifolds[i].name for i in brute.argmin(axis=1)]
    assert np.allclose(manifold_distance(Q)[0], manifold_distance(Q, default_manifolds())[0])
    # the default map includes Table 1, so it is never farther
    assert np.all(manifold_distance(Q)[0] <= manifold_distance(Q, PUBLISHED)[0] + 1e-12)
    with pytest.raises(ValueError):
        manifold_distance(np.zeros((2, 7)))


def test_sigma_ratio_zero_on_singularity(arm):
    r = sigma_ratio(arm, np.vstack([np.zeros(8), arm.random_configuration(1)]))
    assert r[0] < 1e-12 and 0 < r[1] <= 1


def test_nearness_colours_ends_and_bad_input():
    c = nearness_colours(np.array([0.0, 0.25, 0.5, 2.0]), 0.5)
    assert c[0, 0] > 0.8 and c[0, 1] < 0.2  # red
    assert c[2, 1] > c[2, 0] and np.allclose(c[2], c[3])  # green, saturated
    with pytest.raises(ValueError):
        nearness_colours(np.array([np.nan]), 0.5)
    with pytest.raises(ValueError):
        nearness_colours(np.array([0.1]), 0.0)


# ------------------------------------------------------------------ gallery
def test_gallery_one_member_per_manifold_with_paper_figures(arm):
    entries = singular_gallery()
    names = [e.label for e in entries]
    assert names[:10] == [m.name for m in PUBLISHED]
    try:
        from pnskit.singularity.complete import COMPLETE
    except ImportError:
        COMPLETE = ()
    extra = [m.name for m in COMPLETE if m.name not in {p.name for p in PUBLISHED}]
    assert names[10:] == extra
    by = {e.label: e for e in entries}
    ix = {j: arm.joint_index(j) for j in arm.joint_names}
    q = by["L1"].q
    assert np.allclose([q[ix["SH"]], q[ix["UA"]], q[ix["EL"]]], [0, math.pi / 2, -math.pi / 2])
    q = by["L4"].q
    d = arm_lengths(arm)
    assert np.allclose([q[ix["SH"]], q[ix["UA"]], q[ix["EL"]]], [math.pi / 2, math.pi / 2, -math.atan(d["d3"] / d["d4"])])
    for m in list(PUBLISHED) + [m for m in COMPLETE if m.name in extra]:
        assert m.contains(by[m.name].q, 1e-9)
        # independent: the SVD of J at E has lost rank
        s = np.linalg.svd(arm.jacobian(by[m.name].q), compute_uv=False)
        assert s[-1] / s[0] < 1e-9, m.name


def test_gallery_scene_and_export(arm, tmp_path):
    v = ArmViewer(arm, serve=False)
    entries = v.show_gallery()
    for e in entries:
        assert _node(v, f"meshcat/pnskit/gallery/{e.label}/robot/visuals/E_0").transform is not None
        assert _node(v, f"meshcat/pnskit/gallery/{e.label}/label").object is not None
    path = v.export_html(tmp_path / "gallery.html")
    assert path.stat().st_size > 500_000
    with pytest.raises(ValueError):
        v.show_gallery([])


# --------------------------------------------------------------- HTML export
def _embedded_commands(html):
    block = html.split("var pnskitCommands = [", 1)[1].split("];", 1)[0]
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([A-Za-z0-9+/=]+)"', block)]


def test_export_is_self_contained_with_animation_last(viewer, tmp_path):
    t, Q = _trajectory()
    viewer.replay(t, Q)
    path = viewer.export_html(tmp_path / "sub" / "replay.html")
    html = path.read_text()
    assert not re.search(r"<script[^>]*\bsrc=", html, re.I), "an external script is referenced"
    assert not re.search(r"""(src|href)\s*=\s*["']?https?:""", html, re.I)
    assert "new MeshCat.Viewer" in html and meshcat_viewer_js()[:2000] in html
    cmds = _embedded_commands(html)
    types = [c["type"] for c in cmds]
    assert types[-1] == "set_animation" and types.count("set_animation") == 1
    assert types.index("set_animation") > max(i for i, k in enumerate(types) if k == "set_object")


def test_html_from_static_moves_animation_after_objects():
    def fetch(d):
        return f'fetch("data:application/octet-binary;base64,{base64.b64encode(umsgpack.packb(d)).decode()}")'

    static = "\n".join([fetch({"type": "set_animation", "path": ""}), fetch({"type": "set_object", "path": "/a"}),
                        fetch({"type": "set_transform", "path": "/a"})])
    cmds = _embedded_commands(html_from_static(static))
    assert [c["type"] for c in cmds] == ["set_object", "set_transform", "set_animation"]


def test_live_server_on_loopback(arm, tmp_path):
    with ArmViewer(arm) as v:  # starts meshcat's server (zmq + web) as a child process
        assert v.url.startswith("http://127.0.0.1:")
        t, Q = _trajectory(10)
        v.replay(t, Q)
        html = v.export_html(tmp_path / "live.html").read_text()
        types = [c["type"] for c in _embedded_commands(html)]
        assert types[-1] == "set_animation" and "set_object" in types
        proc = v.vis.window.server_proc
    assert proc.poll() is not None  # close() stopped it


def test_second_viewer_connects_to_a_running_server(arm):
    with ArmViewer(arm) as v:
        with ArmViewer(arm, zmq_url=v.vis.window.zmq_url, root="second") as w:
            assert w.url == v.url and w.vis.window.server_proc is None
            w.display(np.zeros(8))
        assert v.vis.window.server_proc.poll() is None  # closing the client left the server up


def test_replay_single_sample_and_nan_distance_from_a_log(viewer):
    traj = viewer.replay(np.array([0.0]), np.zeros((1, 8)))
    assert len(traj) == 1
    t, Q = _trajectory(6)
    log = SimpleNamespace(t=t, q=Q, distance=np.full(6, np.nan))  # a log of an arm without a map
    traj = viewer.replay(log)
    assert traj.distance is None  # dropped, the viewer's own nearness is used
    clips = {a["path"]: a["clip"] for a in _animation(viewer)["animations"]}
    colour = {tr["name"]: tr for tr in clips["/meshcat/pnskit/marker/<object>"]["tracks"]}[".material.color"]
    expected = nearness_colours(manifold_distance(Q)[0], viewer.distance_scale)
    assert np.allclose([k["value"] for k in colour["keys"]], expected)


def test_replay_of_a_planner_log(viewer, arm):
    planner = pytest.importorskip("pnskit.control")
    t, Q = _trajectory(8)
    n = len(t)
    sv = np.array([np.linalg.svd(arm.jacobian(q), compute_uv=False) for q in Q])
    log = planner.Log(t=t, q=Q, qdot=np.zeros_like(Q), qddot=np.zeros_like(Q), singular_values=sv,
                      nearest_manifold=np.array([""] * n), distance=np.linspace(0.0, 1.0, n),
                      task_error=np.zeros(n), tracking_error=np.zeros(n), position=np.zeros((n, 3)),
                      active_constraints=np.array([""] * n), dropped_constraints=np.array([""] * n),
                      xdot=np.zeros((n, 6)), method="pinv", joint_names=arm.joint_names)
    traj = viewer.replay(log)
    assert np.allclose(traj.distance, log.distance) and traj.singular_values.shape == (n, 6)


def test_viewer_needs_visual_source_and_sane_scales(arm):
    bare = type(arm).from_model(arm.model)
    with pytest.raises(ValueError, match="visual_model"):
        ArmViewer(bare, serve=False)
    with pytest.raises(ValueError, match="ellipsoid_scale"):
        ArmViewer(arm, serve=False, ellipsoid_scale=-1.0)
    with pytest.raises(ValueError, match="distance_scale"):
        ArmViewer(arm, serve=False, distance_scale=float("nan"))
    with pytest.raises(ValueError, match="centre"):
        ArmViewer(arm, serve=False, centre=[0.0, 0.0])


# ------------------------------------------------------------------- ghost
def _visible(viewer, path):
    """The last ``visible`` property set on a node."""
    props = [_unpack(p) for p in _node(viewer, path).properties]
    return [p["value"] for p in props if p["property"] == "visible"][-1]


def test_replay_with_a_translucent_ghost_of_another_run(arm):
    viewer = ArmViewer(arm, serve=False)
    t, Q = _trajectory(30)
    t_g = np.linspace(0.0, 2.0, 12)  # the ghost has its own times
    Q_g = Q[np.linspace(0, len(Q) - 1, 12).round().astype(int)] + 0.05
    viewer.replay(t, Q, ghost={"t": t_g, "q": Q_g})
    vm = viewer.visual_model
    g = vm.geometryObjects[3]
    # the ghost's visuals exist and are translucent
    obj = _unpack(_node(viewer, f"meshcat/pnskit/ghost/visuals/{g.name}").object)
    material = obj["object"]["materials"][0]
    assert material["transparent"] and material["opacity"] == pytest.approx(0.35)
    clips = {a["path"]: a["clip"] for a in _animation(viewer)["animations"]}
    main = {tr["name"]: tr for tr in clips[f"/meshcat/pnskit/arm/visuals/{g.name}"]["tracks"]}
    ghost = {tr["name"]: tr for tr in clips[f"/meshcat/pnskit/ghost/visuals/{g.name}"]["tracks"]}
    assert len(main[".position"]["keys"]) == len(t) and len(ghost[".position"]["keys"]) == len(t_g)
    fps = clips[f"/meshcat/pnskit/ghost/visuals/{g.name}"]["fps"]
    assert np.allclose([k["time"] / fps for k in ghost[".position"]["keys"]], t_g)
    # independent: the ghost's placement at a middle sample is Pinocchio's at Q_g
    i = 5
    vd, data = vm.createData(), arm.model.createData()
    pin.forwardKinematics(arm.model, data, Q_g[i])
    pin.updateGeometryPlacements(arm.model, data, vm, vd)
    assert np.allclose(ghost[".position"]["keys"][i]["value"], vd.oMg[vm.getGeometryId(g.name)].translation, atol=1e-6)
    assert _node(viewer, "meshcat/pnskit/ghost_path/line").object is not None
    # a later replay without a ghost hides it; a log object and a (t, q) tuple work too
    viewer.replay(t, Q)
    assert _visible(viewer, "meshcat/pnskit/ghost") is False
    viewer.replay(SimpleNamespace(t=t, q=Q), ghost=(t_g, Q_g))
    assert _visible(viewer, "meshcat/pnskit/ghost") is True


@pytest.mark.parametrize("ghost,colour", [
    ({"t": np.linspace(0, 1, 5), "q": np.zeros((5, 7))}, (0.5, 0.5, 0.5, 0.3)),  # wrong width
    (np.zeros((5, 8)), (0.5, 0.5, 0.5, 0.3)),  # an array alone has no times
    ({"t": np.linspace(0, 1, 5), "q": np.zeros((5, 8))}, (0.5, 0.5, 2.0, 0.3)),  # colour out of range
])
def test_replay_rejects_a_bad_ghost(viewer, ghost, colour):
    t, Q = _trajectory(5)
    with pytest.raises(ValueError):
        viewer.replay(t, Q, ghost=ghost, ghost_colour=colour)
