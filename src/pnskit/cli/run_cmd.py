"""``pnskit run SCENARIO --method METHOD``: one planner run, its metrics, and its log."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from .app import app
from .app import console as make_console


def metrics_table(rows: list[tuple[str, str, dict]], title: str) -> Table:
    """A rich table of :meth:`pnskit.planner.Log.summary` rows (scenario, method, metrics)."""
    table = Table(title=title)
    cols = ["scenario", "method", "max |q̇|/lim", "max |q̈|/lim", "envelope viol.", "RMS task err",
            "max tracking err [m]", "min σmin/σmax", "min d [rad]", "time scaled [s]", "delay [s]", "limit viol."]
    for c in cols:
        table.add_column(c, justify="right" if c not in ("scenario", "method") else "left")
    for scenario, method, m in rows:
        table.add_row(scenario, method, f"{m['max_qdot_over_limit']:.3f}",
                      f"{m.get('max_qddot_over_limit', float('nan')):.3g}",
                      str(m.get("envelope_violations", "")), f"{m['rms_task_error']:.2e}",
                      f"{m['max_tracking_error']:.2e}",
                      f"{m['min_sigma_ratio']:.2e}", f"{m['min_distance']:.2e}", f"{m['time_scaled']:.3f}",
                      f"{m['delay']:.3f}", str(m["limit_violations"]))
    return table


@app.command("run")
def run_command(
    scenario: str = typer.Argument(..., help="line_through_L2 | line_through_wrist | joint_limit | avoid_L2"),
    method: str = typer.Option("pns", "--method", "-m",
                               help="pinv | dls | gp | pns | pns+force | pns+sphere | paper | paper+sphere"),
    rate: float = typer.Option(1000.0, help="Control rate [Hz]."),
    out: Path = typer.Option(Path("out"), help="Folder for the log (.npz)."),
    plant: str = typer.Option("kinematic", "--plant", help="kinematic | mujoco (executes the plan on a dynamic arm)."),
) -> None:
    """Run one scenario with one method; print its metrics and save the log."""
    from .. import load_arm
    from ..planner import Planner
    from ..scenarios import make_scenario, make_solver

    console = make_console()
    arm = load_arm()
    try:
        sc = make_scenario(scenario, arm)
        solver = make_solver(method, arm, q_pref=sc.q0)
    except ValueError as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(code=2) from exc
    if plant not in ("kinematic", "mujoco"):
        console.print(f"[red]error:[/red] unknown plant {plant!r}; valid: kinematic, mujoco")
        raise typer.Exit(code=2)
    if plant == "mujoco":
        try:
            from ..sim import compare
        except ImportError as exc:
            console.print(f"[red]error:[/red] {exc}")
            raise typer.Exit(code=2) from exc
        cmp = compare(arm, lambda: make_solver(method, arm, q_pref=sc.q0), sc.q0, sc.reference, rate=rate)
        console.print(plan_and_sim_table(cmp.rows(arm), f"{sc.description} — {method}, kinematic plan and MuJoCo"))
        logs = {"plan": cmp.plan} if cmp.sim is None else {"plan": cmp.plan, "mujoco": cmp.sim}
        for kind, lg in logs.items():
            path = lg.save(out / f"{scenario}__{method.replace('+', '_')}__{kind}.npz")
            console.print(f"log written to {path}")
        return
    log = Planner(arm, solver, rate=rate).run(sc.q0, sc.reference, progress=True)
    console.print(metrics_table([(scenario, method, log.summary(arm))], sc.description))
    path = log.save(out / f"{scenario}__{method.replace('+', '_')}.npz")
    console.print(f"log written to {path}")


def plan_and_sim_table(rows: list[dict[str, str]], title: str) -> Table:
    """A rich table of :meth:`pnskit.sim.Comparison.rows` (kinematic and simulated rows, same keys)."""
    table = Table(title=title)
    for c in rows[0]:
        table.add_column(c, justify="left" if c == "run" else "right")
    for r in rows:
        table.add_row(*r.values())
    return table
