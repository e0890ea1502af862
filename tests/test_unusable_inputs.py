"""Inputs a probe of unlisted cases found taken as if valid, or refused by a raw error from deep inside: each is now
a pnskit error naming what is wrong. The simulated plant (MuJoCo reset huge commands with only a warning; a bool
timestep ran 1 s steps; a 1e-300 s timestep hung), the solver (1e300 weights gave a NaN command; a NaN rank_tol
divided by zero; numpy's float32 was refused), the planner (a plant's NaN velocity ran to COMPLETED), the planners'
options (a 1e300 s time limit failed the first plan; 1e-12 rad resolution and 10**12 sweeps hung), and files (a
scene's "false" allowed a collision, a map's NaN branch moved the nearest family, a corrupt log or spool raised
numpy's and json's errors)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import pnskit
from pnskit.cli import app
from pnskit.control import Log, Planner
from pnskit.control.plant import KinematicPlant
from pnskit.control.reference import ConstantTwist
from pnskit.errors import InputError, InputTypeError, LogNotFoundError
from pnskit.plan import MotionOptions, PathOptions, Trajectory, load_scene
from pnskit.singularity.singular_map import SingularMap

Q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
X = np.r_[0.0, 0.05, 0.0, 0.0, 0.0, 0.0]


def _line(arm, duration=0.05):
    return ConstantTwist(start=arm.placement(Q0), twist_value=np.r_[0.01, 0, 0, 0, 0, 0], duration=duration)


def test_the_mujoco_plant_refuses_what_mujoco_would_reset_or_run_forever(arm):
    pytest.importorskip("mujoco")
    from pnskit.sim import MujocoPlant

    plant = MujocoPlant(arm, gravity=False)
    plant.reset(Q0)
    zero = np.zeros(arm.nq)
    for q_cmd, qdot_cmd in ((np.full(arm.nq, 1e300), zero), (Q0, np.full(arm.nq, 1e12))):
        with pytest.raises(InputError, match="beyond 1e\\+10"):
            plant.step(q_cmd, qdot_cmd, 1e-3)  # MuJoCo returned the state of a zero command
    with pytest.raises(InputError, match="qdot0 has entries beyond"):
        plant.reset(Q0, np.full(arm.nq, 1e300))  # the next step came back near q = 0
    for bad in (True, "0.001"):
        with pytest.raises(InputError, match="dt must be a real number"):
            plant.step(Q0, zero, bad)  # True ran 1 s
    for timestep, match in ((True, "real number"), ("x", "real number"), (1e-300, r"in \[1e-06, 0.01\]"),
                            (1e300, r"in \[1e-06, 0.01\]")):
        with pytest.raises(InputError, match=f"timestep must be .*{match}"):
            MujocoPlant(arm, timestep=timestep)  # 1e-300 hung in the first step
    with pytest.raises(InputTypeError, match="pnskit Arm"):
        MujocoPlant(None)
    assert plant.step(Q0, zero, 1e-3).q.shape == (arm.nq,)  # a good step still runs


def test_the_solver_refuses_weights_and_tolerances_it_cannot_use_and_takes_numpy_scalars(arm):
    with pytest.raises(InputError, match="weights must be positive and in"):
        pnskit.PNS(arm, weights=[1e300] * arm.nq)  # B² overflowed: a NaN command, status CLOSED_FORM
    for rank_tol in (float("nan"), -1.0, 0.0, "x"):
        with pytest.raises(InputError, match="rank_tol"):
            pnskit.PNS(arm, rank_tol=rank_tol)  # NaN divided by zero at the first paper row
    for max_rows in (True, 1.7, "x"):
        with pytest.raises(InputError, match="max_rows"):
            pnskit.PNS(arm, max_rows=max_rows)  # 1.7 became 1
    with pytest.raises(InputTypeError, match="pnskit Arm"):
        pnskit.PNS(None)
    solver = pnskit.PNS(arm, epsilon=np.float32(1e-3), qp_max_iter=np.int64(50))  # both were refused
    r = solver.step(Q0, X, dt=np.float32(1e-3))
    assert np.isfinite(r.qdot).all()
    for dt in (True, "0.001"):
        with pytest.raises(InputError, match="dt"):
            solver.step(Q0, X, dt=dt)  # True ran a 1 s period
    with pytest.raises(InputError, match="scale_max"):
        solver.step(Q0, X, dt=1e-3, scale_max=True)
    with pytest.raises(InputError, match="booleans"):
        solver.step(np.ones(arm.nq, dtype=bool), X)


class NaNVelocityPlant(KinematicPlant):
    """The ideal plant, measuring a NaN velocity (or effort) from step ``at`` on."""

    def __init__(self, nq: int, field: str, at: int) -> None:
        super().__init__(nq)
        self.field, self.at, self.calls = field, at, 0

    def step(self, q_cmd, qdot_cmd, dt):
        state = super().step(q_cmd, qdot_cmd, dt)
        self.calls += 1
        if self.calls > self.at:
            getattr(state, self.field)[2] = np.nan
        return state


@pytest.mark.parametrize("field", ["qdot", "effort"])
def test_a_plant_that_measures_a_nan_velocity_or_effort_is_a_fault(arm, field):
    plant = NaNVelocityPlant(arm.nq, field, 20)
    log = Planner(arm, pnskit.PNS(arm), monitor=None, plant=plant).run(Q0, _line(arm))
    assert not log.completed  # it ran to COMPLETED with NaN in the log
    assert "unusable measurement" in log.fault.message and field in log.fault.message
    assert len(log.t) == 21 and np.isfinite(log.qdot).all()


def test_the_planner_refuses_arguments_of_the_wrong_kind(arm):
    solver = pnskit.PNS(arm)
    with pytest.raises(InputTypeError, match="pnskit Arm"):
        Planner(None, solver)
    for every in (True, "x", float("nan"), 10**30):
        with pytest.raises(InputError, match="record_every"):
            Planner(arm, solver, record_every=every)  # 10**30 overflowed at the run
    for monitor in (5, "nosuch"):
        with pytest.raises(InputTypeError, match="monitor"):
            Planner(arm, solver, monitor=monitor)  # an AttributeError at the run's end
    planner = Planner(arm, solver, monitor=None)
    with pytest.raises(InputError, match="progress"):
        planner.run(Q0, _line(arm), progress="yes")
    with pytest.raises(InputTypeError, match="log_path"):
        planner.run(Q0, _line(arm), log_path=123)


@pytest.mark.parametrize("options", [
    lambda: MotionOptions(time_limit=1e300),  # the first plan of a process found no path in 1e300 s
    lambda: MotionOptions(resolution=1e-12),  # hung
    lambda: MotionOptions(escape_radius=1e300),  # numpy: "Maximum allowed size exceeded"
    lambda: PathOptions(step_length=1e-300),
    lambda: PathOptions(step_angle=1e-300),
    lambda: PathOptions(smoothing_sweeps=10**12),  # hung
])
def test_planner_options_beyond_what_a_plan_can_take_are_refused(options):
    with pytest.raises(InputError, match="must be"):
        options()


def test_a_scene_allows_a_collision_only_by_a_boolean():
    co = {"id": "box", "primitives": [{"type": "box", "dimensions": [0.1, 0.1, 0.1]}],
          "primitive_poses": [{"position": [1.0, 1.0, 1.0], "orientation": [0, 0, 0, 1]}]}
    names = ["panda_link1", "panda_link2"]
    for enabled in (["false", "false"], [0, 1]):
        scene = {"world": {"collision_objects": [co]},
                 "allowed_collision_matrix": {"entry_names": names, "entry_values": [{"enabled": enabled}] * 2}}
        with pytest.raises(InputError, match="booleans"):
            load_scene(scene)  # "false" read as True: the pair was allowed
    scene["allowed_collision_matrix"]["entry_values"] = [{"enabled": [False, True]}, {"enabled": [True, False]}]
    assert load_scene(scene).allowed == (("panda_link1", "panda_link2"),)


@pytest.mark.parametrize("corrupt", [
    lambda f: f.__setitem__("branches", [[float("nan")] * len(f["branches"][0])] + f["branches"][1:]),
    lambda f: f.__setitem__("members", [[float("nan")] * len(f["members"][0])] + f["members"][1:]),
    lambda f: f.__setitem__("dimension", -3),
])
def test_a_map_file_with_a_nan_or_a_negative_dimension_is_refused(tmp_path, corrupt):
    smap = pnskit.avoidance.defaults.map_for_arm(pnskit.load_robot("panda"))
    d = json.loads(json.dumps(smap.to_dict()))
    corrupt(d["families"][0])  # a NaN branch: F2 was reported nearest where F1 is
    path = tmp_path / "nan.json"
    path.write_text(json.dumps(d))
    with pytest.raises(InputError, match=str(path)):
        SingularMap.load(path)
    with pytest.raises(InputTypeError, match="path"):
        SingularMap.load(None)


def test_a_corrupt_log_or_spool_is_an_input_error_naming_it(tmp_path, arm):
    planner = Planner(arm, pnskit.PNS(arm), monitor=None)
    log = planner.run(Q0, _line(arm))
    good = tmp_path / "good.npz"
    log.save(good)
    for field, value in (("fault", "{not json"), ("outcome", "bogus"), ("rate", "abc"), ("q", np.zeros(3))):
        arrays = dict(np.load(good))
        arrays[field] = np.array(value)
        bad = tmp_path / f"bad_{field}.npz"
        np.savez(bad, **arrays)
        with pytest.raises(InputError, match=str(bad)):
            Log.load(bad)  # JSONDecodeError, ValueError, broadcast errors
    spool = tmp_path / "spool"
    planner.run(Q0, _line(arm), log_path=spool)
    (spool / "meta.json").write_text("[1, 2]")
    with pytest.raises(InputError, match="not a readable pnskit log"):
        Log.load(spool)  # AttributeError
    with pytest.raises(InputTypeError, match="path"):
        Log.load(None)
    with pytest.raises(LogNotFoundError):
        Log.load(tmp_path / "missing.npz")


def test_a_trajectory_file_with_a_nan_time_is_refused(tmp_path, arm):
    from pnskit.plan import plan_motion

    path = tmp_path / "t.npz"
    plan_motion(arm, Q0, Q0 + 0.05).save(path)
    for field in ("t", "tau", "target_rotation"):
        arrays = dict(np.load(path))
        arrays[field] = arrays[field].copy()
        arrays[field].reshape(-1)[1] = np.nan
        bad = tmp_path / f"bad_{field}.npz"
        np.savez(bad, **arrays)
        with pytest.raises(InputError, match="non-finite"):
            Trajectory.load(bad)  # loaded: NaN times were not checked


@pytest.mark.parametrize("args", [
    ["plan", "path", "--q0", "0.1,0.3,0.3,0.4,0.8,0.2,0.6,0.1", "--line", "0,0,0.02", "--duration", "1e300"],
    ["plan", "path", "--q0", "0.1,0.3,0.3,0.4,0.8,0.2,0.6,0.1", "--line", "1e300,0,0"],
    ["map", "--search", "--scheduler", "not-an-address", "--starts", "10"],
])
def test_the_cli_refuses_requests_it_cannot_plan_in_one_line(args):
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output


def test_the_viewer_refuses_arguments_it_cannot_draw(tmp_path, arm):
    from pnskit.viewer import ArmViewer

    with pytest.raises(InputTypeError, match="pnskit Arm"):
        ArmViewer(None, serve=False)  # an AttributeError
    for kwargs in (dict(ellipsoid_scale="1"), dict(root=None), dict(root="")):
        with pytest.raises(InputError):
            ArmViewer(arm, serve=False, **kwargs)
    with pytest.raises(InputTypeError, match="GeometryModel"):
        ArmViewer(arm, serve=False, visual_model=5)
    viewer = ArmViewer(arm, serve=False)
    points = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.1, 0.0]])
    for kwargs, match in ((dict(colour="red"), "colour"), (dict(colour=-1), "colour"), (dict(colour=2**40), "colour"),
                          (dict(point_size=-1.0), "point_size"), (dict(point_size=float("nan")), "point_size"),
                          (dict(colours=np.full((3, 3), 5.0)), r"\[0, 1\]"), (dict(name="marker"), "marker")):
        with pytest.raises(InputError, match=match):
            viewer.draw_path(points, **kwargs)
    t, Q = np.linspace(0.0, 1.0, 5), np.tile(Q0, (5, 1))
    for kwargs, match in ((dict(max_frames=2.5), "max_frames"), (dict(max_frames="10"), "max_frames"),
                          (dict(repetitions=-1), "repetitions"), (dict(play="no"), "play"),
                          (dict(path="no"), "path"), (dict(ellipsoid="no"), "ellipsoid")):
        with pytest.raises(InputError, match=match):
            viewer.replay(t, Q, **kwargs)  # "no" played, 2.5 raised a TypeError
    for path in (None, 123):
        with pytest.raises(InputTypeError, match="path"):
            viewer.export_html(path)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(InputError, match="cannot write"):
        viewer.export_html(blocker / "x.html")  # FileExistsError / NotADirectoryError
    with pytest.raises(InputTypeError, match="title"):
        viewer.export_html(tmp_path / "a.html", title=123)
    assert viewer.export_html(tmp_path / "a.html").is_file()


def test_a_correction_without_its_path_and_a_run_without_a_reference_say_so(arm):
    with pytest.raises(InputError, match="pass qdot_ref with it"):
        pnskit.PNS(arm).step(Q0, X, dt=1e-3, qdot_correction=np.ones(arm.nq))  # silently ignored
    planner = Planner(arm, pnskit.PNS(arm), monitor=None)
    for reference in (None, [arm.placement(Q0)] * 2):
        with pytest.raises(InputTypeError, match="twist must be a Reference or a callable"):
            planner.run(Q0, reference)  # "duration is required when twist is a plain callable"


def test_terms_that_are_not_lists_and_a_plant_that_resets_to_nothing_are_named(arm):
    for kwargs in (dict(constraints=5), dict(preferences=5), dict(constraints="limits")):
        with pytest.raises(InputTypeError, match="must be a list"):
            pnskit.PNS(arm, **kwargs)  # "'int' object is not iterable"

    class NoState(KinematicPlant):
        def reset(self, q0, qdot0=None):
            return None

    with pytest.raises(InputError, match="reset to an unusable q"):
        Planner(arm, pnskit.PNS(arm), monitor=None, plant=NoState(arm.nq)).run(Q0, _line(arm))


def test_logs_and_trajectories_name_where_they_cannot_be_written_and_a_newer_format(tmp_path, arm):
    from pnskit.plan import plan_motion

    log = Planner(arm, pnskit.PNS(arm), monitor=None).run(Q0, _line(arm, 0.02))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(InputError, match="cannot write the log"):
        log.save(blocker / "x.npz")  # FileExistsError
    with pytest.raises(InputTypeError, match="path"):
        log.save(None)
    with pytest.raises(InputError, match="cannot write the trajectory"):
        plan_motion(arm, Q0, Q0 + 0.05).save(blocker / "t.npz")
    good = log.save(tmp_path / "good.npz")
    for field, value, match in (("format", "pnskit-log/99", "not one this pnskit reads"),
                                ("joint_names", np.array([["a", "b"], ["c", "d"]]), "joint_names")):
        arrays = dict(np.load(good))
        arrays[field] = np.array(value)
        bad = tmp_path / f"bad_{field}.npz"
        np.savez(bad, **arrays)
        with pytest.raises(InputError, match=match):
            Log.load(bad)  # both were read
    assert np.array_equal(Log.load(good).q, log.q)


def test_limits_terms_spools_plants_and_scenes_that_are_not_what_they_claim_are_named(tmp_path, arm):
    """The last probe's raw errors: a one-element position pair unpacked (ValueError), a preference returning a
    string converted by numpy, a constraint returning an int measured by len(), a spool under a file or in /proc
    (OSError), an unknown MuJoCo option (SimModel's TypeError), a list of frames (read as a mapping)."""
    with pytest.raises(InputError, match="pair"):
        pnskit.PNS(arm, position_limits=(arm.lower,))
    with pytest.raises(InputError, match="numbers"):
        pnskit.PNS(arm, position_limits=(arm.lower, ["x"] * arm.nq))
    assert pnskit.PNS(arm, position_limits=np.vstack([arm.lower, arm.upper])).envelope.lower is not None
    with pytest.raises(InputError, match="preference 'text' returned str"):
        def text(q):
            return "abc"
        pnskit.PNS(arm, preferences=[text]).step(Q0, X)

    class Five:
        def rows(self, *a, **k):
            return 5

    with pytest.raises(InputError, match="returned int"):
        pnskit.PNS(arm, constraints=[Five()]).step(Q0, X, qdot_prev=np.zeros(arm.nq), dt=1e-3)
    (tmp_path / "afile").write_text("x")
    for place in (tmp_path / "afile" / "log", "/proc/no-such/log"):
        with pytest.raises(InputError, match="cannot be made a directory"):
            Planner(arm, pnskit.PNS(arm), monitor=None).run(Q0, _line(arm), log_path=place)
    with pytest.raises(InputTypeError, match="frames must be a mapping"):
        load_scene({"obstacles": []}, frames=[1])
    pytest.importorskip("mujoco")
    from pnskit.sim import MujocoPlant

    with pytest.raises(InputTypeError, match=r"unknown option\(s\) \['nosuch'\]"):
        MujocoPlant(arm, nosuch=1)


def test_a_joint_path_of_another_arm_or_outside_the_limits_is_named(arm):
    """A JointPath made for the bundled arm run on a UR5 raised numpy's IndexError deep in the step; one whose end
    lies 10 rad outside the limits ran LATE without a word."""
    from pnskit.control import JointPath

    ur5 = pnskit.load_robot("ur5")
    path = JointPath(duration=1.0, arm=arm, q_start=Q0, q_end=Q0 + 0.1)
    with pytest.raises(InputError, match="made for another arm"):
        Planner(ur5, pnskit.PNS(ur5, avoid_singularities=True), monitor=None).run(
            np.array([0.3, -1.0, 0.5, 0.5, 1.0, 0.2]), path)
    with pytest.raises(InputError, match="q_end is outside the joint limits: TR=10.1"):
        JointPath(duration=1.0, arm=arm, q_start=Q0, q_end=Q0 + 10.0)


def test_a_planned_trajectory_of_another_arm_is_named():
    """A Trajectory keeps its arm's joint names, not the arm: the Panda's plan ran silently on the xArm7 (LATE,
    0.29 m off) and failed in a numpy broadcast on the UR5. Without names, its samples' width decides."""
    from pnskit.plan.trajectory import Trajectory

    panda, xarm, ur5 = (pnskit.load_robot(n) for n in ("panda", "xarm7", "ur5"))
    q = 0.5 * (panda.lower + panda.upper)
    N = 3
    t = np.arange(N) * 1e-3
    M = panda.placement(q)
    kw = dict(t=t, q=np.tile(q, (N, 1)), qdot=np.zeros((N, 7)), qddot=np.zeros((N, 7)), tau=t,
              target_position=np.tile(M.translation, (N, 1)), target_rotation=np.tile(M.rotation, (N, 1, 1)))
    named = Trajectory(**kw, joint_names=tuple(panda.joint_names), frame=panda.end_frame)
    for other in (xarm, ur5):
        q0 = 0.5 * (other.lower + other.upper)
        with pytest.raises(InputError, match="made for another arm"):
            Planner(other, pnskit.PNS(other), monitor=None).run(q0, named)
    with pytest.raises(InputError, match="has 7 joints per sample, the arm has 6"):
        Planner(ur5, pnskit.PNS(ur5), monitor=None).run(0.5 * (ur5.lower + ur5.upper), Trajectory(**kw))
    log = Planner(panda, pnskit.PNS(panda), monitor=None).run(q, named.bind(panda))  # its own arm: runs
    assert log.completed


def test_solvers_and_terms_of_another_arm_are_named(arm):
    """Terms made for another arm were accepted and failed in numpy broadcasts when their rows fired; a solver of
    another Arm object failed at run() on an ArmState or a frame it did not know; a solver class (not an
    object) failed at run() with a missing 'xdot'."""
    from pnskit.pns import ConfigurationControl, JointLimits

    panda = pnskit.load_robot("panda")
    with pytest.raises(InputError, match=r"joint_limits was made for another arm \(joints \['panda_joint1'"):
        pnskit.PNS(arm, constraints=[JointLimits(panda)])
    with pytest.raises(InputError, match="configuration_control was made for an arm of 7 joints, not this one of 8"):
        pnskit.PNS(arm, preferences=[ConfigurationControl(panda)])
    solver = pnskit.PNS(arm)
    with pytest.raises(InputError, match="joint_limits was made for another arm"):
        solver.add(constraints=[JointLimits(panda)])
    pnskit.PNS(arm, constraints=[JointLimits(arm, joints=["UA", "EL"])], preferences=[ConfigurationControl(arm)])
    with pytest.raises(InputError, match="another Arm object with the same joints"):
        Planner(panda, pnskit.PNS(pnskit.load_robot("panda")))
    with pytest.raises(InputError, match=r"made for another Arm than the planner's \(joints \['panda_joint1'"):
        Planner(pnskit.load_robot("xarm7"), pnskit.PNS(panda))
    with pytest.raises(InputTypeError, match="got the class PNS: pass PNS"):
        Planner(arm, pnskit.PNS)


def test_a_plan_executed_on_nothing_or_started_far_from_its_path_is_named(arm):
    from pnskit.control import JointPath
    from pnskit.plan.trajectory import Trajectory

    N = 3
    t = np.arange(N) * 1e-3
    M = arm.placement(Q0)
    plan = Trajectory(t=t, q=np.tile(Q0, (N, 1)), qdot=np.zeros((N, 8)), qddot=np.zeros((N, 8)), tau=t,
                      target_position=np.tile(M.translation, (N, 1)), target_rotation=np.tile(M.rotation, (N, 1, 1)))
    with pytest.raises(InputTypeError, match=r"plant must have reset\(q0\) and step"):
        plan.execute(None)
    path = JointPath(duration=0.05, arm=arm, q_start=Q0, q_end=Q0 + 0.01)
    with pytest.warns(RuntimeWarning, match="q0 is 0.2 rad from the reference's first joint sample at SH"):
        Planner(arm, pnskit.PNS(arm), monitor=None).run(Q0 + np.r_[0, 0, 0.2, 0, 0, 0, 0, 0], path)
