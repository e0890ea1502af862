"""The README's Python blocks run as written, top to bottom, in one namespace."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def test_readme_python_blocks_run(tmp_path):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 5
    cwd = os.getcwd()
    os.chdir(tmp_path)  # the blocks write out/run.npz, out/replay.html, out/slice.png, out/ur5-map.json
    try:
        namespace: dict = {}
        for i, code in enumerate(blocks):
            exec(compile(code, f"README.md block {i + 1}", "exec"), namespace)
    finally:
        os.chdir(cwd)
    for name in ("run.npz", "replay.html", "slice.png", "ur5-map.json"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # nothing beside out/


def _bench_report():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_report", ROOT / "tools" / "bench_report.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("bench_report", module)
    spec.loader.exec_module(module)
    return module


def test_readme_tables_are_the_result_files():
    """Every benchmark table of the README is rendered from its result file, with date, machine and
    commit (``make bench`` rewrites them; a hand-edited or stale table fails here)."""
    report = _bench_report()
    text = README.read_text()
    assert report.update_readme(text) == text, "README tables differ from benchmarks/results: run tools/bench_report.py"
    blocks = report.BLOCK.findall(text)
    assert len(blocks) >= 10
    for block in report.BLOCK.finditer(text):
        assert re.search(r"^Measured \d{4}-\d\d-\d\d.* on .+, commit ", block["body"], re.M), block["name"]


def test_readme_links_the_spec_the_docs_and_every_docs_page():
    text = README.read_text()
    pages = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").rglob("*.md")
                   if "_generated" not in p.parts and "generated" not in p.parts)
    assert "docs/robot-spec.md" in pages
    for page in pages:
        assert f"]({page})" in text, f"README does not link {page}"
    assert "make docs" in text and ".venv/bin/pnskit" in text and "source .venv/bin/activate" in text


def test_every_result_file_has_a_table():
    """A benchmark that writes ``benchmarks/results/<name>.json`` needs a section in
    ``tools/bench_report.py`` (title, what it measures) and a ``BENCH:<name>`` block in the README."""
    report = _bench_report()
    text = README.read_text()
    in_readme = {m["name"] for m in report.BLOCK.finditer(text)}
    written_by_tests = {"random_sigma_ratio"}  # tests/test_table1.py's distribution, not a benchmark
    for path in sorted((ROOT / "benchmarks" / "results").glob("*.json")):
        name = path.stem
        if name in written_by_tests:
            continue
        assert name in report.SECTIONS, f"{path.name}: add a Section to tools/bench_report.py"
        assert name in in_readme, f"{path.name}: add <!-- BENCH:{name} --><!-- /BENCH:{name} --> to README.md"
        report.stamp(name)  # dated (raises otherwise)
