"""The command line as a user meets it: ``pnskit`` run as a subprocess, its exit code and its
stderr. Every bad input is one line on stderr naming what is wrong and what is valid, exit code 2."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

PNSKIT = Path(sys.executable).with_name("pnskit")


def pnskit(*args: str, cwd: Path | None = None, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """``pnskit ARGS`` with no terminal (stdout and stderr are pipes), as in CI."""
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "FORCE_COLOR")}
    return subprocess.run([str(PNSKIT), *args], capture_output=True, text=True, cwd=cwd, env=env,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def assert_refused(res: subprocess.CompletedProcess, command: str, *fragments: str) -> str:
    """Exit code 2, nothing on stdout, one line on stderr that starts ``pnskit COMMAND: error:``."""
    lines = res.stderr.splitlines()
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    assert len(lines) == 1, res.stderr
    assert res.stdout == "", res.stdout
    assert "Traceback" not in res.stderr
    line = lines[0]
    assert line.startswith(f"pnskit {command}: error: "), line
    for f in fragments:
        assert f in line, (f, line)
    return line


@pytest.fixture(scope="module", autouse=True)
def _installed():
    if not PNSKIT.exists():
        pytest.fail(f"the pnskit entry point is not installed beside {sys.executable} (run make venv)")


def test_unknown_robot(tmp_path):
    assert_refused(pnskit("map", "--robot", "ur3", cwd=tmp_path), "map",
                   "unknown robot 'ur3'", "ur5", "panda", "xarm7", ".urdf")


def test_missing_urdf(tmp_path):
    assert_refused(pnskit("map", "--robot", "/nonexistent/arm.urdf", cwd=tmp_path), "map",
                   "/nonexistent/arm.urdf", "not found", "robot name (rtr6, ur5", "existing .urdf file")


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    line = assert_refused(pnskit("map", "--robot", str(bad), cwd=tmp_path), "map", str(bad), "is not well-formed XML")
    assert len(line) < 600


def test_unknown_scenario_method_plant(tmp_path):
    assert_refused(pnskit("run", "nope", cwd=tmp_path), "run",
                   "unknown scenario 'nope'", "valid scenarios: line_through_L2, line_through_wrist")
    assert_refused(pnskit("run", "line_through_L2", "--method", "fast", cwd=tmp_path), "run",
                   "unknown method 'fast'", "valid methods: pinv, dls, gp, pns, pns+force, pns+sphere")
    assert_refused(pnskit("run", "line_through_L2", "--plant", "gazebo", cwd=tmp_path), "run",
                   "unknown plant 'gazebo'", "valid plants: kinematic, mujoco")
    assert_refused(pnskit("run", "line_through_L2", "--rate", "0", cwd=tmp_path), "run",
                   "--rate must be a positive control rate in Hz, got 0")
    assert not (tmp_path / "out").exists()  # refused before anything ran


def test_unknown_frame(tmp_path):
    assert_refused(pnskit("map", "--verify", "--frame", "tool", cwd=tmp_path), "map",
                   "unknown frame 'tool'", "valid frames:", " E")
    assert_refused(pnskit("map", "--robot", "ur5", "--frame", "tool", cwd=tmp_path), "map",
                   "unknown frame 'tool'", "tool0")


def test_options_that_do_not_apply_together_are_refused(tmp_path):
    assert_refused(pnskit("map", "--verify", "--robot", "ur5", cwd=tmp_path), "map",
                   "--verify", "does not apply to --robot ur5", "pnskit map --robot ur5")
    assert_refused(pnskit("map", "--complete", "--robot", "panda", cwd=tmp_path), "map",
                   "--complete", "does not apply to --robot panda")
    assert_refused(pnskit("map", "--verify", "--locked", "TR", cwd=tmp_path), "map",
                   "--locked does not apply to --verify", "options that do: --verify, --complete")
    assert_refused(pnskit("map", "--robot", "ur5", "--samples", "5", cwd=tmp_path), "map",
                   "--samples does not apply to mapping --robot ur5", "--locked")
    assert_refused(pnskit("map", "--search", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1", cwd=tmp_path),
                   "map", "--workers and --scheduler do not apply together")
    assert_refused(pnskit("map", "--out", "x.json", cwd=tmp_path), "map", "--out does not apply to the listing")
    assert not list(tmp_path.iterdir())


def test_usage_errors_are_one_line_too(tmp_path):
    assert_refused(pnskit("run", "line_through_L2", "--rate", "fast", cwd=tmp_path), "run",
                   "Invalid value for '--rate'", "pnskit run --help")
    assert_refused(pnskit("map", "--bogus", cwd=tmp_path), "map", "No such option: --bogus")
    assert_refused(pnskit("run", cwd=tmp_path), "run", "Missing argument")


def test_help_shows_flags_as_flags():
    res = pnskit("map", "--help")
    assert res.returncode == 0, res.stderr
    assert "--verify" in res.stdout and "--complete" in res.stdout
    assert "<bool>" not in res.stdout
    res = pnskit("--help")
    assert res.returncode == 0 and "<bool>" not in res.stdout and "run" in res.stdout


def test_run_output_without_a_terminal(tmp_path):
    """Progress bars only on a terminal: piped output has no blank lines; the table has its units,
    full names and one violation column with its meaning stated."""
    res = pnskit("run", "line_through_L2", "--method", "pns+sphere", "--out", "logs", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines and all(line.strip() for line in lines), res.stdout  # no blank line anywhere
    assert "…" not in res.stdout  # nothing truncated
    assert "line_through_L2" in lines[0] and "pns+sphere" in res.stdout
    for header in ("max track err [mm]", "min d [rad]", "time scaled [s]", "delay [s]", "RMS task err [m/s, rad/s]",
                   "over limit [samples]"):
        assert header in res.stdout
    assert "limit viol" not in res.stdout  # one violation column, not two
    assert "over limit [samples]: logged samples with a joint over its speed, acceleration or position limit" in res.stdout
    assert (tmp_path / "logs" / "line_through_L2__pns_sphere.npz").stat().st_size > 0
    assert res.stderr == ""


def test_a_table_too_wide_for_the_terminal_is_transposed_not_cut():
    from rich.console import Console

    from pnskit.cli.tables import METRIC_COLUMNS, metrics_table

    m = {key: 0.123456 for _, key, _ in METRIC_COLUMNS}
    rows = [("line_through_wrist", "paper+sphere", m), ("line_through_wrist", "pns+force", m)]
    for width in (80, 250):
        console = Console(width=width, record=True, color_system=None)
        tbl, text = metrics_table(rows, "title", width)
        console.print(tbl)
        console.print(text)
        out = console.export_text()
        assert "…" not in out and "paper+sphere" in out and "pns+force" in out
        assert all(c.header in out for c, _, _ in METRIC_COLUMNS)
        assert max(len(line) for line in out.splitlines()) <= width
    assert "over limit [samples]" in out.splitlines()[2]  # wide: the headers form one row
