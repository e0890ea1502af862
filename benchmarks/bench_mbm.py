"""MotionBenchMaker's Panda set: plan_motion against OMPL + coal assembled by hand, VAMP's published figures.

The vendored problems (``benchmarks/data/mbm``: 7 scenes × 100, the Panda with VAMP's 59 spheres,
its SRDF), each obstacle read by :func:`pnskit.plan.load_scene`. Per problem and method, one fresh
call, wall time end to end:

* ``plan_motion``: defaults (clearance 5 mm, σ_min/σ_max ≥ 5·10⁻³, RRTConnect, 10 s), the
  :class:`~pnskit.plan.ValidityChecker` built inside the timed call (it builds the collision
  model); returns a timed trajectory. Checked afterwards, outside the timing: every control sample
  collision-free by coal (the collision model's query at clearance 0), inside the limits, speed and
  acceleration within the limits by finite differences, σ ratio ≥ the floor.
* ``OMPL + coal``: what a user assembles by hand — OMPL's RRTConnect in the joint box, a Python
  validity callback on Pinocchio/coal (``pin.computeCollisions`` over the same spheres and pairs),
  OMPL's discrete motion validator at the same 0.01 rad, ``simplifySolution``; no σ criterion,
  no clearance, no timing (a geometric path). 10 s.
* ``pyroboplan`` where it is installed (``make bench`` installs it; its RRT-Connect needs only numpy,
  Pinocchio and meshcat, while its declared dependencies pin drake and exact versions of Pinocchio and
  matplotlib, so it is installed without them): bidirectional RRT-Connect on the same Pinocchio/coal
  collision model (its ``check_collisions_at_state``: ``pin.computeCollisions``), its default 0.05 rad
  edge step, then its ``shortcut_path``; no σ criterion, no clearance, no timing. 10 s. Run on the
  quick set and ``--per-scene`` ≤ 10 only (its median is seconds: on all 700 it would take hours).
* VAMP: its authors' numbers (not measured here).

A problem is valid when its start and goal are out of contact by coal on the benchmark's own sphere
model (clearance 0); a refused end is checked so, and the target counts the valid problems.

Usage::

    python bench_mbm.py            # all 700 (make bench)
    python bench_mbm.py --quick    # the first 3 problems of each scene (21)
    python bench_mbm.py --per-scene 10
    python bench_mbm.py --quick --no-baseline --cpu-parts   # plan_motion alone, its parts in CPU time
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import time
from pathlib import Path

import numpy as np

from _common import RESULTS, run_metadata
from pnskit import load_arm
from pnskit.collision import CollisionModel
from pnskit.plan import MotionOptions, ValidityChecker, load_scene, plan_motion

DATA = Path(__file__).resolve().parent / "data" / "mbm"
TIME_LIMIT = 10.0
RESOLUTION = 0.01
#: plan_motion's parts [s] as the rows hold them: the checker's build (timed here), info's parts, the rest.
PARTS = ("build_time", "endpoints_time", "search_time", "simplify_time", "shorten_time", "detour_time", "timing_time",
         "verify_time", "other_time")
PART_NAMES = ("build", "endpoints", "search", "simplification", "shortening", "detour", "timing", "verification",
              "rest")
VAMP = {"solved": "699/700", "median_ms": 0.099, "p95_ms": 0.442, "max_ms": 1.2,
        "machine": "AMD Ryzen 9 7950X, one core, RRT-Connect + simplification"}


def problems(per_scene: int | None) -> list[dict]:
    out, seen = [], {}
    for p in json.load(gzip.open(DATA / "mbm_panda.json.gz", "rt"))["problems"]:
        seen[p["scene"]] = seen.get(p["scene"], 0) + 1
        if per_scene is None or seen[p["scene"]] <= per_scene:
            out.append(p)
    return out


def path_length(Q: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(Q, axis=0), axis=1).sum()) if len(Q) > 1 else 0.0


def run_plan_motion(arm, p: dict, obstacles) -> dict:
    c0, t0 = time.process_time(), time.perf_counter()
    checker = ValidityChecker.from_options(arm, obstacles)  # ValidityOptions(): clearance 5 mm, σ floor 5e-3
    built = time.perf_counter() - t0
    traj = plan_motion(arm, p["q_start"], p["q_goal"], options=MotionOptions(time_limit=TIME_LIMIT), validity=checker)
    seconds = time.perf_counter() - t0
    row = {"method": "plan_motion", "ok": bool(traj.success), "time": seconds, "reason": traj.reason,
           "cpu_time": time.process_time() - c0}  # the process's CPU time: less noisy on a shared machine
    info = traj.info
    for k in PARTS[1:-1]:
        row[k] = float(info.get(k, 0.0))
    row["build_time"] = built
    # the rest: input checks, the result's poses, σ ratios and feed-forward twists
    row["other_time"] = seconds - sum(row[k] for k in PARTS[:-1])
    if traj.success:
        row.update(verify(arm, checker, traj))
    elif row["reason"].startswith(("start", "goal")):
        row["contact"] = contact(checker, p)
    return row


def contact(checker: ValidityChecker, p: dict) -> dict:
    """The least coal distance [m] of the start and the goal (the collision model at clearance 0): an
    end below 0 is in contact, so the problem is not valid, whatever plan_motion says."""
    cm = checker.collision
    assert cm is not None
    return {k: float(cm.distances(np.asarray(p[f"q_{k}"], float)).min()) for k in ("start", "goal")}


def verify(arm, checker: ValidityChecker, traj) -> dict:
    """The independent checks of a plan_motion trajectory (module doc)."""
    cm = checker.collision
    assert cm is not None
    hits = sum(cm.in_collision(q, 0.0) for q in traj.q)
    dt = np.diff(traj.t)
    qd = np.diff(traj.q, axis=0) / dt[:, None]
    qdd = np.diff(qd, axis=0) / dt[1:, None]
    v = float((np.abs(qd) / arm.velocity_limit).max()) if len(qd) else 0.0
    a = float((np.abs(qdd) / arm.acceleration_limit).max()) if len(qdd) else 0.0
    inside = bool(((traj.q >= arm.lower - 1e-9) & (traj.q <= arm.upper + 1e-9)).all())
    ratio = float(checker.ratio(traj.q).min())
    return {"collisions": int(hits), "speed_ratio": v, "acc_ratio": a, "inside": inside, "min_ratio": ratio,
            "length": path_length(traj.q), "duration": float(traj.t[-1]),
            "within_limits": bool(inside and v <= 1 + 1e-6 and a <= 1 + 1e-3)}


def run_ompl_coal(arm, p: dict, obstacles, seed: int = 0) -> dict:
    """OMPL + Pinocchio/coal by hand (module doc)."""
    import pinocchio as pin
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    t0 = time.perf_counter()
    cm = CollisionModel(arm, obstacles)
    model, data, gm, gd = cm.model, cm.data, cm.geometry_model, cm.geometry_data
    n = arm.nq
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    space = ob.RealVectorStateSpace()
    for i in range(n):
        space.addDimension(float(arm.lower[i]), float(arm.upper[i]))
    ss = og.SimpleSetup(space)

    def valid(state) -> bool:
        return not pin.computeCollisions(model, data, gm, gd, np.array(state[0:n]), True)

    ss.setStateValidityChecker(valid)
    space.setup()
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(RESOLUTION / space.getMaximumExtent())
    start, goal = space.allocState(), space.allocState()
    start[0:n] = list(p["q_start"])
    goal[0:n] = list(p["q_goal"])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(si))
    ss.solve(TIME_LIMIT)
    ok = bool(ss.haveExactSolutionPath())
    W = None
    if ok:
        ss.simplifySolution()
        path = ss.getSolutionPath()
        W = np.array([path.getState(k)[0:n] for k in range(path.getStateCount())])
    seconds = time.perf_counter() - t0
    row = {"method": "OMPL + coal", "ok": ok, "time": seconds}
    if W is not None:
        row.update(_geometric_checks(arm, cm, W))
    del ss, si, space, start, goal
    return row


def run_pyroboplan(arm, p: dict, obstacles, seed: int = 0) -> dict:
    """pyroboplan's RRT-Connect + shortcutting by its own API (module doc)."""
    from pyroboplan.planning.path_shortcutting import shortcut_path
    from pyroboplan.planning.rrt import RRTPlanner, RRTPlannerOptions

    t0 = time.perf_counter()
    cm = CollisionModel(arm, obstacles)
    options = RRTPlannerOptions(max_step_size=0.05, max_connection_dist=0.5, rrt_connect=True, bidirectional_rrt=True,
                                max_planning_time=TIME_LIMIT, rng_seed=seed, fast_return=True,
                                goal_biasing_probability=0.15)
    planner = RRTPlanner(cm.model, cm.geometry_model, options=options)
    path = planner.plan(np.asarray(p["q_start"], dtype=float), np.asarray(p["q_goal"], dtype=float))
    ok = path is not None and len(path) > 0  # on its time limit it returns an empty path
    W = None
    if ok:
        W = np.array(shortcut_path(cm.model, cm.geometry_model, path, max_iters=100, max_step_size=0.05))
    seconds = time.perf_counter() - t0
    row = {"method": "pyroboplan", "ok": ok, "time": seconds}
    if W is not None:
        row.update(_geometric_checks(arm, cm, W))
    return row


def _geometric_checks(arm, cm: CollisionModel, W: np.ndarray) -> dict:
    """A geometric path's length, coal collisions at 0.01 rad along it, and its min σ ratio."""
    S = np.vstack([W[0]] + [W[k] + np.linspace(0, 1, max(2, int(np.ceil(np.linalg.norm(W[k + 1] - W[k]) /
                                                                        RESOLUTION)) + 1))[1:, None]
                            * (W[k + 1] - W[k]) for k in range(len(W) - 1)])
    return {"length": path_length(W), "collisions": int(sum(cm.in_collision(q, 0.0) for q in S)),
            "min_ratio": float(ValidityChecker(arm, collision=False).ratio(S).min())}


def pct(x: list[float], q: float) -> float:
    return float(np.percentile(np.array(x), q)) if x else math.nan


def summary(rows: list[dict], label: str) -> dict:
    t = [r["time"] for r in rows]
    ok = [r for r in rows if r["ok"]]
    refused = [r for r in rows if str(r.get("reason", "")).startswith(("start", "goal"))]
    invalid = [r for r in refused if min(r.get("contact", {"": 0.0}).values()) < 0.0]
    out = {"problems": len(rows), "solved": len(ok), "label": label, "refused": len(refused),
           "invalid": [f"{r['scene'].removesuffix('_panda')} #{r['index']} {k} {d * 1e3:.1f} mm"
                       for r in invalid for k, d in r["contact"].items() if d < 0.0],
           "p50": pct(t, 50), "p90": pct(t, 90), "p95": pct(t, 95), "p99": pct(t, 99), "max": max(t) if t else math.nan}
    cpu = [r["cpu_time"] for r in rows if "cpu_time" in r]
    if cpu:
        out.update(cpu_p50=pct(cpu, 50), cpu_p95=pct(cpu, 95), cpu_max=max(cpu))
    if ok:
        out["length"] = float(np.median([r["length"] for r in ok]))
        out["collisions"] = int(sum(r.get("collisions", 0) for r in ok))
        out["min_ratio"] = float(min(r.get("min_ratio", math.inf) for r in ok))
        if "duration" in ok[0]:
            out["duration"] = float(np.median([r["duration"] for r in ok]))
            out["within_limits"] = int(sum(r["within_limits"] for r in ok))
            for k in PARTS:
                out[k] = float(np.median([r.get(k, math.nan) for r in ok]))
    return out


def ms(x: float) -> str:
    return "–" if not math.isfinite(x) else (f"{x * 1e3:.0f}" if x >= 0.1 else f"{x * 1e3:.1f}")


def markdown(meta: dict, groups: dict, note: str) -> str:
    lines = ["### MotionBenchMaker Panda set", "",
             f"Measured {meta['measured']} on {meta['machine']}, commit {meta['commit']}.", "",
             note, "",
             "| scene | method | solved | time p50 / p90 / p99 / max [ms] | path length [rad] | duration [s] | "
             "min σ ratio | coal collisions | timed within limits |",
             "|---|---|---|---|---|---|---|---|---|"]
    for scene, methods in groups.items():
        for s in methods:
            timed = f"{s['within_limits']}/{s['solved']}" if "within_limits" in s else "–"
            duration = f"{s['duration']:.2f}" if "duration" in s else "–"
            solved = f"{s['solved']}/{s['problems']}" + (f" ({s['refused']} refused)" if s["refused"] else "")
            lines.append(f"| {scene} | {s['label']} | {solved} | {ms(s['p50'])} / {ms(s['p90'])} "
                         f"/ {ms(s['p99'])} / {ms(s['max'])} | {s.get('length', math.nan):.2f} | {duration} | "
                         f"{s.get('min_ratio', math.nan):.1e} | {s.get('collisions', '–')} | {timed} |")
    lines.append(f"| all | VAMP (its authors' numbers: {VAMP['machine']}) | {VAMP['solved']} | "
                 f"{VAMP['median_ms']} / – / p95 {VAMP['p95_ms']} / {VAMP['max_ms']} | – | – | – | – | – |")
    pm = groups["all"][0]
    # a problem is valid when both ends are out of contact by coal on the benchmark's own sphere model;
    # any other refusal is pnskit's to answer for
    total = pm["problems"] - len(pm["invalid"])
    refusals = (f", {pm['refused'] - len(pm['invalid'])} of the misses refused starts or goals"
                if pm["refused"] > len(pm["invalid"]) else "")
    invalid = (f" ({len(pm['invalid'])} not valid: an end in contact by coal, distance "
               + ", ".join(pm["invalid"]) + ")") if pm["invalid"] else ""
    lines += ["", f"Targets for plan_motion: every valid problem solved — {pm['solved']}/{total}{invalid} "
              f"({'met' if pm['solved'] == total else 'not met' + refusals}); median ≤ 20 ms — {ms(pm['p50'])} ms "
              f"({'met' if pm['p50'] <= 0.02 else 'not met, ' + format(pm['p50'] / 0.02, '.1f') + '×'}); "
              f"p95 ≤ 200 ms — {ms(pm['p95'])} ms ({'met' if pm['p95'] <= 0.2 else 'not met'}); "
              f"CPU time of the calls (the process's; less noisy on the shared machine) p50 / p95 / max "
              f"{ms(pm.get('cpu_p50', math.nan))} / {ms(pm.get('cpu_p95', math.nan))} / "
              f"{ms(pm.get('cpu_max', math.nan))} ms; "
              f"every trajectory collision-free by coal and timed within the limits — "
              f"{pm.get('collisions', 0)} collisions, {pm.get('within_limits', 0)}/{pm['solved']} within the limits. "
              "Median parts of plan_motion's solved problems [ms]: "
              + ", ".join(f"{name} {ms(pm.get(k, math.nan))}" for name, k in zip(PART_NAMES, PARTS, strict=True))
              + " (endpoints: their checks and escapes; detour: the faster via point, plan.detour; rest: input "
                "checks, the result's poses, σ ratios and feed-forward twists)."]
    return "\n".join(lines) + "\n"


def _pyroboplan_note(args, per_scene: int | None) -> str:
    """``""`` when pyroboplan runs, else why not (for the table's note)."""
    if args.no_baseline or args.no_pyroboplan:
        return "pyroboplan not run (--no-baseline / --no-pyroboplan)."
    if per_scene is None or per_scene > 10:
        return "pyroboplan not run on more than 10 problems a scene (its median is seconds)."
    try:
        import pyroboplan  # noqa: F401
    except ImportError:
        return "pyroboplan is not installed here (not run; make bench installs it)."
    return ""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="the first 3 problems of each scene (21)")
    ap.add_argument("--per-scene", type=int, default=None, help="the first N problems of each scene")
    ap.add_argument("--no-baseline", action="store_true", help="plan_motion only")
    ap.add_argument("--no-pyroboplan", action="store_true", help="skip pyroboplan even where installed")
    ap.add_argument("--name", default="bench_mbm", help="the results' file name (benchmarks/results/NAME.{json,md})")
    ap.add_argument("--cpu-parts", action="store_true",
                    help="every time (the parts in info too) in the process's CPU time: time.perf_counter is "
                         "time.process_time for the run (a shared machine's load inflates wall times)")
    args = ap.parse_args()
    if args.cpu_parts:
        time.perf_counter = time.process_time  # plan_motion's parts read time.perf_counter
    per_scene = 3 if args.quick else args.per_scene
    todo = problems(per_scene)
    arm = load_arm(DATA / "panda_spherized.urdf")
    # compile, import and load once before timing (OMPL, TOPP-RA, the kernels)
    warm = todo[0]
    run_plan_motion(arm, warm, load_scene(warm).obstacles)
    pyro = _pyroboplan_note(args, per_scene)
    with_pyro = pyro == ""
    rows = []
    for k, p in enumerate(todo):
        obstacles = load_scene(p).obstacles
        r = run_plan_motion(arm, p, obstacles)
        r.update(scene=p["scene"], index=p["index"])
        rows.append(r)
        line = f"[{k + 1}/{len(todo)}] {p['scene']} {p['index']}: plan_motion {r['ok']} {r['time']:.3f} s"
        if not args.no_baseline:
            b = run_ompl_coal(arm, p, obstacles, seed=0)
            b.update(scene=p["scene"], index=p["index"])
            rows.append(b)
            line += f", OMPL + coal {b['ok']} {b['time']:.3f} s"
        if with_pyro:
            r3 = run_pyroboplan(arm, p, obstacles, seed=0)
            r3.update(scene=p["scene"], index=p["index"])
            rows.append(r3)
            line += f", pyroboplan {r3['ok']} {r3['time']:.3f} s"
        print(line, flush=True)
    methods = (["plan_motion"] + ([] if args.no_baseline else ["OMPL + coal"])
               + (["pyroboplan"] if with_pyro else []))
    scenes = sorted({r["scene"] for r in rows})
    groups = {s.replace("_panda", ""): [summary([r for r in rows if r["scene"] == s and r["method"] == m], m)
                                        for m in methods] for s in scenes}
    groups["all"] = [summary([r for r in rows if r["method"] == m], m) for m in methods]
    pyro = pyro or ("pyroboplan (its RRT-Connect, bidirectional, 0.05 rad edge step, then its shortcut_path, on "
                    "the same collision model): a geometric path, no σ criterion, no clearance, checked by coal at "
                    "0.01 rad.")
    subset = "all 700 problems" if per_scene is None else f"the first {per_scene} problems of each scene"
    load = run_metadata()["load_average"]
    clock = "CPU time of the process (--cpu-parts)" if args.cpu_parts else "wall time"
    note = (f"{subset}; one fresh call per problem, {clock} end to end (plan_motion: building the checker, "
            f"search, simplification, timing, verification); {TIME_LIMIT:g} s limit, seed 0. plan_motion: "
            "clearance 5 mm, σ floor 5·10⁻³, timed trajectory; its samples checked afterwards by coal at clearance "
            "0 and by finite differences. OMPL + coal: a geometric path, no σ criterion, no clearance, checked by "
            f"coal at 0.01 rad. \"refused\": plan_motion declined the start or goal (START_INVALID / "
            "GOAL_INVALID: in contact, or no monotone escape within escape_radius). min σ ratio: over every "
            "sample, with the escape neighbourhoods of starts and goals below the floor. "
            f"{pyro} 2 cores, load average {'/'.join(f'{x:.1f}' for x in load)} at the end.")
    meta = run_metadata(subset=subset, vamp=VAMP)
    all_pm = groups["all"][0]
    meta["targets"] = {"solved_all_valid": all_pm["solved"] == all_pm["problems"] - len(all_pm["invalid"]),
                       "median_le_20ms": all_pm["p50"] <= 0.02,
                       "p95_le_200ms": all_pm["p95"] <= 0.2}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{args.name}.json").write_text(json.dumps({"meta": meta, "summary": groups, "rows": rows}, indent=1))
    md = markdown(meta, groups, note)
    (RESULTS / f"{args.name}.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
