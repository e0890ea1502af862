"""Arguments of the wrong kind are refused where they are given, with an InputError naming them.

Found by a probe on cases no test listed: a string or a list as the run's duration or the rate
raised numpy's TypeError from deep inside; ``duration=True`` ran for 1 s; a reference's start
with a NaN ran to COMPLETED with a NaN tracking error on every tick, a 4 × 4 matrix or ``None``
as its start raised an AttributeError at the first tick; a negative or NaN gain was accepted
(positive feedback, or a NaN twist reported as the twist's fault); complex q and twists lost
their imaginary part with only numpy's warning; ``avoid_singularities="yes"`` was read as true.
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

import pnskit
from pnskit.control import Planner
from pnskit.control.reference import Circle, ConstantTwist, JointPath, PoseTarget, StraightLine
from pnskit.errors import InputError

Q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
TWIST = np.r_[0.05, 0.0, 0.0, 0.0, 0.0, 0.1]


@pytest.fixture(scope="module")
def solver(arm):
    return pnskit.PNS(arm, avoid_singularities=True)


@pytest.mark.parametrize("duration", ["1", [1.0], True, np.array(1.0), None, 0.0, -1.0, np.inf, np.nan])
def test_a_run_duration_that_is_not_a_positive_number_is_refused(arm, solver, duration):
    with pytest.raises(InputError, match="duration"):
        Planner(arm, solver, monitor=None).run(Q0, lambda t: TWIST, duration=duration)


@pytest.mark.parametrize(("field", "value"), [("rate", "1000"), ("rate", 0.0), ("rate", True),
                                              ("max_delay", "1"), ("max_delay", -0.1),
                                              ("clip_to_limits", "no"), ("pause_gc", 1)])
def test_planner_options_of_the_wrong_kind_are_refused(arm, solver, field, value):
    with pytest.raises(InputError, match=field):
        Planner(arm, solver, **{field: value})


def test_numpy_numbers_are_numbers(arm, solver):
    planner = Planner(arm, solver, rate=np.int64(500), monitor=None, max_delay=np.float32(0.5))
    assert planner.dt == 0.002
    log = planner.run(Q0, lambda t: TWIST, duration=np.float64(0.1))
    assert log.completed and len(log.t) == 51


def test_an_array_twist_is_refused_with_the_reference_to_use(arm, solver):
    with pytest.raises(TypeError, match="ConstantTwist"):
        Planner(arm, solver, monitor=None).run(Q0, TWIST, duration=1.0)


def _references(arm, start, gain=0.0, duration=0.5):
    """One of each kind, small enough to follow in ``duration`` (5 mm from E's position at Q0)."""
    p = arm.placement(Q0).translation
    return [
        lambda: ConstantTwist(start=start, twist_value=TWIST, duration=duration, gain=gain),
        lambda: StraightLine(start=start, end=p + [0.005, 0.0, 0.0], duration=duration, gain=gain),
        lambda: Circle(start=start, centre=p + [0.005, 0.0, 0.0], duration=duration, gain=gain),
        lambda: PoseTarget(goal=start, duration=duration, gain=gain),
    ]


@pytest.mark.parametrize("kind", range(4))
@pytest.mark.parametrize("bad", ["nan", "matrix", "none", "not a rotation"])
def test_a_reference_placement_that_is_not_a_finite_rigid_placement_is_refused(arm, kind, bad):
    P = arm.placement(Q0)
    start = {"nan": pin.SE3(P.rotation, np.r_[np.nan, 0.0, 0.0]), "matrix": P.homogeneous, "none": None,
             "not a rotation": pin.SE3(2.0 * P.rotation, P.translation)}[bad]
    with pytest.raises(InputError, match="start|goal"):
        _references(arm, start)[kind]()


@pytest.mark.parametrize("kind", range(4))
@pytest.mark.parametrize(("gain", "duration"), [(-10.0, 0.5), (np.nan, 0.5), ("1", 0.5), (1.0, 0.0), (1.0, "1")])
def test_a_reference_gain_or_duration_that_is_not_usable_is_refused_where_it_is_made(arm, kind, gain, duration):
    with pytest.raises(InputError, match="gain|duration"):
        _references(arm, arm.placement(Q0), gain, duration)[kind]()


def test_a_joint_path_checks_its_timing(arm):
    with pytest.raises(InputError, match="gain"):
        JointPath(duration=1.0, gain=-1.0, arm=arm, q_start=Q0, q_end=Q0 + 0.1)


def test_valid_references_still_run(arm, solver):
    for make in _references(arm, arm.placement(Q0), gain=10.0, duration=0.5):
        ref = make()
        assert isinstance(ref.duration, float) and ref.gain > 0.0
        assert Planner(arm, solver, monitor=None).run(Q0, ref).completed


def test_complex_inputs_are_refused_not_cast(arm, solver):
    ref = ConstantTwist(start=arm.placement(Q0), twist_value=TWIST, duration=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's ComplexWarning would be the old behaviour
        with pytest.raises(InputError, match="q0 must be real"):
            Planner(arm, solver, monitor=None).run(Q0 + 0.5j, ref)
        with pytest.raises(InputError, match="twist_value must be real"):
            ConstantTwist(start=arm.placement(Q0), twist_value=TWIST + 1j, duration=0.5)
        with pytest.raises(InputError, match="must be real"):
            solver.step(Q0.astype(complex), TWIST)


@pytest.mark.parametrize("flag", ["yes", 1, None])
def test_avoid_singularities_must_be_a_bool(arm, flag):
    with pytest.raises(InputError, match="avoid_singularities"):
        pnskit.PNS(arm, avoid_singularities=flag)
