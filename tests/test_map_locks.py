"""Which joints the map of an arm's avoidance layer locks, and locking a joint that shares a link's name.

Found by probing example-robot-data's arms loaded from their URDFs:

* ``talos_left_arm.urdf`` ends on a gripper link moved by ``gripper_left_joint``. The mapper locks
  joints named like grippers, so the avoidance layer got the map of the arm *without* that joint
  while the controller moves it: on that map's "family" σ_min/σ_max of the controlled arm is 0.023,
  and the braking sphere stopped a conditioned joint path there (s = 0 for the whole run, 2 s late).
  The avoidance layer now locks only joints that do not move the end frame.
* ``so100.urdf`` has a link and a joint both named ``gripper``: locking the joint made Pinocchio's
  ``buildReducedModel`` raise "Several frames match the filter" from inside ``map_arm``, which
  ``map_for_arm`` swallowed — no map, the manipulability gradient instead, without a word.

Oracles: Pinocchio's Jacobian of the full model (the column a locked joint contributes; the
reduced arm's J against the full one's columns at the locked value).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pnskit
from pnskit.avoidance.defaults import avoidance_locks
from pnskit.singularity.mapper import task_joints
from pnskit.singularity.singular_map import reduce_arm

erd = pytest.importorskip("example_robot_data")


def _urdf(rel: str):
    path = Path(erd.getModelPath(rel)) / rel
    return pnskit.load_robot(str(path))


def test_the_avoidance_map_keeps_a_gripper_joint_that_moves_the_end_frame():
    arm = _urdf("talos_data/robots/talos_left_arm.urdf")
    j = arm.joint_index("gripper_left_joint")
    Q = arm.random_configuration(np.random.default_rng(0), 5)
    assert min(float(np.linalg.norm(arm.jacobian(q)[:, j])) for q in Q) > 0.1  # it moves the end frame
    assert "gripper_left_joint" in task_joints(arm, arm.end_frame)[0]  # the mapper's default locks it
    assert avoidance_locks(arm) == {"locked_joints": ()}  # the avoidance layer's map does not
    for name in ("ur5", "panda"):  # arms without such a joint keep the default (and its cache file)
        assert avoidance_locks(pnskit.load_robot(name)) == {}


def test_a_joint_locked_beside_a_link_of_the_same_name_reduces():
    arm = _urdf("so_arm_description/urdf/so100.urdf")
    assert sum(f.name == "gripper" for f in arm.model.frames) == 2  # the link and the joint
    mapped, keep = reduce_arm(arm, ["gripper"], [0.3], "jaw")
    assert mapped.joint_names == arm.joint_names[:5] and list(keep) == [0, 1, 2, 3, 4]
    assert [f.name for f in mapped.model.frames].count("gripper") == 2  # the names are kept
    rng = np.random.default_rng(1)
    for q in arm.random_configuration(rng, 4):
        q[5] = 0.3
        np.testing.assert_allclose(mapped.jacobian(q[:5]), arm.jacobian(q)[:, :5], atol=1e-12)


def test_a_failed_mapping_is_reported(monkeypatch, tmp_path):
    """Where the mapper raises, ``map_for_arm`` says so (a MapWarning naming the arm and the error)
    before the avoidance layer falls back to the manipulability gradient."""
    import pnskit.singularity.mapper as mapper
    from pnskit.avoidance import map_for_arm

    def broken(*args, **kwargs):
        raise RuntimeError("the mapper broke")

    monkeypatch.setattr(mapper, "map_for", broken)
    arm = pnskit.load_robot("ur5")
    with pytest.warns(pnskit.MapWarning, match="the mapper broke"):
        assert map_for_arm(arm, cache_dir=tmp_path) is None
    with pytest.warns(pnskit.MapWarning):
        solver = pnskit.PNS(arm, avoid_singularities=True)
    res = solver.step(arm.neutral() + 0.3, np.r_[0.01, 0, 0, 0, 0, 0], qdot_prev=np.zeros(arm.nq), dt=1e-3)
    assert np.isfinite(res.qdot).all()
