"""The notebooks are committed as the generator writes them: no outputs, no execution counts
(the docs build executes them and shows the outputs)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def test_five_notebooks_without_outputs():
    paths = sorted(NOTEBOOKS.glob("*.ipynb"))
    assert [p.name[:3] for p in paths] == ["01_", "02_", "03_", "04_", "05_"]
    for path in paths:
        cells = [c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code"]
        assert cells, path
        assert all(c["outputs"] == [] and c["execution_count"] is None for c in cells), f"{path.name} has outputs"


def test_notebooks_are_what_the_generator_builds():
    res = subprocess.run([sys.executable, str(NOTEBOOKS / "build_notebooks.py"), "--check"], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
