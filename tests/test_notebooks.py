"""The notebooks of ``notebooks/`` are MyST Markdown notebooks: text in git (no outputs), executed
by the docs build (``make docs``: myst-nb runs every cell, an error fails the build). Here, without
a kernel and with the reader the build itself uses (myst-nb's): each file is a notebook with the
kernel the build starts, every ``{code-cell}`` fence is a code cell (none swallowed as Markdown),
each notebook is a page of the docs, and every code cell is Python that compiles, its errors
reported at their line of the ``.md`` (the cells' syntax check before the build runs them).

ruff reads no Markdown: ``tools/lint_notebooks.py`` (run by ``make lint``) hands the code cells to
ruff as a Jupyter notebook and reports each finding at its ``.md`` line. Checked here: its cell
reader gives exactly myst-nb's cells, the five notebooks are clean, and a finding lands on the
line it is on.

``make test`` installs the docs' dependencies and sets ``PNSKIT_REQUIRE_DOCS=1``: then a missing
myst-nb is a failure, not a skip.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
NAMES = ["01_arm_and_singularity_map", "02_pns_detection_handling", "03_avoidance", "04_other_robots",
         "05_planning_on_the_map"]
LINT = ROOT / "tools" / "lint_notebooks.py"

# A notebook with known findings at known .md lines: an unused import (line 14), an option block,
# an IPython magic (ruff reads it as one: no finding) and ``a; b`` (line 24).
SAMPLE = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
kernelspec:
  name: python3
  display_name: Python 3
---

# Sample

```{code-cell} ipython3
import os
import sys

print(sys.argv[:0])
```

```{code-cell} ipython3
:tags: [hide-input]

%matplotlib inline
x = 1; y = 2
print(x + y)
```
"""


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


def _lint_module():
    sys.path.insert(0, str(LINT.parent))
    try:
        import lint_notebooks
    finally:
        sys.path.remove(str(LINT.parent))
    return lint_notebooks


def test_lint_reads_the_cells_myst_nb_reads(reader):
    """The lint's fence reader against myst-nb's: the same code cells, and each starts on its line
    of the .md (myst-nb's source map points past the fence, i.e. before an option block)."""
    code_cells = _lint_module().code_cells
    is_notebook, read = reader
    texts = {name: (NOTEBOOKS / f"{name}.md").read_text(encoding="utf-8") for name in NAMES} | {"sample": SAMPLE}
    for name, text in texts.items():
        assert is_notebook(text), name
        nb = read(text, add_source_map=True)
        ref = [(c.source, start) for c, start in zip(nb.cells, nb.metadata["source_map"], strict=True)
               if c.cell_type == "code"]
        cells = code_cells(text, name)
        assert [c.source for c in cells] == [source for source, _ in ref], name
        lines = text.splitlines()
        for cell, (source, start) in zip(cells, ref, strict=True):
            assert lines[cell.line:cell.line + len(source.splitlines())] == source.splitlines(), name
            assert cell.line >= start, name
    assert [c.line for c in code_cells(SAMPLE)] == [13, 22]  # 0-based; the second after ":tags:" and a blank


def test_the_notebooks_code_cells_pass_ruff():
    run = subprocess.run([sys.executable, str(LINT)], capture_output=True, text=True, cwd=ROOT, check=False)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "0 finding(s) in the code cells of 5 notebook(s)" in run.stderr


def test_a_finding_is_reported_at_its_line_of_the_md(tmp_path):
    path = tmp_path / "sample.md"
    path.write_text(SAMPLE, encoding="utf-8")
    assert SAMPLE.splitlines()[13] == "import os" and SAMPLE.splitlines()[23] == "x = 1; y = 2"
    run = subprocess.run([sys.executable, str(LINT), str(path)], capture_output=True, text=True, cwd=ROOT,
                         check=False)
    assert run.returncode == 1, run.stdout + run.stderr
    assert run.stdout.splitlines() == [
        f"{path}:14:8: F401 `os` imported but unused",
        f"{path}:24:6: E702 Multiple statements on one line (semicolon)",
    ]
    broken = tmp_path / "broken.md"
    broken.write_text(SAMPLE.rsplit("```", 1)[0], encoding="utf-8")  # the last fence never closed
    run = subprocess.run([sys.executable, str(LINT), str(broken)], capture_output=True, text=True, cwd=ROOT,
                         check=False)
    assert run.returncode == 2 and f"{broken}:20: code-cell fence never closed" in run.stderr, run.stderr
