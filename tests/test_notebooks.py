"""The notebooks of ``notebooks/`` are MyST Markdown notebooks: text in git (no outputs), executed
by the docs build (``make docs``: myst-nb runs every cell, an error fails the build). Here, without
a kernel and with the reader the build itself uses (myst-nb's): each file is a notebook with the
kernel the build starts, every ``{code-cell}`` fence is a code cell (none swallowed as Markdown),
each notebook is a page of the docs, and every code cell is Python that compiles, its errors
reported at their line of the ``.md`` (ruff reads no Markdown; this is the cells' syntax check
before the build runs them).

``make test`` installs the docs' dependencies and sets ``PNSKIT_REQUIRE_DOCS=1``: then a missing
myst-nb is a failure, not a skip.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
NAMES = ["01_arm_and_singularity_map", "02_pns_detection_handling", "03_avoidance", "04_other_robots",
         "05_planning_on_the_map"]


@pytest.fixture(scope="module")
def reader():
    try:
        from myst_nb.core.read import is_myst_markdown_notebook, read_myst_markdown_notebook
    except ImportError as exc:
        if os.environ.get("PNSKIT_REQUIRE_DOCS"):
            pytest.fail(f"myst-nb is missing (the extra pnskit[docs]): {exc}")
        pytest.skip(f"myst-nb is missing (the extra pnskit[docs]): {exc}")
    return is_myst_markdown_notebook, read_myst_markdown_notebook


def _read(reader, name: str):
    is_notebook, read = reader
    text = (NOTEBOOKS / f"{name}.md").read_text(encoding="utf-8")
    assert is_notebook(text), f"{name}.md: no MyST notebook header (jupytext: text_representation: format_name: myst)"
    return text, read(text, add_source_map=True)


def test_the_five_notebooks_are_myst_notebooks(reader):
    assert sorted(p.stem for p in NOTEBOOKS.glob("*.md")) == NAMES
    for name in NAMES:
        text, nb = _read(reader, name)
        assert nb.metadata["kernelspec"]["name"] == "python3", name  # the kernel myst-nb starts
        # jupytext (to open them in Jupyter) takes the format from the header only with the extension named
        assert nb.metadata["jupytext"]["text_representation"] == {"extension": ".md", "format_name": "myst"}, name
        code = [c for c in nb.cells if c.cell_type == "code"]
        fences = re.findall(r"^```\{code-cell\}", text, re.M)
        assert code, name
        assert len(code) == len(fences), f"{name}: {len(fences)} code-cell fences, {len(code)} code cells"
        assert nb.cells[0].cell_type == "markdown" and nb.cells[0].source.startswith("# "), name  # the page's title
        assert {c.cell_type for c in nb.cells} == {"markdown", "code"}, name


def test_every_notebook_is_a_page_of_the_docs():
    assert (ROOT / "docs" / "notebooks").resolve() == NOTEBOOKS.resolve()  # the link the docs read them through
    index = (ROOT / "docs" / "index.md").read_text(encoding="utf-8")
    trees = re.findall(r"^```\{toctree\}\n(.*?)^```", index, re.M | re.S)
    entries = [line.strip() for tree in trees for line in tree.splitlines() if line.strip().startswith("notebooks/")]
    assert entries == [f"notebooks/{name}" for name in NAMES]


@pytest.mark.parametrize("name", NAMES)
def test_code_cells_compile(reader, name):
    _, nb = _read(reader, name)
    lines = nb.metadata["source_map"]  # per cell, the 0-based line of the .md its source starts on
    for cell, start in zip(nb.cells, lines, strict=True):
        if cell.cell_type == "code":
            compile("\n" * start + cell.source, str(NOTEBOOKS / f"{name}.md"), "exec")
