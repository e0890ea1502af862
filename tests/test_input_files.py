"""Files, models and counts of the wrong kind give a pnskit error naming them, found by a probe on cases no
test listed: a malformed map file raised IndexError, TypeError, KeyError, ValueError or AttributeError; the
CLI printed tracebacks for a negative seed, a duplicated or complete lock list and a path it cannot write;
a lock list naming a joint twice or every joint, an unknown end frame or wrist centre, a zero joint axis
loaded (or failed deep in Pinocchio); a missing or truncated log and a trajectory header without its
fraction raised built-in errors; map_arm took 10.5 starts, 0 workers and negative counts; the residual of a
1e308 twist was NaN."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import pnskit
from pnskit.avoidance.defaults import map_for_arm
from pnskit.cli import app
from pnskit.control import Log, Planner
from pnskit.control.reference import ConstantTwist
from pnskit.errors import InputError, ModelError, PnskitError, UnknownFrameError, URDFError
from pnskit.plan import Trajectory
from pnskit.singularity import map_arm
from pnskit.singularity.singular_map import SingularMap

Q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])


@pytest.fixture(scope="module")
def panda_map():
    return map_for_arm(pnskit.load_robot("panda"))


@pytest.mark.parametrize("corrupt", [
    lambda d: d.__setitem__("families", "x"),
    lambda d: d["families"][0].pop("name"),
    lambda d: d["families"][0].__setitem__("dimension", "x"),
    lambda d: d["families"][0].__setitem__("pinned", None),
    lambda d: d.__setitem__("robot", 5),
    lambda d: d.__setitem__("locked_joints", [None]),
])
def test_a_malformed_map_file_is_refused_naming_the_file(tmp_path, panda_map, corrupt):
    d = json.loads(json.dumps(panda_map.to_dict()))
    corrupt(d)
    path = tmp_path / "broken.json"
    path.write_text(json.dumps(d))
    with pytest.raises(InputError) as info:
        SingularMap.load(path)
    assert str(path) in str(info.value)


def test_a_good_map_file_still_loads(tmp_path, panda_map):
    path = tmp_path / "good.json"
    path.write_text(json.dumps(panda_map.to_dict()))
    assert [f.name for f in SingularMap.load(path)] == [f.name for f in panda_map]


def test_a_map_without_families_loads_and_reports_no_distance(tmp_path, panda_map):
    """A search that found nothing (few starts) writes a map without families: it loads, and its distance is inf
    (an IndexError before)."""
    d = panda_map.to_dict()
    d["families"] = []
    path = tmp_path / "empty.json"
    path.write_text(json.dumps(d))
    empty = SingularMap.load(path)
    name, dist, direction = empty.distance(np.zeros(7))
    assert len(empty) == 0 and name == "" and dist == np.inf and not direction.any()


@pytest.mark.parametrize(("args", "expected"), [
    (["map", "--verify", "--seed", "-1"], "seed"),
    (["map", "--robot", "ur5", "--locked", "elbow_joint,elbow_joint"], "twice"),
    (["map", "--robot", "ur5", "--locked", "shoulder_pan_joint,shoulder_lift_joint,elbow_joint,wrist_1_joint,"
      "wrist_2_joint,wrist_3_joint"], "every joint"),
])
def test_the_cli_says_what_is_wrong_in_one_line(args, expected):
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 2, res.output
    assert expected in res.output and "Traceback" not in res.output


def test_the_cli_names_a_path_it_cannot_write(tmp_path):
    out = tmp_path / "taken"
    out.write_text("a file where the log's folder should go")
    res = CliRunner().invoke(app, ["run", "line_through_L2", "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert str(out) in res.output and "Traceback" not in res.output


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    (dict(locked_joints=["EL", "EL"]), InputError, "twice"),
    (dict(locked_joints=["TR", "TL", "SH", "UA", "EL", "LA", "WT", "WP"]), ModelError, "every joint"),
    (dict(end_frame="nosuch"), UnknownFrameError, "end_frame"),
    (dict(end_frame=""), UnknownFrameError, "end_frame"),
    (dict(wrist_centre="nosuch"), UnknownFrameError, "wrist_centre"),
])
def test_a_model_that_cannot_work_is_refused_at_load(kwargs, error, match):
    with pytest.raises(error, match=match):
        pnskit.load_arm(**kwargs)


def test_a_zero_joint_axis_is_refused(tmp_path):
    from pnskit.arm import default_urdf_path

    text = default_urdf_path().read_text()
    assert '<axis xyz="0 0 1"/>' in text
    path = tmp_path / "zero_axis.urdf"
    path.write_text(text.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', 1))
    with pytest.raises(URDFError, match="zero axis"):
        pnskit.load_arm(path)


def test_a_missing_or_truncated_log_is_refused(tmp_path, arm):
    ref = ConstantTwist(start=arm.placement(Q0), twist_value=np.r_[0.01, 0, 0, 0, 0, 0], duration=0.02)
    log = Planner(arm, pnskit.PNS(arm), monitor=None).run(Q0, ref)
    good = tmp_path / "good.npz"
    log.save(good)
    assert np.array_equal(Log.load(good).q, log.q)
    arrays = dict(np.load(good))
    arrays["q"] = arrays["q"][:3]
    bad = tmp_path / "bad.npz"
    np.savez(bad, **arrays)
    with pytest.raises(InputError, match="different lengths"):
        Log.load(bad)
    with pytest.raises(InputError, match="no such log file"):
        Log.load(tmp_path / "missing.npz")


def test_a_trajectory_header_without_its_fraction_is_refused(tmp_path, arm):
    from pnskit.plan import plan_motion

    traj = plan_motion(arm, Q0, Q0 + 0.05)
    path = tmp_path / "t.npz"
    traj.save(path)
    arrays = dict(np.load(path))
    meta = json.loads(str(arrays["meta"]))
    del meta["fraction"]
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(path, **arrays)
    with pytest.raises(InputError, match="fraction"):
        Trajectory.load(path)


@pytest.mark.parametrize("kwargs", [dict(starts=10.5), dict(seed=-1), dict(workers=0), dict(min_members=-1),
                                    dict(targeted=-1), dict(max_rounds=0), dict(target_coverage=1.5)])
def test_map_arm_refuses_counts_that_are_not_counts(kwargs):
    with pytest.raises(InputError, match=next(iter(kwargs))):
        map_arm(pnskit.load_robot("ur5"), progress=False, **kwargs)


def test_the_residual_of_a_huge_twist_is_a_number(arm):
    res = pnskit.PNS(arm).step(np.full(8, 0.2), np.full(6, 1e308))
    assert not np.isnan(res.task_error)
    assert np.isfinite(res.qdot).all()
    assert isinstance(res.task_error, float)


def test_every_refusal_here_is_a_pnskit_error():
    assert issubclass(InputError, PnskitError) and issubclass(UnknownFrameError, PnskitError)
