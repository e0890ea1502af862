"""Search and family discovery on RTR⁶, UR5 and Panda; determinism; the Dask path."""

import numpy as np
import pytest

from pnskit.robots import load_robot
from pnskit.singularity import discover, relative_min_singular_values
from pnskit.singularity.complete import COMPLETE, MISSING
from pnskit.singularity.discover import analyse_members
from pnskit.singularity.search import run_search, search_starts

UR5 = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")




def _ur5_lengths(arm):
    """a2, a3, d5 of UR5 read from the model's joint placements [m]."""
    t = {arm.model.names[i]: np.array(arm.model.jointPlacements[i].translation) for i in range(1, arm.model.njoints)}
    return t["elbow_joint"][2], t["wrist_1_joint"][2], t["wrist_3_joint"][2]


def _ur5_conditions(arm, Q):
    """Known analytic factors of det J for UR5 (shoulder, elbow, wrist), URDF joint names."""
    a2, a3, d5 = _ur5_lengths(arm)
    q2, q3, q4, q5 = Q[:, 1], Q[:, 2], Q[:, 3], Q[:, 4]
    shoulder = a2 * np.cos(q2) + a3 * np.cos(q2 + q3) - d5 * np.sin(q2 + q3 + q4)
    return np.abs(shoulder), np.abs(np.sin(q3)), np.abs(np.sin(q5))


def test_search_on_rtr6_is_classified_by_complete(rtr6):
    res = search_starts(rtr6, range(12), seed=7)
    S = res.singular_configurations
    assert len(S) >= 10
    assert relative_min_singular_values(rtr6, S).max() <= 1e-8
    assert all(any(m.contains(q, 1e-6) for m in COMPLETE) for q in S)
    # TR, TL, WP are never moved by the search (they cannot change the rank)
    assert set(res.joints) == {"SH", "UA", "EL", "LA", "WT"}


def test_discover_recovers_the_wrist_relations(rtr6):
    # ≥ 60 members per branch: the WE relations need a 57-term basis
    Q = np.vstack([m.sample(100 * len(m.branches), i) for i, m in enumerate(MISSING)])
    fams = [f for f in discover(rtr6, configurations=Q) if f.count >= 150]
    assert len(fams) == 4
    by_pins = {tuple(sorted(f.pinned)): f for f in fams}
    assert all(f.dimension == 5 for f in fams)
    assert all(set(f.free) == {"TR", "TL", "WP"} for f in fams)
    # W0 / W90 share the pinned joints (SH, WT); their relations differ by d4/d3 = 4/3
    sh = [f for f in fams if set(f.pinned) == {"SH", "WT"}]
    assert len(sh) == 2
    w90 = next(f for f in sh if any(abs(abs(v) - np.pi / 2) < 1e-6 for v in f.pinned["SH"]))
    text = w90.relations[0]
    assert "0.75·cos UA·sin LA" in text and "sin EL·cos LA" in text
    assert {"EL", "WT"} in [set(f.pinned) for f in fams]
    assert by_pins  # deterministic dict of families


def test_discover_ur5_recovers_shoulder_elbow_wrist(ur5):
    rng = np.random.default_rng(0)
    a2, a3, d5 = _ur5_lengths(ur5)
    # members of the three analytic families (generated from the formulas, then *checked* by SVD)
    Q = rng.uniform(-np.pi, np.pi, size=(180, 6))
    Q[:60, 2] = rng.choice([0.0, np.pi], 60)  # elbow
    Q[60:120, 4] = rng.choice([0.0, np.pi], 60)  # wrist
    q3, q4 = Q[120:, 2], Q[120:, 3]  # shoulder: solve for q2
    Q[120:, 1] = np.arctan2(a2 + a3 * np.cos(q3) - d5 * np.sin(q3 + q4), a3 * np.sin(q3) + d5 * np.cos(q3 + q4))
    assert relative_min_singular_values(ur5, Q, "tool0").max() < 1e-9
    fams = discover(ur5, frame="tool0", configurations=Q)
    pinned = {tuple(f.pinned): f for f in fams}
    assert set(pinned[("elbow_joint",)].free) == set(UR5) - {"elbow_joint"}
    assert set(pinned[("wrist_2_joint",)].free) == set(UR5) - {"wrist_2_joint"}
    shoulder = pinned[()]
    assert set(shoulder.related) == {"shoulder_lift_joint", "elbow_joint", "wrist_1_joint"}
    assert set(shoulder.free) == {"shoulder_pan_joint", "wrist_2_joint", "wrist_3_joint"}
    assert all(f.dimension == 5 for f in fams)
    assert not shoulder.relations[0].startswith("(no relation")
    # closed form: cos q2 + (a3/a2) cos(q2+q3) − (d5/a2) sin(q2+q3+q4) = 0
    closed = shoulder.closed_form()
    assert "cos(elbow_joint + shoulder_lift_joint)" in closed
    assert "sin(elbow_joint + shoulder_lift_joint + wrist_1_joint)" in closed
    import re

    coef = {m.group(2): float(m.group(1)) for m in re.finditer(r"([-+]?\d*\.\d+)\*((?:sin|cos)\([^)]*\))", closed)}
    assert abs(coef["cos(elbow_joint + shoulder_lift_joint)"] - a3 / a2) < 1e-5
    assert abs(coef["sin(elbow_joint + shoulder_lift_joint + wrist_1_joint)"] + d5 / a2) < 1e-5
    assert abs(coef["cos(shoulder_lift_joint)"] - 1.0) < 1e-9


def test_search_ur5_lands_on_the_analytic_conditions(ur5):
    res = search_starts(ur5, range(10), seed=1, frame="tool0")
    S = res.singular_configurations
    assert len(S) >= 8
    cond = np.min(np.stack(_ur5_conditions(ur5, S)), axis=0)
    assert cond.max() < 1e-7


def test_panda_families_have_dimension_five():
    panda = load_robot("panda")
    res = search_starts(panda, range(8), seed=2, frame=panda.end_frame)
    S = res.singular_configurations
    assert len(S) >= 6
    a = analyse_members(panda, S, panda.end_frame)
    # 6 × 7 Jacobian of rank 5: codimension 2 → 5-dimensional families
    assert np.all(a.dimension[a.corank == 1] == 5)
    fams = discover(panda, frame=panda.end_frame, configurations=S)
    assert sum(f.count for f in fams) == len(S)


def test_same_seed_same_result_whatever_the_workers():
    a = run_search("rtr6", starts=6, seed=4, workers=1, chunk=4)
    b = run_search("rtr6", starts=6, seed=4, workers=2, chunk=2)
    assert np.array_equal(a.start_ids, b.start_ids)
    assert np.array_equal(a.configurations, b.configurations)


def test_dask_local_cluster_matches_in_process():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            seen = []
            res = run_search("rtr6", starts=6, seed=5, scheduler=client, chunk=2, progress=lambda d, t: seen.append(d))
            workers = len(client.scheduler_info()["workers"])
        # the CLI path: --scheduler ADDRESS (its own client, same cluster)
        from typer.testing import CliRunner

        from pnskit.cli import app

        cli = CliRunner().invoke(app, ["map", "--search", "--starts", "4", "--chunk", "2", "--seed", "5",
                                       "--scheduler", cluster.scheduler_address])
        assert cli.exit_code == 0, cli.output
        assert "Dask scheduler" in cli.output and "by COMPLETE: 100.0%" in cli.output
    ref = run_search("rtr6", starts=6, seed=5, workers=1, chunk=6)
    assert workers == 2
    assert seen[-1] == 6
    assert np.array_equal(res.configurations, ref.configurations)


def test_bad_input(rtr6):
    with pytest.raises(ValueError, match="unknown frame"):
        discover(rtr6, frame="nope", configurations=np.zeros((1, 8)))
    with pytest.raises(ValueError, match="non-finite"):
        discover(rtr6, configurations=np.full((2, 8), np.nan))
    with pytest.raises(ValueError, match=r"shape \(N, 8\)"):
        discover(rtr6, configurations=np.zeros((2, 6)))
    with pytest.raises(ValueError, match="starts"):
        discover(rtr6, starts=0)
    with pytest.raises(ValueError, match="unknown robot"):
        run_search("kuka", starts=1)
    with pytest.raises(ValueError, match="unknown joint"):
        run_search("rtr6", starts=1, joints=["XX"])
