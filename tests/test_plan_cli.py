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
])
def test_bad_input_is_one_line_and_exit_2(args, words):
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and words in lines[0], res.stderr
