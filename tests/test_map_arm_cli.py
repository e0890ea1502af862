"""``pnskit map --robot NAME|path.urdf``: the compact table and the map file."""

import json

from typer.testing import CliRunner

from pnskit.cli import app
from pnskit.singularity.singular_map import SingularMap

runner = CliRunner()


def test_map_robot_prints_the_table_and_writes_the_file(tmp_path):
    out = tmp_path / "ur5.json"
    res = runner.invoke(app, ["map", "--robot", "ur5", "--starts", "60", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "F1" in res.output and "held-out" in res.output and "q3 = elbow_joint" in res.output
    data = json.loads(out.read_text())
    assert data["format"] == "pnskit-singular-map" and data["robot"] == "ur5"
    m = SingularMap.load(out)
    assert len(m.families) == 3


def test_map_urdf_path_and_locked_joints(tmp_path):
    import example_robot_data as erd

    urdf = erd.getModelPath("ur_description/urdf/ur5_robot.urdf") + "/ur_description/urdf/ur5_robot.urdf"
    out = tmp_path / "m.json"
    res = runner.invoke(app, ["map", "--robot", urdf, "--starts", "40", "--locked", "wrist_3_joint",
                              "--out", str(out)])
    assert res.exit_code == 0, res.output
    m = SingularMap.load(out)
    assert m.locked_joints == ("wrist_3_joint",)
    res = runner.invoke(app, ["map", "--robot", urdf, "--starts", "40", "--locked", "nope"])
    assert res.exit_code == 2 and "unknown joint 'nope'" in res.output
