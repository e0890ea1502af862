"""``pnskit map``: the singularity map, verified against the SVD of J, and the numerical mapper.

* ``pnskit map --verify [--complete]``: sample every manifold of Table 1 (and,
  with ``--complete``, the families it lacks) and check σ_min/σ_max.
* ``pnskit map --search [--robot rtr6|ur5|panda] [--starts N] [--seed S]
  [--workers W | --scheduler tcp://host:port]``: random-start search for
  singular configurations, run in chunks in a local process pool (default) or
  on a Dask cluster, merged deterministically, then grouped into families
  (:func:`pnskit.singularity.discover`). For RTR⁶ it also reports the fraction
  of singular configurations that Table 1 and the complete map classify.
* ``pnskit map --robot NAME|path.urdf [--frame F] [--starts N] [--seed S]
  [--locked j1,j2] [--scheduler tcp://…] [--out map.json]``: the arm's
  singular map (:func:`pnskit.singularity.map_arm`) as a compact table, written
  to a JSON map file (default ``out/<robot>-singular-map.json``).
"""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from .app import command, fail, given, refuse_unless, show_progress
from .app import console as make_console
from .options import check_frame, load_robot_option

#: Options of each mode of ``pnskit map`` (parameter names); any other option given is refused.
LIST_OPTIONS = ("robot", "complete")
VERIFY_OPTIONS = ("verify", "complete", "robot", "samples", "seed", "frame")
SEARCH_OPTIONS = ("search", "robot", "starts", "seed", "workers", "scheduler", "chunk", "json_out", "frame")
MAP_OPTIONS = ("robot", "starts", "seed", "scheduler", "frame", "locked", "out", "workers")


def verify_table(console: Console, manifolds, arm, samples: int, seed: int, frame: str, title: str) -> bool:
    from ..singularity import verify_manifold

    table = Table(title=title)
    for col in ("manifold", "pinned joints / relations", "branches", "samples", "worst σ_min/σ_max [–]", "verdict"):
        table.add_column(col, overflow="fold")
    all_ok = True
    with Progress(console=console, transient=True, disable=not show_progress(console)) as progress:
        task = progress.add_task("verifying manifolds", total=len(manifolds))
        for m in manifolds:
            check = verify_manifold(arm, m, samples=samples, rng=seed, frame=frame)
            ok = check.verified
            all_ok &= ok
            table.add_row(m.name, m.rule, str(len(m.branches)), str(samples), f"{check.worst_ratio:.2e}",
                          "[green]singular[/green]" if ok else "[red]NOT singular[/red]")
            progress.advance(task)
    console.print(table)
    return all_ok


def _search(console: Console, robot: str, starts: int, seed: int, workers: int, scheduler: str | None,
            frame: str | None, chunk: int, json_path: Path | None) -> None:
    import numpy as np

    from ..robots import robot_end_frame
    from ..singularity import discover
    from ..singularity.discover import angle_text
    from ..singularity.search import run_search

    arm = load_robot_option(robot)
    frame = check_frame(arm, frame or robot_end_frame(robot))
    where = f"Dask scheduler {scheduler}" if scheduler else (f"{workers} local process(es)")
    console.print(f"searching {robot} for singular configurations: {starts} starts on {where}")
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console, disable=not show_progress(console)) as progress:
        task = progress.add_task(f"searching {robot} on {where}", total=starts)
        res = run_search(robot, starts, seed, frame, workers=workers, scheduler=scheduler, chunk=chunk,
                         progress=lambda done, total: progress.update(task, completed=done))
    S = res.singular_configurations
    console.print(f"{len(S)} of {starts} starts converged to σ_min/σ_max ≤ {res.keep_ratio:g} (frame {frame})")
    fams = discover(arm, frame=frame, configurations=S)
    table = Table(title=f"Singular families of {arm.model.name} found from {starts} starts (seed {seed})")
    for col in ("family", "dim", "pinned", "related / relation", "free", "members", "branches"):
        table.add_column(col, overflow="fold")
    for f in fams:
        pins = "; ".join(f"{j}∈{{{', '.join(angle_text(v) for v in vals)}}}" for j, vals in f.pinned.items())
        rel = (", ".join(f.related) + ": " if f.related else "") + (f.closed_form() or "; ".join(f.relations))
        table.add_row(f.name, str(f.dimension), pins or "-", rel or "-", ", ".join(f.free) or "-",
                      str(f.count), str(len(f.branches)))
    console.print(table)
    summary = {"robot": robot, "starts": starts, "seed": seed, "frame": frame, "singular": int(len(S)),
               "families": [{"name": f.name, "dimension": f.dimension,
                             "pinned": {j: list(v) for j, v in f.pinned.items()}, "related": list(f.related),
                             "relations": f.relations, "closed_form": f.closed_form(), "free": list(f.free),
                             "members": f.count,
                             "branches": len(f.branches)} for f in fams]}
    if robot.lower() == "rtr6" and len(S):
        from ..singularity import PUBLISHED
        from ..singularity.complete import COMPLETE

        pub = np.array([any(m.contains(q, 1e-6) for m in PUBLISHED) for q in S])
        comp = np.array([any(m.contains(q, 1e-6) for m in COMPLETE) for q in S])
        console.print(f"classified by Table 1 (PUBLISHED): {pub.mean():.1%}; by COMPLETE: {comp.mean():.1%}")
        summary.update(fraction_published=float(pub.mean()), fraction_complete=float(comp.mean()))
    if json_path:
        json_path.write_text(json.dumps(summary, indent=2, ensure_ascii=False))
        console.print(f"wrote {json_path}")


def _map_arm(console: Console, robot: str, starts: int | None, seed: int, scheduler: str | None, frame: str | None,
             locked: str | None, out: Path | None, workers: int) -> None:
    from ..singularity.mapper import DEFAULT_STARTS, map_arm

    arm = load_robot_option(robot)
    if frame is not None:
        check_frame(arm, frame)
    locked_joints = None if locked is None else [j.strip() for j in locked.split(",") if j.strip()]
    m = map_arm(arm, frame=frame, starts=starts or DEFAULT_STARTS, seed=seed, scheduler=scheduler,
                progress=lambda line: console.print(line), locked_joints=locked_joints, robot=robot,
                workers=workers if scheduler is None and workers > 1 else 1)
    title = (f"Singular map of {arm.model.name} ({robot}), frame {m.frame}"
             + (f", locked {', '.join(m.locked_joints)}" if m.locked_joints else ""))
    table = Table(title=title)
    for col in ("family", "dim", "pinned", "condition", "free", "members", "branches"):
        table.add_column(col, overflow="fold")
    for row in m.rows(short=True):
        table.add_row(*row)
    console.print(table)
    console.print(m.legend())
    console.print(m.summary())
    stem = Path(robot).stem if robot.lower().endswith(".urdf") else robot
    path = m.save(out or Path("out") / f"{stem}-singular-map.json")
    console.print(f"wrote {path}")


@command("map")
def map_command(
    ctx: typer.Context,
    verify: bool = typer.Option(False, "--verify", help="Sample every manifold of the bundled RTR⁶ arm's analytic "
                                "map and check σ_min/σ_max against the SVD of J."),
    complete: bool = typer.Option(False, "--complete", help="RTR⁶ only: also the families Table 1 lacks "
                                  "(with --verify or alone)."),
    search: bool = typer.Option(False, "--search", help="Random-start search + family discovery."),
    robot: str = typer.Option("rtr6", help="Robot: rtr6, ur5, ur10, panda, xarm7, z1, or a URDF path. "
                              "Any robot but rtr6 without --search: map it (map_arm)."),
    starts: int = typer.Option(None, "--starts", min=1, help="Random starts (--search: 2000; map: per round, 400)."),
    locked: str = typer.Option(None, "--locked", help="Map: joints to lock, comma-separated (default: automatic)."),
    out: Path = typer.Option(None, "--out", help="Map: the JSON map file to write "
                             "(default: out/<robot>-singular-map.json)."),
    workers: int = typer.Option(2, "--workers", min=1, help="Local worker processes (1 = in-process)."),
    scheduler: str = typer.Option(None, "--scheduler", help="Dask scheduler address (tcp://host:port), "
                                  "instead of --workers."),
    chunk: int = typer.Option(50, "--chunk", min=1, help="--search: starts per task."),
    json_out: Path = typer.Option(None, "--json", help="--search: write the search summary to this JSON file."),
    samples: int = typer.Option(200, min=1, help="--verify: samples per manifold (every sign variant in turn)."),
    seed: int = typer.Option(0, help="Random seed (samples and search starts)."),
    frame: str = typer.Option(None, help="Frame whose Jacobian is checked (default: the robot's end frame)."),
) -> None:
    """Show the a-priori singularity map (Table 1); --verify checks it, --search maps numerically,
    --robot NAME maps any arm."""
    from .. import load_arm
    from ..singularity import PUBLISHED

    rtr6 = robot.lower() == "rtr6"
    if (verify or complete) and not rtr6:
        flag = "--verify" if verify else "--complete"
        fail(f"{flag} checks the analytic maps of the bundled RTR⁶ arm (Table 1 and the families it lacks) and "
             f"does not apply to --robot {robot}; to map {robot} numerically: pnskit map --robot {robot}")
    if given(ctx, "workers") and given(ctx, "scheduler"):
        fail("--workers and --scheduler do not apply together: local worker processes, or a Dask cluster")
    if search:
        refuse_unless(ctx, SEARCH_OPTIONS + (VERIFY_OPTIONS if verify else ()),
                      "--search" + (" --verify" if verify else ""))
    elif verify:
        refuse_unless(ctx, VERIFY_OPTIONS, "--verify (the analytic map of rtr6)")
    elif not rtr6:
        refuse_unless(ctx, MAP_OPTIONS, f"mapping --robot {robot}")
    else:
        refuse_unless(ctx, LIST_OPTIONS, "the listing of Table 1 (add --verify, --search or --robot NAME)")

    console = make_console()
    if not search and not verify and not rtr6:
        _map_arm(console, robot, starts, seed, scheduler, frame, locked, out, workers)
        return
    if search:
        _search(console, robot, starts or 2000, seed, workers, scheduler, frame, chunk, json_out)
        if not verify:
            return
    arm = load_arm()
    frame_e = check_frame(arm, frame or "E")
    manifolds = PUBLISHED
    if complete:
        from ..singularity.complete import COMPLETE

        manifolds = COMPLETE
    title = f"Singularity map of {arm.model.name} ({'complete' if complete else 'Table 1'}), frame {frame_e}"
    if verify:
        all_ok = verify_table(console, manifolds, arm, samples, seed, frame_e, title)
        verdict = "all manifolds verified" if all_ok else "SOME MANIFOLDS FAILED"
        console.print(f"threshold σ_min/σ_max ≤ 1e-9; {verdict}")
        if not all_ok:
            raise typer.Exit(code=1)
    else:
        table = Table(title=title)
        for col in ("manifold", "pinned joints / relations", "branches", "source"):
            table.add_column(col, overflow="fold")
        for m in manifolds:
            table.add_row(m.name, m.rule, str(len(m.branches)), m.source)
        console.print(table)
