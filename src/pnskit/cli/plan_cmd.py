"""``pnskit plan path|motion``: global planning on the singular map (``pnskit.plan``, extra ``[plan]``).

* ``pnskit plan path [--task N]``: a stored walking task (a straight line of E at constant twist along
  which the pseudo-inverse walks into the map), or ``--q0 "q1,…,q8" --line "dx,dy,dz" [--duration T]``:
  E along a straight line from FK(q0) by (dx, dy, dz) [m]. Plans it with :func:`pnskit.plan.plan_path`.
* ``pnskit plan motion [--pair N]``: a seeded start/goal pair whose straight joint line crosses the
  map, or ``--start "…" --goal "…"``; ``--planner`` (an OMPL planner) and ``--time-limit`` [s] of
  the search. Plans it with :func:`pnskit.plan.plan_motion`.
* Both: ``--obstacle box:SX,SY,SZ@X,Y,Z | sphere:R@X,Y,Z | cylinder:R,L@X,Y,Z`` (repeatable, world [m]),
  ``--seed``, ``--out FILE.npz`` (the trajectory), ``--html FILE.html`` (a replay with the obstacles and
  the nearness to the map), ``--mujoco`` (execute it on the simulated arm and report the tracking).

Bad input, and an option of the other kind (``plan motion --task 3``), is one line on stderr and
exit code 2; a plan that did not plan the whole request (fraction < 1: its table, its reason) exits
with ``EXIT_FAILURE`` (1, of ``pnskit.cli.app``).
"""

from __future__ import annotations

from pathlib import Path

import typer

from .app import EXIT_FAILURE, command, fail, given, refuse_unless
from .app import console as make_console
from .options import check_choice
from .tables import Column, legend, table

KINDS = ("path", "motion")

#: Options of each kind (parameter names), besides the shared ones.
PATH_OPTIONS = ("task", "q0", "line", "duration")
#: The longest --line per axis [m] and --duration [s] a request takes (far beyond any arm's reach and task).
MAX_LINE, MAX_DURATION = 100.0, 3600.0
MOTION_OPTIONS = ("pair", "start", "goal", "planner", "time_limit")
SHARED_OPTIONS = ("kind", "obstacle", "seed", "out", "html", "mujoco")

#: The bundled arm's joints, as the help names them.
_JOINTS = r"8 comma-separated joint values TR,TL,SH,UA,EL,LA,WT,WP \[rad; TL in m]"  # \[: not rich markup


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
             start: str | None, goal: str | None, seed: int, planner: str, time_limit: float):
    """The planning request: ``(description, obstacles -> Trajectory)``."""
    from ..control import StraightLine
    from ..errors import InputError
    from ..plan import MotionOptions, PathOptions, plan_motion, plan_path
    from ..plan.tasks import crossing_pairs, load_walking_tasks

    if kind == "path":
        if (q0 is None) != (line is None):
            raise InputError("--q0 and --line go together")
        if q0 is not None and line is not None:
            q = arm.check_q(parse_vector(q0, "--q0", arm.nq), "--q0")
            M = arm.placement(q)
            offset = parse_vector(line, "--line", 3)
            if not all(abs(x) <= MAX_LINE for x in offset):  # 1e300 overflowed the path's stations
                raise InputError(f"--line must be finite and within ±{MAX_LINE:g} m per axis, got {line!r}")
            if not 0.0 < duration <= MAX_DURATION:  # 1e300 s left TOPP-RA's spline no finite slope
                raise InputError(f"--duration must be in (0, {MAX_DURATION:g}] s, got {duration!r}")
            straight = StraightLine(duration=duration, start=M, end=M.translation + offset, profile="constant")
            return f"E along a line by {line} m in {duration:g} s", (
                lambda obs: plan_path(arm, q, straight, obs, PathOptions(seed=seed), progress=True))
        tasks = load_walking_tasks()
        if not 0 <= task < len(tasks):
            raise InputError(f"--task must be in 0…{len(tasks) - 1}, got {task}")
        wt = tasks[task]
        twist = wt.reference(arm)
        return (f"walking task {task} (the pseudo-inverse reaches σ ratio {wt.walk_min_ratio:.1e} near "
                f"{wt.manifold})", lambda obs: plan_path(arm, wt.q0, twist, obs, PathOptions(seed=seed),
                                                         progress=True))
    if (start is None) != (goal is None):
        raise InputError("--start and --goal go together")
    if start is not None and goal is not None:
        qa, qb = (arm.check_q(parse_vector(x, n, arm.nq), n) for x, n in ((start, "--start"), (goal, "--goal")))
        text = "from --start to --goal"
    else:
        if not 0 <= pair < 20:
            raise InputError(f"--pair must be in 0…19, got {pair}")
        qa, qb = crossing_pairs(arm, pair + 1, seed=17)[pair]
        text = f"crossing pair {pair} (its straight joint line passes through the map)"
    options = MotionOptions(planner=planner, seed=seed, time_limit=time_limit)  # type: ignore[arg-type]
    return text, lambda obs: plan_motion(arm, qa, qb, obs, options)


@command("plan")
def plan_command(
    ctx: typer.Context,
    kind: str = typer.Argument("path", help="path (Cartesian, plan_path) | motion (joint space, plan_motion)"),
    task: int = typer.Option(0, help="path: index of a stored walking task."),
    q0: str | None = typer.Option(None, "--q0", help=f"path: start configuration, {_JOINTS}."),
    line: str | None = typer.Option(None, help=r"path: straight line of E by dx,dy,dz \[m] (world) from FK(--q0)."),
    duration: float = typer.Option(3.0, help=r"path: duration of --line \[s]."),
    pair: int = typer.Option(0, help="motion: index of a seeded crossing pair (0…19)."),
    start: str | None = typer.Option(None, help=f"motion: start configuration, {_JOINTS}."),
    goal: str | None = typer.Option(None, help=f"motion: goal configuration, {_JOINTS}."),
    planner: str = typer.Option("RRTConnect", help="motion: OMPL planner (RRTConnect, RRT, RRTstar, PRM, "
                                "KPIECE1, BITstar, …)."),
    time_limit: float = typer.Option(10.0, help=r"motion: time limit of the search \[s]."),
    obstacle: list[str] = typer.Option(
        [], help=r"An obstacle, world frame \[m]: sphere:R@X,Y,Z (radius R), box:SX,SY,SZ@X,Y,Z (edge lengths "
                 "along x, y, z), cylinder:R,L@X,Y,Z (radius R, length L along z); centred at X,Y,Z; repeatable."),
    seed: int = typer.Option(0, help="Random seed (OMPL, restarts)."),
    out: Path | None = typer.Option(None, help="Write the trajectory (.npz)."),
    html: Path | None = typer.Option(None, help="Write a standalone meshcat replay (.html)."),
    mujoco: bool = typer.Option(False, "--mujoco/--no-mujoco", help="Execute the plan on the MuJoCo arm."),
) -> None:
    """Plan E along a path (or the arm between two configurations) around the map and obstacles.

    Exit code 0: the whole request was planned; 1: the plan stops short (fraction < 1, the
    reason in the table); 2: the input was refused."""
    check_choice(kind, KINDS, "kind")
    own = PATH_OPTIONS if kind == "path" else MOTION_OPTIONS
    refuse_unless(ctx, SHARED_OPTIONS + own, f"plan {kind}")
    explicit = ("q0", "line") if kind == "path" else ("start", "goal")
    if given(ctx, own[0]) and any(given(ctx, n) for n in explicit):
        fail(f"--{own[0]} picks a stored {'task' if kind == 'path' else 'pair'}; --{explicit[0]} and "
             f"--{explicit[1]} give one: not both")
    try:
        from .. import plan as _plan  # noqa: F401  (raises ImportError naming the extra)
    except ImportError as exc:
        fail(str(exc))
    from .. import load_arm

    arm = load_arm()
    obstacles = [parse_obstacle(text, i) for i, text in enumerate(obstacle)]
    text, run = _request(kind, arm, task, pair, q0, line, duration, start, goal, seed, planner, time_limit)
    traj = run(obstacles)
    _report(arm, kind, text, traj, out, html, mujoco)
    if not traj.success:
        raise typer.Exit(code=EXIT_FAILURE)


#: Columns of the plan's table (the E and θ errors only for ``plan path``).
PLAN_COLUMNS = {
    "outcome": Column("outcome", "planned, or why the plan stops short", numeric=False),
    "fraction": Column("fraction [–]", "share of the request planned (1 = all of it)"),
    "duration": Column("duration [s]", "duration of the planned trajectory"),
    "planning": Column("planning [s]", "wall-clock time the planner took"),
    "ratio": Column("min σmin/σmax [–]", "smallest ratio of J's extreme singular values along the plan (0 = singular)"),
    "position": Column("max |E err| [mm]", "largest distance of the planned E from the requested path"),
    "orientation": Column("max |θ err| [mrad]", "largest angle between the planned and the requested orientation"),
    "speed": Column("max |q̇|/v [–]", "largest joint speed over its speed limit"),
    "acceleration": Column("max |q̈|/a [–]", "largest joint acceleration over its acceleration limit"),
}


def _report(arm, kind: str, text: str, traj, out: Path | None, html: Path | None, mujoco: bool) -> None:
    console = make_console()
    info = traj.info
    keys = [k for k in PLAN_COLUMNS if kind == "path" or k not in ("position", "orientation")]
    cells = {"outcome": "planned" if traj.success else traj.reason, "fraction": f"{traj.fraction:.3f}",
             "duration": f"{traj.duration:.3f}", "planning": f"{info.get('planning_time', float('nan')):.2f}",
             "ratio": f"{info.get('min_ratio', float('nan')):.2e}",
             "position": f"{1e3 * info['max_position_error']:.4f}" if "max_position_error" in info else "",
             "orientation": f"{1e3 * info['max_orientation_error']:.4f}" if "max_orientation_error" in info else "",
             "speed": f"{info.get('speed_ratio', 0.0):.3f}",
             "acceleration": f"{info.get('acceleration_ratio', 0.0):.3f}"}
    cols = [PLAN_COLUMNS[k] for k in keys]
    console.print(table(f"pnskit plan {kind}: {text}", cols, [[cells[k] for k in keys]], console.width))
    console.print(legend(cols))
    if traj.message:
        console.print(traj.message)
    if out is not None:
        console.print(f"trajectory written to {traj.save(out)}")
    if mujoco and len(traj) > 1:
        try:
            from ..sim import MujocoPlant
        except ImportError as exc:
            fail(f"--mujoco needs MuJoCo ({exc}); install the extra: pip install 'pnskit[sim]'")

        run = traj.execute(MujocoPlant(arm))
        console.print(f"MuJoCo execution: max |q − q_plan| = {run['error'].max():.2e} rad, "
                      f"effort saturated on {int(run['saturated'].any(axis=1).sum())} of {len(traj)} samples")
    if html is not None:
        from ..viewer import ArmViewer, show_plan

        viewer = ArmViewer(arm, serve=False)
        show_plan(viewer, traj)
        console.print(f"replay written to {viewer.export_html(html, title=f'pnskit plan {kind}')}")
