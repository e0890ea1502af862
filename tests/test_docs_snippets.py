"""The Python blocks of the docs' own pages (getting started, concepts) run as written."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = ["getting-started.md", "concepts/mapping.md", "concepts/planning.md"]


@pytest.mark.parametrize("page", PAGES)
def test_docs_python_blocks_run(page, tmp_path):
    blocks = re.findall(r"```python\n(.*?)```", (DOCS / page).read_text(), flags=re.S)
    assert blocks, page
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        namespace: dict = {}
        for i, code in enumerate(blocks):
            exec(compile(code, f"{page} block {i + 1}", "exec"), namespace)
    finally:
        os.chdir(cwd)
