"""The command line's tables: every numeric column has its unit, no name is cut, and a legend
states what each column means.

A :class:`Column` is a short header with its unit in brackets (``[–]`` for a
dimensionless ratio) and the sentence the legend prints for it. :func:`table`
builds a rich table whose cells wrap instead of being truncated
(``overflow="fold"``); :func:`legend` is the text printed under it.

The planner tables (:func:`metrics_table`) have **one** violation column,
``over limit``: the logged samples at which some joint is over its speed,
acceleration or position limit (the envelope), so no second count can seem to
contradict it. Lengths are in millimetres in every table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from rich.table import Table
from rich.text import Text

from ..arm import enforced_limit

if TYPE_CHECKING:
    from ..sim.compare import Comparison

__all__ = ["Column", "table", "legend", "metrics_table", "plan_and_sim_table", "METRIC_COLUMNS", "SIM_COLUMNS"]


@dataclass(frozen=True)
class Column:
    """One column: ``header`` (short, with its unit), ``meaning`` (the legend's sentence), text or number."""

    header: str
    meaning: str = ""
    numeric: bool = True


def table(title: str, columns: Sequence[Column], rows: Sequence[Sequence[str]], width: int | None = None) -> Table:
    """A rich table of pre-formatted cells; cells wrap (fold), never end in an ellipsis.

    When the table would be wider than ``width`` (a terminal's), it is printed transposed:
    one row per column of the wide table (its header, with the unit, first), one column
    per row (named by the row's first cell), so that nothing has to fold.
    """
    if width is not None and _wide_width(columns, rows) > width and rows and not columns[0].numeric:
        return _transposed(title, columns, rows)
    t = Table(title=Text(title))
    for c in columns:
        t.add_column(Text(c.header), justify="right" if c.numeric else "left", overflow="fold")
    for r in rows:
        t.add_row(*(Text(cell) for cell in r))
    return t


def _wide_width(columns: Sequence[Column], rows: Sequence[Sequence[str]]) -> int:
    """Characters the wide table needs with no cell folded (headers may wrap at spaces)."""
    total = 1
    for i, c in enumerate(columns):
        longest_word = max((len(w) for w in c.header.split()), default=0)
        total += max([longest_word] + [len(r[i]) for r in rows]) + 3
    return total


def _transposed(title: str, columns: Sequence[Column], rows: Sequence[Sequence[str]]) -> Table:
    t = Table(title=Text(title))
    t.add_column(Text(columns[0].header), justify="left", overflow="fold")
    for r in rows:
        t.add_column(Text(r[0]), justify="right", overflow="fold")
    for i, c in enumerate(columns[1:], start=1):
        t.add_row(Text(c.header), *(Text(r[i]) for r in rows))
    return t


def legend(columns: Sequence[Column]) -> Text:
    """One line per column that has a meaning: ``header: meaning`` (plain text, no markup)."""
    return Text("\n".join(f"  {c.header}: {c.meaning}" for c in columns if c.meaning))


#: Columns of :func:`metrics_table` after the name columns, with the :meth:`pnskit.control.Log.summary` key of each.
METRIC_COLUMNS: tuple[tuple[Column, str, str], ...] = (
    (Column("max |q̇|/v [–]", "largest joint speed over its speed limit, over the run"),
     "max_qdot_over_limit", "{:.3f}"),
    (Column("max |q̈|/a [–]", "largest joint acceleration over its acceleration limit"),
     "max_qddot_over_limit", "{:.3g}"),
    (Column("RMS task err [m/s, rad/s]", "RMS of ‖J q̇ − ẋ‖ over the run, ẋ = [v (m/s); ω (rad/s)] of E"),
     "rms_task_error", "{:.2e}"),
    (Column("max track err [mm]", "largest distance of E from the reference's position"),
     "max_tracking_error_m", "mm"),
    (Column("min σmin/σmax [–]", "smallest ratio of J's extreme singular values (0 = singular)"),
     "min_sigma_ratio", "{:.2e}"),
    (Column("min d [rad]", "smallest distance to the nearest singular manifold (eq. 9)"),
     "min_distance_rad", "{:.2e}"),
    (Column("time scaled [s]", "time the task ran slowed down (task scale s < 1) to stay inside the envelope"),
     "time_scaled_s", "{:.3f}"),
    (Column("delay [s]", "how much later than the reference's duration the run ended (inf: never completed)"),
     "delay_s", "{:.3f}"),
    (Column("over limit [samples]", "logged samples with a joint over its speed, acceleration or position "
            "limit (the envelope; 0 = every limit held)"), "envelope_violations", "{}"),
)


def _cell(value: Any, fmt: str) -> str:
    if value is None or value == "":
        return ""
    if fmt == "mm":
        return f"{1e3 * float(value):.3f}"
    return fmt.format(value)


def metrics_table(rows: Sequence[tuple[str, str, dict]], title: str, width: int | None = None) -> tuple[Table, Text]:
    """The table of :meth:`pnskit.control.Log.summary` rows ``(scenario, method, metrics)`` and its legend.

    The scenario column is left out when every row has the same scenario (the title names it);
    ``width``: the terminal's, to print the table transposed when it would not fit (:func:`table`).
    """
    with_scenario = len({r[0] for r in rows}) > 1
    cols = [Column("scenario: method" if with_scenario else "method", numeric=False)]
    cols += [c for c, _, _ in METRIC_COLUMNS]
    body = []
    for scenario, method, m in rows:
        cells = ([f"{scenario}: {method}"] if with_scenario else [method])
        cells += [_cell(m.get(key), fmt) for _, key, fmt in METRIC_COLUMNS]
        body.append(cells)
    return table(title, cols, body, width), legend(cols)


#: Columns of :func:`plan_and_sim_table`.
SIM_COLUMNS: tuple[Column, ...] = (
    Column("run", numeric=False),
    Column("max track err [mm]", "largest distance of E from the reference's position"),
    Column("max |q̇|/v [–]", "largest joint speed over its speed limit (MuJoCo: the measured speed)"),
    Column("outside range [samples]", "logged samples with a joint outside its position limits"),
    Column("max |τ|/τmax [–]", "largest joint effort over its effort limit (MuJoCo only)"),
    Column("saturated [% of steps]", "share of the simulated steps with an effort at its limit"),
    Column("completed", "whether the run reached the end of the reference", numeric=False),
)


def plan_and_sim_table(cmp: Comparison, arm, title: str, width: int | None = None) -> tuple[Table, Text]:
    """The kinematic plan and its MuJoCo execution (:func:`pnskit.sim.compare`) as a table, and its legend."""
    m = cmp.metrics()
    plan = cmp.plan.summary(arm)
    sim = cmp.sim.summary(arm) if cmp.sim is not None else None
    measured = getattr(cmp.sim, "qdot_measured", None)
    if sim is not None and measured is not None and len(measured):
        import numpy as np

        sim["max_qdot_over_limit"] = float((np.abs(measured) / enforced_limit(arm.velocity_limit)).max())
    body = [
        ["kinematic plan", f"{1e3 * m['plan_tracking_error']:.3f}", f"{plan['max_qdot_over_limit']:.3f}",
         str(plan["limit_violations"]), "", "", "yes" if m["plan_completed"] else "no"],
        ["MuJoCo" if not cmp.error else "MuJoCo (diverged)", f"{1e3 * m['sim_tracking_error']:.3f}",
         f"{sim['max_qdot_over_limit']:.3f}" if sim else "", str(sim["limit_violations"]) if sim else "",
         f"{m['max_effort_ratio']:.3f}", f"{100 * m['saturated_share']:.1f}", "yes" if m["sim_completed"] else "no"],
    ]
    return table(title, SIM_COLUMNS, body, width), legend(SIM_COLUMNS)
