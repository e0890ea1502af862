"""``pnskit plan path|motion``: global planning on the singular map (``pnskit.plan``, extra ``[plan]``).

* ``pnskit plan path [--task N]``: a stored walking task (a straight line of E at constant twist along
  which the pseudo-inverse walks into the map), or ``--q0 "q1,…,q8" --line "dx,dy,dz" [--duration T]``:
  E along a straight line from FK(q0) by (dx, dy, dz) [m]. Plans it with :func:`pnskit.plan.plan_path`.
* ``pnskit plan motion [--pair N]``: a seeded start/goal pair whose straight joint line crosses the
  map, or ``--start "…" --goal "…"``. Plans it with :func:`pnskit.plan.plan_motion`.
* Both: ``--obstacle box:SX,SY,SZ@X,Y,Z | sphere:R@X,Y,Z | cylinder:R,L@X,Y,Z`` (repeatable, world [m]),
  ``--seed``, ``--out FILE.npz`` (the trajectory), ``--html FILE.html`` (a replay with the obstacles and
  the nearness to the map), ``--mujoco`` (execute it on the simulated arm and report the tracking).

Bad input gives one line on stderr and exit code 2.
"""

from __future__ import annotations

from pathlib import Path

import typer

from .app import app
from .app import console as make_console

KINDS = ("path", "motion")


def parse_vector(text: str, name: str, size: int | None = None) -> list[float]:
    """``"a,b,c"`` → floats (InputError naming ``name`` when it does not parse or has the wrong size)."""
    from ..errors import InputError

    try:
        values = [float(x) for x in text.replace(" ", "").split(",") if x != ""]
    except ValueError:
        raise InputError(f"{name} must be comma-separated numbers, got {text!r}") from None
    if size is not None and len(values) != size:
        raise InputError(f"{name} needs {size} numbers, got {len(values)} in {text!r}")
    return values


def parse_obstacle(text: str, index: int):
    """``kind:SIZE@POSITION`` → an :class:`~pnskit.collision.Obstacle`."""
    from ..collision import Obstacle
    from ..errors import InputError

    try:
        head, position = text.split("@")
        kind, size = head.split(":")
    except ValueError:
        raise InputError(f"obstacle {text!r} must read kind:size@x,y,z (e.g. box:0.1,0.1,0.1@0.5,0,1)") from None
    where = parse_vector(position, f"obstacle {index} position", 3)
    name = f"{kind}_{index}"
    if kind == "box":
        return Obstacle.box(parse_vector(size, "box size", 3), where, name=name)
    if kind == "sphere":
        return Obstacle.sphere(parse_vector(size, "sphere radius", 1)[0], where, name=name)
    if kind == "cylinder":
        r, length = parse_vector(size, "cylinder radius,length", 2)
        return Obstacle.cylinder(r, length, where, name=name)
    raise InputError(f"unknown obstacle kind {kind!r}; valid: box, sphere, cylinder")


def _request(kind: str, arm, task: int, pair: int, q0: str | None, line: str | None, duration: float,
             start: str | None, goal: str | None, seed: int):
    """The planning request: ``(description, obstacles -> Trajectory)``."""
    from ..errors import InputError
    from ..plan import plan_motion, plan_path
    from ..plan.tasks import crossing_pairs, load_walking_tasks
    from ..planner import StraightLine

    if kind == "path":
        if (q0 is None) != (line is None):
            raise InputError("--q0 and --line go together")
        if q0 is not None and line is not None:
            q = arm.check_q(parse_vector(q0, "--q0", arm.nq))
            M = arm.placement(q)
            end = M.translation + parse_vector(line, "--line", 3)
            straight = StraightLine(duration=duration, start=M, end=end, profile="constant")
            return f"E along a line by {line} m in {duration:g} s", (
                lambda obs: plan_path(arm, q, straight, obs, seed=seed, progress=True))
        tasks = load_walking_tasks()
        if not 0 <= task < len(tasks):
            raise InputError(f"--task must be in 0…{len(tasks) - 1}, got {task}")
        wt = tasks[task]
        twist = wt.reference(arm)
        return (f"walking task {task} (the pseudo-inverse reaches σ ratio {wt.walk_min_ratio:.1e} near "
                f"{wt.manifold})", lambda obs: plan_path(arm, wt.q0, twist, obs, seed=seed, progress=True))
    if (start is None) != (goal is None):
        raise InputError("--start and --goal go together")
    if start is not None and goal is not None:
        qa, qb = (arm.check_q(parse_vector(x, n, arm.nq)) for x, n in ((start, "--start"), (goal, "--goal")))
        text = "from --start to --goal"
    else:
        if not 0 <= pair < 20:
            raise InputError(f"--pair must be in 0…19, got {pair}")
        qa, qb = crossing_pairs(arm, pair + 1, seed=17)[pair]
        text = f"crossing pair {pair} (its straight joint line passes through the map)"
    return text, lambda obs: plan_motion(arm, qa, qb, obs, seed=seed)


@app.command("plan")
def plan_command(
    kind: str = typer.Argument("path", help="path (Cartesian, plan_path) | motion (joint space, plan_motion)"),
    task: int = typer.Option(0, help="path: index of a stored walking task."),
    pair: int = typer.Option(0, help="motion: index of a seeded crossing pair (0…19)."),
    q0: str | None = typer.Option(None, "--q0", help="path: start configuration, comma-separated."),
    line: str | None = typer.Option(None, help="path: straight line of E by dx,dy,dz (m) from FK(q0)."),
    duration: float = typer.Option(3.0, help="path: duration (s) of --line."),
    start: str | None = typer.Option(None, help="motion: start configuration."),
    goal: str | None = typer.Option(None, help="motion: goal configuration."),
    obstacle: list[str] = typer.Option([], help="kind:size@x,y,z (box, sphere, cylinder); repeatable."),
    seed: int = typer.Option(0, help="Random seed (OMPL, restarts)."),
    out: Path | None = typer.Option(None, help="Write the trajectory (.npz)."),
    html: Path | None = typer.Option(None, help="Write a standalone meshcat replay (.html)."),
    mujoco: bool = typer.Option(False, "--mujoco", help="Execute the plan on the MuJoCo arm."),
) -> None:
    """Plan E along a path (or the arm between two configurations) around the map and obstacles."""
    from ..errors import PnskitError

    try:
        if kind not in KINDS:
            raise _bad(f"unknown kind {kind!r}; valid: {', '.join(KINDS)}")
        from .. import load_arm
        from .. import plan as _plan  # noqa: F401  (raises ImportError naming the extra)

        arm = load_arm()
        obstacles = [parse_obstacle(text, i) for i, text in enumerate(obstacle)]
        text, run = _request(kind, arm, task, pair, q0, line, duration, start, goal, seed)
        traj = run(obstacles)
    except (PnskitError, ValueError, ImportError) as exc:
        typer.echo(f"error: {' '.join(str(exc).split())}", err=True)
        raise typer.Exit(code=2) from None
    _report(arm, kind, text, traj, out, html, mujoco)


def _bad(message: str):
    from ..errors import InputError

    return InputError(message)


def _report(arm, kind: str, text: str, traj, out: Path | None, html: Path | None, mujoco: bool) -> None:
    from rich.table import Table

    console = make_console()
    info = traj.info
    table = Table(title=f"pnskit plan {kind}: {text}")
    for col in ("fraction", "reason", "duration (s)", "planning (s)", "min σmin/σmax", "max |E err| (mm)",
                "max |θ err| (mrad)", "max |q̇|/v", "max |q̈|/a"):
        table.add_column(col, justify="right")
    table.add_row(f"{traj.fraction:.3f}", traj.reason or "—", f"{traj.duration:.3f}",
                  f"{info.get('planning_time', float('nan')):.2f}", f"{info.get('min_ratio', float('nan')):.2e}",
                  f"{1e3 * info['max_position_error']:.4f}" if "max_position_error" in info else "—",
                  f"{1e3 * info['max_orientation_error']:.4f}" if "max_orientation_error" in info else "—",
                  f"{info.get('speed_ratio', 0.0):.3f}", f"{info.get('acceleration_ratio', 0.0):.3f}")
    console.print(table)
    if traj.message:
        console.print(traj.message)
    if out is not None:
        console.print(f"trajectory written to {traj.save(out)}")
    if mujoco and len(traj) > 1:
        from ..sim import MujocoPlant

        run = traj.execute(MujocoPlant(arm))
        console.print(f"MuJoCo execution: max |q − q_plan| = {run['error'].max():.2e} rad, "
                      f"effort saturated on {int(run['saturated'].any(axis=1).sum())} of {len(traj)} samples")
    if html is not None:
        from ..viewer import ArmViewer, show_plan

        viewer = ArmViewer(arm, serve=False)
        show_plan(viewer, traj)
        console.print(f"replay written to {viewer.export_html(html, title=f'pnskit plan {kind}')}")
