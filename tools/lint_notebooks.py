"""ruff on the code cells of the MyST Markdown notebooks (``notebooks/*.md``), findings reported at
their line of the ``.md``.

ruff reads no Markdown, but it reads Jupyter notebooks, also on stdin. So each ``.md`` is turned
into the ``.ipynb`` JSON of its code cells (a simple fence reader, :func:`code_cells`;
``tests/test_notebooks.py`` checks that it gives exactly the cells myst-nb's reader gives) and
passed to ``ruff check --stdin-filename notebooks/NAME.ipynb -``: the project's configuration
(``pyproject.toml``, ``[tool.ruff]``) and ruff's own notebook rules apply, e.g. E402 allows
imports at the top of any cell (not in the middle of one) and IPython magics (``%matplotlib``)
are read as such. Each finding's (cell, row) is mapped back to the ``.md``. mypy does not read
the cells.

Notebook-only relaxations, if one is ever needed, go in ``pyproject.toml``'s per-file-ignores
under ``"notebooks/*"`` (the stdin file name matches it), with the reason beside them.

Usage::

    .venv/bin/python tools/lint_notebooks.py                 # every notebooks/*.md (make lint)
    .venv/bin/python tools/lint_notebooks.py notebooks/03_avoidance.md

Prints ``notebooks/03_avoidance.md:143:8: F401 ...`` per finding; exit 1 if any, 2 if a
notebook cannot be read or ruff fails.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
OPENING = re.compile(r"^(?P<fence>`{3,}|~{3,})\{code-cell\}")
OPTION = re.compile(r"^:[\w-]+:")


class NotebookError(ValueError):
    """A notebook whose code cells this reader cannot take apart (the message names file and line)."""


@dataclass(frozen=True)
class Cell:
    """One code cell: its source (as myst-nb reads it) and the 0-based line of the ``.md`` it starts on."""

    source: str
    line: int


@dataclass(frozen=True)
class Finding:
    """One ruff finding at its place in the ``.md`` (1-based line and column)."""

    path: str
    line: int
    column: int
    code: str
    message: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.column}: {self.code} {self.message}"


def code_cells(text: str, name: str = "<notebook>") -> list[Cell]:
    """The ``{code-cell}`` fences of a MyST notebook, top level only, as myst-nb reads them: an
    option block (``---`` YAML ``---`` or ``:key: value`` lines) and one blank line after it are
    not source. A fence closes on a line of at least its opening's backticks and nothing else."""
    lines = text.splitlines()
    cells: list[Cell] = []
    i = 0
    while i < len(lines):
        opening = OPENING.match(lines[i])
        if not opening:
            i += 1
            continue
        fence = opening["fence"]
        close = next((j for j in range(i + 1, len(lines))
                      if lines[j].rstrip().startswith(fence) and set(lines[j].rstrip()) == {fence[0]}), None)
        if close is None:
            raise NotebookError(f"{name}:{i + 1}: code-cell fence never closed")
        start = i + 1
        if start < close and lines[start].strip() == "---":
            end = next((j for j in range(start + 1, close) if lines[j].strip() == "---"), None)
            if end is None:
                raise NotebookError(f"{name}:{start + 1}: option block (---) never closed")
            start = end + 1
        else:
            while start < close and OPTION.match(lines[start]):
                start += 1
        if start < close and not lines[start].strip():
            start += 1  # myst drops the first body line when blank
        cells.append(Cell("\n".join(lines[start:close]), start))
        i = close + 1
    return cells


def as_ipynb(cells: list[Cell]) -> str:
    """A Jupyter notebook (nbformat 4) holding only these code cells, for ruff."""
    return json.dumps({
        "cells": [{"cell_type": "code", "execution_count": None, "id": f"c{k}", "metadata": {}, "outputs": [],
                   "source": cell.source.splitlines(keepends=True)} for k, cell in enumerate(cells)],
        "metadata": {"kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
                     "language_info": {"name": "python"}},
        "nbformat": 4, "nbformat_minor": 5,
    })


def lint(path: Path) -> list[Finding]:
    """ruff's findings on the code cells of the notebook ``path``, at their ``.md`` lines."""
    shown = str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)
    cells = code_cells(path.read_text(encoding="utf-8"), shown)
    if not cells:
        return []
    # A file name under notebooks/ (whatever the .md's place): the project's configuration applies.
    stdin_name = f"notebooks/{path.stem}.ipynb"
    run = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "json", "--stdin-filename",
         stdin_name, "-"],
        input=as_ipynb(cells), capture_output=True, text=True, cwd=ROOT, check=False)
    if run.returncode not in (0, 1):
        raise NotebookError(f"{shown}: ruff failed ({run.returncode}): {run.stderr.strip()}")
    findings = []
    for item in json.loads(run.stdout):
        cell = cells[item["cell"] - 1]  # ruff numbers the cells from 1, rows within the cell from 1
        findings.append(Finding(shown, cell.line + item["location"]["row"], item["location"]["column"],
                                item["code"] or "syntax-error", item["message"]))
    return sorted(findings, key=lambda f: (f.line, f.column, f.code))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", type=Path, help="MyST notebooks (default: notebooks/*.md)")
    args = parser.parse_args(argv)
    paths = [p.resolve() for p in args.paths] or sorted(NOTEBOOKS.glob("*.md"))
    try:
        findings = [finding for path in paths for finding in lint(path)]
    except (NotebookError, OSError) as exc:
        print(f"lint_notebooks: {exc}", file=sys.stderr)
        return 2
    for finding in findings:
        print(finding)
    print(f"lint_notebooks: {len(findings)} finding(s) in the code cells of {len(paths)} notebook(s)", file=sys.stderr)
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
