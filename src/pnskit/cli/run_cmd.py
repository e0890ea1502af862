"""``pnskit run SCENARIO --method METHOD``: one planner run, its metrics, and its log."""

from __future__ import annotations

from pathlib import Path

import typer

from .app import command, fail, show_progress
from .app import console as make_console
from .options import check_choice, check_rate
from .tables import metrics_table, plan_and_sim_table

PLANTS = ("kinematic", "mujoco")


@command("run")
def run_command(
    scenario: str = typer.Argument(..., help="line_through_L2 | line_through_wrist | joint_limit | avoid_L2"),
    method: str = typer.Option("pns", "--method", "-m",
                               help="pinv | dls | gp | pns | pns+force | pns+sphere | paper | paper+sphere"),
    rate: float = typer.Option(1000.0, help="Control rate [Hz]."),
    out: Path = typer.Option(Path("out"), help="Folder for the log (.npz)."),
    plant: str = typer.Option("kinematic", "--plant", help="kinematic | mujoco (executes the plan on a dynamic arm)."),
) -> None:
    """Run one scenario with one method; print its metrics and save the log."""
    from ..scenarios import METHODS, SCENARIOS

    check_choice(scenario, tuple(SCENARIOS), "scenario")
    check_choice(method, METHODS, "method")
    check_choice(plant, PLANTS, "plant")
    check_rate(rate)
    from .. import load_arm
    from ..control import Planner
    from ..scenarios import make_scenario, make_solver

    console = make_console()
    arm = load_arm()
    sc = make_scenario(scenario, arm)
    solver = make_solver(method, arm, q_pref=sc.q0)
    if plant == "mujoco":
        try:
            from ..sim import compare
        except ImportError as exc:
            fail(f"--plant mujoco needs MuJoCo ({exc}); install the extra: pip install 'pnskit[sim]'")
        cmp = compare(arm, lambda: make_solver(method, arm, q_pref=sc.q0), sc.q0, sc.reference, rate=rate)
        tbl, text = plan_and_sim_table(cmp, arm, f"{scenario}: {sc.description} — {method}, plan and MuJoCo",
                                         console.width)
        console.print(tbl)
        console.print(text)
        logs = {"plan": cmp.plan} if cmp.sim is None else {"plan": cmp.plan, "mujoco": cmp.sim}
        for kind, lg in logs.items():
            path = lg.save(out / f"{scenario}__{method.replace('+', '_')}__{kind}.npz")
            console.print(f"log written to {path}")
        return
    log = Planner(arm, solver, rate=rate).run(sc.q0, sc.reference, progress=show_progress(console))
    tbl, text = metrics_table([(scenario, method, log.summary(arm))], f"{scenario}: {sc.description}", console.width)
    console.print(tbl)
    console.print(text)
    path = log.save(out / f"{scenario}__{method.replace('+', '_')}.npz")
    console.print(f"log written to {path}")
