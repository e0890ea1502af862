"""The planners' typed options: MotionOptions, PathOptions and the ValidityOptions they share.

Each bad field is refused by name; the flat keywords of the previous release give the same
trajectory as the options object (array bytes compared), with one DeprecationWarning; the
validity criteria of one ValidityOptions reach both planners (the start's σ ratio from numpy's
SVD of Pinocchio's Jacobian, tests/oracles.py, decides which floor refuses it).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("ompl")
pytest.importorskip("toppra")

from oracles import sigma_ratios  # noqa: E402
from pnskit import InputError  # noqa: E402
from pnskit.control import StraightLine  # noqa: E402
from pnskit.plan import (  # noqa: E402
    MotionOptions,
    OMPLPlanner,
    PathOptions,
    PlanStatus,
    SingularCriterion,
    ValidityChecker,
    ValidityOptions,
    plan_motion,
    plan_path,
)
from pnskit.plan.tasks import load_walking_tasks  # noqa: E402


@pytest.mark.parametrize("cls, field, value", [
    (ValidityOptions, "ratio_min", 0.0), (ValidityOptions, "ratio_min", 1.0), (ValidityOptions, "ratio_min", "0.1"),
    (ValidityOptions, "singular", "sigma"), (ValidityOptions, "d_circ", 0.0), (ValidityOptions, "clearance", -1e-3),
    (ValidityOptions, "clearance", float("nan")),
    (MotionOptions, "planner", "Dijkstra"), (MotionOptions, "compiled_search", 1), (MotionOptions, "seed", -1), (MotionOptions, "seed", 1.5),
    (MotionOptions, "time_limit", 0.0), (MotionOptions, "resolution", float("inf")), (MotionOptions, "rate", -5.0),
    (MotionOptions, "velocity_scale", 1.5), (MotionOptions, "acceleration_scale", 0.0),
    (MotionOptions, "escape_radius", -0.1), (MotionOptions, "validity", {"clearance": 0.01}),
    (PathOptions, "seed", -2), (PathOptions, "rate", 0.0), (PathOptions, "velocity_scale", 0.0),
    (PathOptions, "escape_radius", float("nan")), (PathOptions, "step_length", 0.0), (PathOptions, "beam", 0),
    (PathOptions, "beam", 2.5), (PathOptions, "smoothing_sweeps", -1), (PathOptions, "restarts", True),
    (PathOptions, "position_tolerance", -1e-4), (PathOptions, "validity", None),
])
def test_each_bad_field_is_refused_by_name(cls, field, value):
    with pytest.raises(InputError, match=field if field != "planner" else "unknown planner"):
        cls(**{field: value})


def test_strings_become_enums_and_the_checker_is_built_from_the_options(arm):
    assert MotionOptions(planner="KPIECE1").planner is OMPLPlanner.KPIECE1
    assert ValidityOptions(singular="none").singular is SingularCriterion.NONE
    assert PathOptions(beam=12.0).beam == 12 and isinstance(PathOptions(beam=12.0).beam, int)
    for cls in (MotionOptions, PathOptions):  # both seeds take an integral float, as an int
        assert cls(seed=3.0).seed == 3 and isinstance(cls(seed=3.0).seed, int)
    criteria = ValidityOptions(ratio_min=0.02, singular="none", clearance=0.01)
    checker = ValidityChecker.from_options(arm, (), criteria)
    assert checker.options == criteria and checker.singular is SingularCriterion.NONE
    assert ValidityChecker.from_options(arm).options == ValidityOptions()  # the planners' defaults: 5 mm
    q = arm.neutral()  # the home pose lies on the map: conditioned only without a singularity criterion
    assert checker.conditioned(q)[0] and not ValidityChecker.from_options(arm).conditioned(q)[0]
    with pytest.raises(InputError, match="ValidityOptions"):
        ValidityChecker.from_options(arm, (), {"ratio_min": 0.02})


def _digest(traj) -> tuple:
    return traj.status, traj.t.tobytes(), traj.q.tobytes(), traj.qdot.tobytes(), traj.qddot.tobytes()


def _cheap_pair(arm):
    checker = ValidityChecker(arm)
    near = lambda q: np.clip(q + 0.05, arm.lower, arm.upper)  # noqa: E731
    q0 = next(q for q in arm.random_configuration(np.random.default_rng(4), 200)
              if checker.is_valid(q) and checker.is_valid(near(q)))
    return q0, near(q0)


def test_flat_keywords_give_the_options_trajectory_and_warn_once(arm):
    qa, qb = _cheap_pair(arm)
    options = MotionOptions(seed=3, rate=500.0, velocity_scale=0.5,
                            validity=ValidityOptions(ratio_min=6e-3, clearance=0.01))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the options object: no warning at all
        new = plan_motion(arm, qa, qb, options=options)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = plan_motion(arm, qa, qb, seed=3, rate=500.0, velocity_scale=0.5, ratio_min=6e-3, clearance=0.01)
    deprecations = [w for w in caught if issubclass(w.category, DeprecationWarning)]
    assert len(deprecations) == 1 and deprecations[0].filename == __file__  # points at the caller
    text = str(deprecations[0].message)
    assert "MotionOptions.seed" in text and "MotionOptions.validity.clearance" in text
    assert new.success and len(new.t) > 2 and _digest(old) == _digest(new)
    assert new.info["clearance"] == 0.01 and new.info["ratio_min"] == 6e-3 and new.info["dt"] == pytest.approx(2e-3)
    assert not _digest(plan_motion(arm, qa, qb)) == _digest(new)  # the options did change the plan


def test_plan_path_flat_keywords_and_options_agree(arm):
    task = load_walking_tasks()[0]
    M = arm.placement(task.q0)
    ref = StraightLine(duration=0.5, start=M, end=M.translation + [0.0, 0.02, 0.0], profile="constant")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        new = plan_path(arm, task.q0, ref, (), PathOptions(seed=2, rate=500.0, validity=ValidityOptions(clearance=0.01)))
    with pytest.warns(DeprecationWarning, match="PathOptions.validity.clearance"):
        old = plan_path(arm, task.q0, ref, seed=2, rate=500.0, clearance=0.01)
    assert new.success and _digest(old) == _digest(new)
    assert new.info["options"]["validity"]["clearance"] == 0.01  # JSON values in info


def test_a_keyword_that_contradicts_the_options_is_an_error(arm):
    q = arm.neutral()
    with pytest.raises(InputError, match=r"seed=3 given as a keyword and MotionOptions\.seed = 2"):
        plan_motion(arm, q, q, options=MotionOptions(seed=2), seed=3)
    with pytest.raises(InputError, match=r"MotionOptions\.validity\.clearance = 0\.01"):
        plan_motion(arm, q, q, options=MotionOptions(validity=ValidityOptions(clearance=0.01)), clearance=0.02)
    with pytest.raises(InputError, match=r"PathOptions\.seed = 1"):
        plan_path(arm, q, None, options=PathOptions(seed=1), seed=2)
    with pytest.raises(TypeError, match="unexpected keyword argument 'beam'"):  # never a keyword of plan_path
        plan_path(arm, q, None, beam=16)
    with pytest.raises(TypeError, match="unexpected keyword argument 'speed'"):
        plan_motion(arm, q, q, speed=1.0)
    with pytest.raises(InputError, match="options must be a MotionOptions"):
        plan_motion(arm, q, q, options=PathOptions())
    with pytest.raises(InputError, match="a MotionOptions where the obstacles go"):
        plan_motion(arm, q, q, MotionOptions())
    q0, _ = _cheap_pair(arm)  # start = goal: answered without a search
    with pytest.warns(DeprecationWarning, match="MotionOptions.seed"):  # 0.1's options= beside a keyword
        merged = plan_motion(arm, q0, q0, options=MotionOptions(time_limit=5.0, seed=2), seed=2)
    assert merged.success and merged.info["seed"] == 2


def test_one_validity_options_reaches_both_planners(arm):
    """A floor just above the start's σ ratio refuses it in both planners (no escapes: escape_radius 0);
    just below it, the checker built from the same kind of options accepts it."""
    task = load_walking_tasks()[0]
    q0, ref = task.q0, task.reference(arm)
    r0 = float(sigma_ratios(arm, q0[None, :])[0])
    assert 1e-2 < r0 < 0.5
    q1 = np.clip(q0 + 0.05, arm.lower, arm.upper)
    strict = ValidityOptions(ratio_min=1.01 * r0)
    motion = plan_motion(arm, q0, q1, options=MotionOptions(escape_radius=0.0, validity=strict))
    path = plan_path(arm, q0, ref, options=PathOptions(escape_radius=0.0, validity=strict))
    assert motion.status is PlanStatus.START_INVALID and motion.reason == "start on the singular map"
    assert path.status is PlanStatus.START_INVALID and path.reason == "unavoidable singularity"
    loose = ValidityOptions(ratio_min=0.99 * r0)
    assert ValidityChecker.from_options(arm, (), loose).describe(q0) == ""
    assert ValidityChecker.from_options(arm, (), strict).describe(q0).startswith("on the singular map")
