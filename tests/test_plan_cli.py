"""``pnskit plan``: a planned motion written to disk; bad input is one line on stderr and exit code 2."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

pytest.importorskip("ompl")
pytest.importorskip("toppra")

from pnskit.cli import app  # noqa: E402
from pnskit.plan import Trajectory  # noqa: E402

runner = CliRunner()


def test_plan_motion_writes_the_trajectory(tmp_path, arm):
    out = tmp_path / "motion.npz"
    res = runner.invoke(app, ["plan", "motion", "--pair", "1", "--out", str(out),
                              "--obstacle", "sphere:0.05@0.2,-0.6,0.4"])
    assert res.exit_code == 0, res.output
    assert "1.000" in res.stdout and "trajectory written" in res.stdout
    traj = Trajectory.load(out, arm)
    assert traj.success and [o.kind for o in traj.obstacles] == ["sphere"]


@pytest.mark.parametrize("args, words", [
    (["plan", "flying"], "unknown kind"),
    (["plan", "motion", "--obstacle", "sphere:abc@1,2,3"], "sphere radius"),
    (["plan", "motion", "--obstacle", "cone:1@0,0,0"], "unknown obstacle kind"),
    (["plan", "path", "--task", "99"], "--task"),
    (["plan", "path", "--q0", "0,0,0"], "--q0 and --line"),
    (["plan", "motion", "--start", "0,0,0,0,0,0,0,0", "--goal", "1,0,0,0,0,0,0"], "--goal needs 8"),
    (["plan", "motion", "--start", "nan,0,0,0,0,0,0,0", "--goal", "0,0,0,0,0,0,0,0"],
     "--start has non-finite entries (NaN or infinite): TR=nan"),
    (["plan", "motion", "--pair", "1", "--planner", "Dijkstra"], "unknown planner 'Dijkstra'"),
    (["plan", "motion", "--time-limit", "0"], "time_limit must be a positive number of seconds"),
    # an option of the other kind, or two ways of giving the request, are refused (not ignored)
    (["plan", "motion", "--task", "3"], "--task does not apply to plan motion; options that do: --pair"),
    (["plan", "path", "--pair", "3"], "--pair does not apply to plan path; options that do: --task"),
    (["plan", "path", "--start", "0,0,0,0,0,0,0,0"], "--start does not apply to plan path"),
    (["plan", "path", "--planner", "RRT", "--time-limit", "3"], "--planner, --time-limit do not apply to plan path"),
    (["plan", "path", "--task", "1", "--q0", "0,0,0,0,0,0,0,0", "--line", "0,0,0.1"], "not both"),
    (["plan", "motion", "--pair", "2", "--start", "0,0,0,0,0,0,0,0", "--goal", "0,0,0,0,0,0,0,0"], "not both"),
    (["plan", "motion", "--mujoco", "yes"], "unexpected extra argument(s) (yes)"),  # a flag takes no value
])
def test_bad_input_is_one_line_and_exit_2(args, words):
    res = runner.invoke(app, args, prog_name="pnskit")
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pnskit plan: error: ") and words in lines[0], res.stderr


def test_a_plan_that_did_not_plan_exits_1(tmp_path):
    """A ball around the wrist centre C of the start: the start is in collision, the table says so,
    with its legend, and the exit code is 1; the trajectory is still written."""
    out = tmp_path / "failed.npz"
    res = runner.invoke(app, ["plan", "motion", "--start", "0.1,0.3,0.3,0.4,0.8,0.2,0.6,0.1",
                              "--goal", "0.2,0.3,0.3,0.4,0.8,0.2,0.6,0.1", "--obstacle", "sphere:0.1@0.23,0.011,1.697",
                              "--no-mujoco", "--out", str(out)])
    assert res.exit_code == 1, res.output
    assert "start in collision" in res.stdout and "0.000" in res.stdout
    assert "duration [s]" in res.stdout and "(s)" not in res.stdout and "—" not in res.stdout
    assert "  fraction [–]: share of the request planned" in res.stdout  # the legend
    assert not Trajectory.load(out).success


def test_flags_are_flags_and_options_say_their_units():
    import typer

    params = {p.name: p for p in typer.main.get_command(app).commands["plan"].params}
    mujoco = params["mujoco"]
    assert mujoco.is_flag and mujoco.opts == ["--mujoco"] and mujoco.secondary_opts == ["--no-mujoco"]
    assert {"planner", "time_limit"} <= set(params)
    helps = {name: p.help.replace("\\[", "[") for name, p in params.items() if getattr(p, "help", None)}
    for name in ("start", "goal", "q0"):
        assert "8 comma-separated joint values TR,TL,SH,UA,EL,LA,WT,WP [rad; TL in m]" in helps[name]
    for words in ("world frame [m]", "sphere:R@X,Y,Z (radius R)", "box:SX,SY,SZ@X,Y,Z (edge lengths along x, y, z)",
                  "cylinder:R,L@X,Y,Z (radius R, length L along z)"):
        assert words in helps["obstacle"], words
    assert "[s]" in helps["time_limit"] and "[s]" in helps["duration"] and "[m]" in helps["line"]
    text = runner.invoke(app, ["plan", "--help"]).stdout
    assert "<bool>" not in text and "[rad;" in text and "[s]" in text  # the brackets survive rich markup
