"""``pnskit demo``: the main job — the verified map, then scenario (a) with and without avoidance.

Prints the singularity map (Table 1 plus the families it lacks) verified
against the SVD of J, then runs the straight line of E whose pseudo-inverse solution crosses L2 (Fig. 7)
with the pseudo-inverse, plain PNS, and PNS with the distance layer (repulsive
force; radial safety sphere), prints the comparison table, and writes the
figures and standalone HTML replays (paths printed). ``--serve`` shows the
PNS + sphere replay on a live meshcat server on 127.0.0.1 instead. Last, with the extra
``pnskit[plan]``, one planned Cartesian path: a line of E along which the local planner is
pushed off the path, planned with look-ahead by :func:`pnskit.plan.plan_path`.
"""

from __future__ import annotations

import time
from pathlib import Path

import typer

from .app import command, show_progress
from .app import console as make_console
from .options import check_rate

DEMO_METHODS = ("pinv", "pns", "pns+force", "pns+sphere")


@command("demo")
def demo_command(
    out: Path = typer.Option(Path("out/demo"), help="Folder for logs, figures and HTML replays."),
    serve: bool = typer.Option(False, "--serve", help="Start a live meshcat server on 127.0.0.1 and keep it open."),
    rate: float = typer.Option(1000.0, help="Control rate [Hz]."),
) -> None:
    """Scenario (a): pinv walks through L2; PNS with avoidance goes around it, tracking exactly."""
    from .. import PNS, figures, load_arm
    from ..control import Planner
    from ..scenarios import make_scenario, make_solver
    from ..singularity import COMPLETE
    from .map_cmd import verify_table
    from .tables import metrics_table, plan_and_sim_table

    check_rate(rate)
    console = make_console()
    progress = show_progress(console)
    started = time.perf_counter()
    arm = load_arm()
    out.mkdir(parents=True, exist_ok=True)
    # 1. The map: Table 1 and the families it lacks, each checked against the SVD of J.
    verify_table(console, COMPLETE, arm, samples=200, seed=0, frame="E",
                 title="Singularity map: Table 1 (L1–A6) + the families it lacks (W*), 200 samples each")
    sc = make_scenario("line_through_L2", arm)
    console.print(f"[bold]pnskit demo[/bold] — {sc.description}")
    logs, rows, written = {}, [], []
    for method in DEMO_METHODS:
        planner = Planner(arm, make_solver(method, arm, sc.q0), rate=rate)
        log = planner.run(sc.q0, sc.reference, progress=progress)
        logs[method] = log
        rows.append((sc.name, method, log.summary(arm)))
        written.append(log.save(out / f"log_{method.replace('+', '_')}.npz"))
    tbl, text = metrics_table(rows, f"Scenario (a), {sc.name}: straight line of E through L2", console.width)
    console.print(tbl)
    console.print(text)

    # 2. From the home pose (on L2, A1, A5, W0, WE0 at once): the paper's method against the envelope.
    home = arm.neutral()
    home[arm.joint_index("TL")] = 0.3
    from ..control import StraightLine

    line = StraightLine(duration=2.0, start=arm.placement(home), end=arm.position(home) + [0.1, 0.0, 0.0],
                        gain=10.0, profile="constant")
    home_rows = []
    for method, solver in (("paper+avoidance", PNS.paper(arm, avoid_singularities=True)),
                           ("pns+avoidance", PNS(arm, avoid_singularities=True))):
        log = Planner(arm, solver, rate=rate).run(home, line, progress=progress)
        home_rows.append(("home pose", method, log.summary(arm)))
        written.append(log.save(out / f"log_home_{method.replace('+', '_')}.npz"))
    tbl, _ = metrics_table(home_rows, "From the home pose (singular), E at 5 cm/s: the paper's method vs the envelope",
                            console.width)
    console.print(tbl)
    console.print("  (columns as above; the paper's method is not bound by the envelope: its q̇ and q̈ are not "
                  "limited, so its samples over a limit are the point of the comparison)")

    # 3. Scenario (a) executed on a dynamic arm (MuJoCo), beside its kinematic plan.
    try:
        from ..sim import compare
    except ImportError as exc:
        console.print(f"[yellow]skipped the MuJoCo rows:[/yellow] {exc}")
    else:
        cmp = compare(arm, lambda: make_solver("pns+sphere", arm, sc.q0), sc.q0, sc.reference, rate=rate)
        tbl, text = plan_and_sim_table(cmp, arm, "Scenario (a), pns+sphere: kinematic plan and MuJoCo execution",
                                         console.width)
        console.print(tbl)
        console.print(text)

    written += _planned_path(console, arm, out, rate)

    figures.singular_values_along(logs, arm=arm, title=sc.description, path=out / "singular_values.png")
    written.append(out / "singular_values.png")
    written.append(_distance_figure(logs, out / "distance.png"))
    if serve:
        from ..viewer import ArmViewer

        viewer = ArmViewer(arm)
        viewer.replay(logs["pns+sphere"])
        console.print(f"live meshcat viewer (PNS + safety sphere replay): {viewer.url}  — Ctrl-C to stop")
        viewer.serve_forever()
        return
    from ..viewer import ArmViewer

    for method in ("pinv", "pns+sphere"):
        viewer = ArmViewer(arm, serve=False)
        viewer.replay(logs[method])
        written.append(viewer.export_html(out / f"replay_{method.replace('+', '_')}.html",
                                          title=f"pnskit — scenario (a), {method}"))
    console.print("wrote:")
    for path in written:
        console.print(f"  {path}")
    console.print(f"demo finished in {time.perf_counter() - started:.1f} s")


def _planned_path(console, arm, out: Path, rate: float) -> list[Path]:
    """Section 4: a stored walking task, local PNS with avoidance against plan_path (extra [plan])."""
    try:
        from ..plan import PathOptions, plan_path
        from ..plan.tasks import load_walking_tasks
    except ImportError as exc:
        console.print(f"[yellow]skipped the planned path:[/yellow] {exc}")
        return []
    from .. import PNS
    from ..control import Planner
    from ..viewer import ArmViewer, show_plan
    from .tables import metrics_table

    task = load_walking_tasks()[2]
    line = task.reference(arm)
    plan = plan_path(arm, task.q0, line, options=PathOptions(rate=rate))
    line.gain = 50.0
    rows = [("line of E", "pns+avoidance (local)",
             Planner(arm, PNS(arm, avoid_singularities=True), rate=rate).run(task.q0, line).summary(arm)),
            ("line of E", "plan_path, tracked by PNS",
             Planner(arm, PNS(arm), rate=rate).run(task.q0, plan).summary(arm))]
    tbl, _ = metrics_table(rows, f"Planning on the map: a 3 s line of E that walks the pseudo-inverse into "
                                 f"{task.manifold} (plan_path: fraction {plan.fraction:.2f}, planned in "
                                 f"{plan.info['planning_time']:.2f} s)", console.width)
    console.print(tbl)
    viewer = ArmViewer(arm, serve=False)
    show_plan(viewer, plan)
    return [plan.save(out / "planned_path.npz"),
            viewer.export_html(out / "replay_planned_path.html", title="pnskit — plan_path on the map")]


def _distance_figure(logs, path: Path) -> Path:
    """Distance d to the nearest manifold (eq. 9) over time, per method, with the sphere radii."""
    import matplotlib.pyplot as plt

    from ..avoidance.defaults import DEFAULT_D_CIRC, DEFAULT_D_SAFE

    fig, ax = plt.subplots(figsize=(7, 3.2))
    for method, log in logs.items():
        ax.plot(log.t, log.distance, label=method)
    ax.axhline(DEFAULT_D_SAFE, color="grey", ls="--", lw=0.8)
    ax.axhline(DEFAULT_D_CIRC, color="k", ls=":", lw=0.8)
    ax.text(0.02, DEFAULT_D_SAFE * 1.08, "d_safe", fontsize=8, color="grey")
    ax.text(0.02, DEFAULT_D_CIRC * 1.08, "d_circ", fontsize=8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("d to nearest manifold [rad]")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
