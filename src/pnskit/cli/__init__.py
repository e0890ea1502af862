"""Command line: ``pnskit map``, ``pnskit run``, ``pnskit plan``, ``pnskit demo`` (typer)."""

from . import (
    demo_cmd,  # noqa: F401  (registers `pnskit demo`)
    map_cmd,  # noqa: F401  (registers `pnskit map`)
    plan_cmd,  # noqa: F401  (registers `pnskit plan`)
    run_cmd,  # noqa: F401  (registers `pnskit run`)
)
from .app import app

__all__ = ["app"]
