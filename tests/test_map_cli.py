"""``pnskit map``: --verify (Table 1 / complete) and --search with the process pool."""

import json

from typer.testing import CliRunner

from pnskit.cli import app

runner = CliRunner()


def test_map_verify_complete_lists_all_families():
    res = runner.invoke(app, ["map", "--verify", "--complete", "--samples", "40"])
    assert res.exit_code == 0, res.output
    for name in ("L1", "A6", "W0", "W90", "WE0", "WEπ"):
        assert name in res.output
    assert "all manifolds verified" in res.output


def test_map_without_options_shows_table1():
    res = runner.invoke(app, ["map"])
    assert res.exit_code == 0, res.output
    assert "L4" in res.output and "W0" not in res.output


def test_map_search_reports_fractions(tmp_path):
    out = tmp_path / "s.json"
    res = runner.invoke(app, ["map", "--search", "--starts", "8", "--workers", "2", "--chunk", "4",
                              "--seed", "3", "--json", str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["starts"] == 8 and data["singular"] >= 6
    assert data["fraction_complete"] == 1.0
    assert 0.0 <= data["fraction_published"] <= 1.0
    assert "by COMPLETE: 100.0%" in res.output
    assert data["families"] and all(f["dimension"] == 5 for f in data["families"])


def test_map_search_unknown_robot_is_an_error():
    res = runner.invoke(app, ["map", "--search", "--robot", "kuka", "--starts", "1"])
    assert res.exit_code == 2
    assert "map: error: unknown robot 'kuka'" in res.output
