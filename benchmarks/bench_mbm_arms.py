"""MotionBenchMaker's UR5 and Fetch sets: plan_motion from the benchmark's (singular) standard starts.

The vendored problems (``benchmarks/data/mbm/mbm_{ur5,fetch}.json.gz``, converted from
KavrakiLab/vamp's archives by ``tools/mbm_convert.py``; 7 scenes × 100 each) with VAMP's sphere
models (``{ur5,fetch}_spherized.urdf`` + SRDF). Each arm is loaded with ``pnskit.load_arm(urdf)``,
every joint outside the problem's ``joint_names`` locked (none is left in the spherized files: UR5
plans its 6 arm joints, Fetch ``torso_lift_joint`` + 7 arm joints, 8 DOF with a prismatic torso).
Per problem, one fresh call, wall time end to end, as ``bench_mbm.py`` times the Panda:
:class:`~pnskit.plan.ValidityChecker` built inside the timed call (clearance 5 mm, σ_min/σ_max ≥
5·10⁻³), then ``plan_motion`` (defaults, RRTConnect, 10 s, seed 0). Counted:

* the :class:`~pnskit.plan.PlanStatus` of every call;
* starts and goals below the σ floor ("singular") or inside the 5 mm clearance margin but not in
  contact ("margin"), and how many of them the planned trajectories left (reached) along an escape;
* on the solved ones, ``bench_mbm.verify``: every control sample by coal at clearance 0, inside the
  limits, speed and acceleration by finite differences; and the smallest σ ratio over the samples
  outside the escape segments (which start or end below the floor by construction);
* beside it (``--no-baseline`` skips it), ``bench_mbm.run_ompl_coal`` on the same problem: OMPL's
  RRTConnect with a Python validity callback on Pinocchio/coal over the same spheres, 0.01 rad
  edge checks, ``simplifySolution``, 10 s, no σ criterion, no clearance, no timing.

Two things of the data are handled, and stated in the table:

* Fetch's spherized URDF bounds its three roll joints by ±3.14159 while the problems use ±π: a
  start or goal outside a limit by ≤ :data:`LIMIT_SLACK` is moved onto it (counted).
* UR5's sphere model keeps ``base_link_0`` and ``upper_arm_link_4`` 2.49 mm apart in every
  configuration (both centred on the shoulder axes; the SRDF does not disable the pair): with a
  5 mm clearance every configuration would be "inside the margin" with no escape possible, so the
  benchmark allows that one body pair (``--keep-ur5-pair`` keeps it: then 0 problems plan).

Usage::

    python bench_mbm_arms.py                  # the first 3 problems of each scene, both arms (42)
    python bench_mbm_arms.py --per-scene 10
    python bench_mbm_arms.py --arms ur5
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import time
from collections import Counter
from pathlib import Path

import numpy as np

from _common import RESULTS, run_metadata
from bench_mbm import ms, pct, run_ompl_coal, verify
from pnskit import load_arm
from pnskit.collision import CollisionModel
from pnskit.plan import DEFAULT_ESCAPE_RADIUS, MotionOptions, PlanStatus, ValidityChecker, load_scene, plan_motion
from pnskit.plan.escape import escapes

DATA = Path(__file__).resolve().parent / "data" / "mbm"
ARMS = ("ur5", "fetch")
TIME_LIMIT = 10.0
CLEARANCE = 0.005
#: [rad] a start or goal this far outside a limit (Fetch: ±3.14159 against ±π) is put on it.
LIMIT_SLACK = 1e-5
#: Body pairs of the sphere models at a fixed distance below the clearance (module doc).
CONSTANT_PAIRS = {"ur5": [("base_link_0", "upper_arm_link_4")], "fetch": []}


def problems(robot: str, per_scene: int | None) -> list[dict]:
    out, seen = [], Counter()
    for p in json.load(gzip.open(DATA / f"mbm_{robot}.json.gz", "rt"))["problems"]:
        seen[p["scene"]] += 1
        if per_scene is None or seen[p["scene"]] <= per_scene:
            out.append(p)
    return out


def arm_for(robot: str, joint_names: list[str]):
    """The spherized arm with every joint outside ``joint_names`` locked, its joints in their order."""
    urdf = DATA / f"{robot}_spherized.urdf"
    arm = load_arm(urdf)
    locked = [j for j in arm.joint_names if j not in joint_names]
    if locked:
        arm = load_arm(urdf, locked_joints=locked)
    if list(arm.joint_names) != list(joint_names):
        raise SystemExit(f"{robot}: model joints {arm.joint_names} are not the problems' {joint_names}")
    return arm, locked


def onto_limits(arm, q: list[float]) -> tuple[np.ndarray, float]:
    """``q`` moved onto the limits it overshoots by ≤ LIMIT_SLACK, and the largest move [rad | m]."""
    q = np.asarray(q, dtype=float)
    c = np.clip(q, arm.lower, arm.upper)
    moved = float(np.abs(c - q).max())
    return (c, moved) if moved <= LIMIT_SLACK else (q, 0.0)


def endpoint_kind(checker: ValidityChecker, q: np.ndarray) -> str:
    """``"singular"`` (below the σ floor), ``"contact"``, ``"margin"`` (closer than the clearance) or ``"free"``."""
    if checker.ratio(q)[0] < checker.ratio_min:
        return "singular"
    cm = checker.collision
    assert cm is not None
    if cm.in_collision(q, 0.0):
        return "contact"
    return "margin" if cm.in_collision(q, checker.clearance) else "free"


def on_segment(Q: np.ndarray, a: np.ndarray, b: np.ndarray, tol: float = 1e-7) -> np.ndarray:
    """(N,) bool: each row of ``Q`` lies on the segment [a, b] (within ``tol``)."""
    d = b - a
    L2 = float(d @ d)
    lam = np.clip((Q - a) @ d / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(Q))
    return np.linalg.norm(Q - (a + lam[:, None] * d), axis=1) <= tol


def outside_escapes(traj, qs: np.ndarray, qg: np.ndarray) -> np.ndarray:
    """(N,) bool: the samples not on the leading start escape or the trailing goal escape (their chords,
    ``info[...]["vertices"]``, from the endpoint on: one for a straight escape, more for a bent one)."""
    keep = np.ones(len(traj.q), dtype=bool)
    for which, rows in (("start", traj.q), ("goal", traj.q[::-1])):
        esc = traj.info.get(f"{which}_escape")
        if esc is None:
            continue
        V = np.asarray(esc["vertices"])
        k = 0  # the leading run of samples on the chords, chord after chord
        for a, b in zip(V[:-1], V[1:], strict=True):
            on = on_segment(rows[k:], a, b)
            k += int(np.argmin(on)) if not on.all() else len(on)
        if which == "start":
            keep[:k] = False
        else:
            keep[len(keep) - k:] = False
    return keep


def ur5_signs(arm, q: np.ndarray) -> tuple[int, int, int]:
    """Signs of UR5's three singular factors at ``q``: det J = c · sin q₃ · sin q₅ · s(q) (elbow, wrist,
    shoulder; s from det J itself). A joint path between ends that differ in any sign meets det J = 0."""
    d = float(np.linalg.det(arm.jacobian(q)))
    s3, s5 = math.sin(q[2]), math.sin(q[4])
    return int(np.sign(s3)), int(np.sign(s5)), int(np.sign(d * s3 * s5))


def ur5_regions(arm, checker: ValidityChecker, qs: np.ndarray, qg: np.ndarray, traj) -> dict:
    """Outside the timing (:func:`ur5_signs`):

    * ``separated``: proven — the goal's sign differs from the start's in a factor that is not zero at the
      start (sin q₃ or sin q₅ at a singular start; any of the three at a regular one), so every joint path
      between them meets det J = 0;
    * ``goal_region_reachable``: some straight escape of the start (the start if valid) lies in the region of
      the goal (or of one of its escapes), and ``taken_in_goal_region``: the one plan_motion took does.
    """
    ends = []
    for q in (qs, qg):
        ends.append([q] if not checker.describe(q) else [e.end for e in escapes(checker, q, DEFAULT_ESCAPE_RADIUS)])
    goal_signs = {ur5_signs(arm, q) for q in ends[1]}
    g = ur5_signs(arm, qg)
    if checker.ratio(qs)[0] < checker.ratio_min:
        fixed = [(k, int(np.sign(math.sin(qs[i])))) for k, i in ((0, 2), (1, 4)) if abs(math.sin(qs[i])) > 1e-9]
        separated = any(sign != g[k] for k, sign in fixed)
    else:
        separated = ur5_signs(arm, qs) != g
    esc = traj.info.get("start_escape")
    taken = ur5_signs(arm, np.asarray(esc["q"]) if esc is not None else qs)
    reachable = any(ur5_signs(arm, q) in goal_signs for q in ends[0])
    return {"separated": bool(separated), "goal_region_reachable": reachable,
            "taken_in_goal_region": taken in goal_signs}


def run(arm, robot: str, p: dict, obstacles: list, seed: int = 0) -> dict:
    qs, moved_s = onto_limits(arm, p["q_start"])
    qg, moved_g = onto_limits(arm, p["q_goal"])
    t0 = time.perf_counter()
    cm = CollisionModel(arm, obstacles, allowed_pairs=CONSTANT_PAIRS[robot])
    checker = ValidityChecker(arm, collision=cm, clearance=CLEARANCE)
    traj = plan_motion(arm, qs, qg, options=MotionOptions(time_limit=TIME_LIMIT, seed=seed), validity=checker)
    seconds = time.perf_counter() - t0
    info = traj.info
    row = {"scene": p["scene"].rsplit("_", 1)[0], "index": p["index"], "ok": bool(traj.success),
           "status": PlanStatus(traj.status).name, "reason": traj.reason, "message": traj.message, "time": seconds,
           "start": endpoint_kind(checker, qs), "goal": endpoint_kind(checker, qg),
           "moved_onto_limits": max(moved_s, moved_g),
           "start_escape": info.get("start_escape", {}).get("length"),
           "goal_escape": info.get("goal_escape", {}).get("length")}
    for k in ("search_time", "simplify_time", "timing_time", "verify_time"):
        row[k] = float(info.get(k, 0.0))
    if robot == "ur5":
        row.update(ur5_regions(arm, checker, qs, qg, traj))
    if traj.success:
        row.update(verify(arm, checker, traj))
        keep = outside_escapes(traj, qs, qg)
        row["min_ratio_outside"] = float(checker.ratio(traj.q[keep]).min()) if keep.any() else math.nan
        row["samples_in_escapes"] = int((~keep).sum())
    return row


def summary(rows: list[dict]) -> dict:
    t = [r["time"] for r in rows]
    ok = [r for r in rows if r["ok"]]
    out: dict = {"problems": len(rows), "solved": len(ok), "p50": pct(t, 50), "p90": pct(t, 90),
                 "max": max(t) if t else math.nan, "status": dict(Counter(r["status"] for r in rows)),
                 "moved_onto_limits": sum(r["moved_onto_limits"] > 0 for r in rows)}
    base = [r["baseline"] for r in rows if "baseline" in r]
    if base:
        out["baseline_solved"] = sum(b["ok"] for b in base)
        out["baseline_p50"] = pct([b["time"] for b in base], 50)
    if rows and "goal_region_reachable" in rows[0]:
        out["separated"] = sum(r["separated"] for r in rows)
        out["wrong_escape"] = sum(r["goal_region_reachable"] and not r["taken_in_goal_region"] for r in rows)
    for kind in ("singular", "margin", "contact"):
        ends = [(r, w) for r in rows for w in ("start", "goal") if r[w] == kind]
        out[kind] = len(ends)
        out[f"{kind}_escaped"] = sum(r[f"{w}_escape"] is not None and r["ok"] for r, w in ends)
    if ok:
        out["collisions"] = int(sum(r["collisions"] for r in ok))
        out["within_limits"] = int(sum(r["within_limits"] for r in ok))
        out["min_ratio_outside"] = float(np.nanmin([r["min_ratio_outside"] for r in ok]))
        out["duration"] = float(np.median([r["duration"] for r in ok]))
    return out


STATUS_SHORT = {"PLANNED": "planned", "START_INVALID": "start invalid", "GOAL_INVALID": "goal invalid",
                "SEPARATED_BY_MAP": "separated", "NO_PATH_IN_TIME": "no path in time", "TIMING": "timing"}


def markdown(groups: dict, note: str) -> str:
    lines = ["### MotionBenchMaker UR5 and Fetch sets", "", note, "",
             "| arm | scene | solved | statuses | time p50 / p90 / max [ms] | singular starts+goals (escaped) | "
             "in the margin (escaped) | min σ ratio outside escapes | coal collisions | timed within limits | "
             "OMPL + coal solved | OMPL + coal p50 [ms] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (robot, scene), s in groups.items():
        statuses = ", ".join(f"{STATUS_SHORT.get(k, k)} {v}" for k, v in sorted(s["status"].items()))
        within = f"{s['within_limits']}/{s['solved']}" if s["solved"] else "–"
        ratio = f"{s['min_ratio_outside']:.1e}" if s["solved"] else "–"
        lines.append(f"| {robot} | {scene} | {s['solved']}/{s['problems']} | {statuses} | {ms(s['p50'])} / "
                     f"{ms(s['p90'])} / {ms(s['max'])} | {s['singular']} ({s['singular_escaped']}) | "
                     f"{s['margin']} ({s['margin_escaped']}) | {ratio} | {s.get('collisions', '–')} | {within} | "
                     + (f"{s['baseline_solved']}/{s['problems']} | {ms(s['baseline_p50'])} |" if "baseline_solved" in s
                        else "– | – |"))
    ur5 = [(scene, s) for (robot, scene), s in groups.items() if robot == "ur5" and "separated" in s]
    if ur5:
        lines += ["", "UR5's singular factors (det J = c · sin q₃ · sin q₅ · s(q): elbow, wrist, shoulder). Per "
                  "scene: problems proven separated by the map (the goal's sign differs from the start's in a "
                  "factor not zero at the start: every joint path meets det J = 0, whatever the status says) / "
                  "problems where a straight escape of the start lies in the goal's region but plan_motion took "
                  "another (det J of the same sign): "
                  + ", ".join(f"{scene} {s['separated']}/{s['wrong_escape']}" for scene, s in ur5) + "."]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-scene", type=int, default=3, help="the first N problems of each scene (default 3)")
    ap.add_argument("--arms", nargs="+", default=list(ARMS), choices=ARMS)
    ap.add_argument("--keep-ur5-pair", action="store_true", help="check UR5's constant-distance pair too")
    ap.add_argument("--no-baseline", action="store_true", help="plan_motion only (no OMPL + coal beside it)")
    args = ap.parse_args()
    if args.keep_ur5_pair:
        CONSTANT_PAIRS["ur5"] = []
    rows: list[dict] = []
    models: dict = {}
    for robot in args.arms:
        todo = problems(robot, args.per_scene)
        arm, locked = arm_for(robot, todo[0]["joint_names"])
        models[robot] = {"nq": arm.nq, "joints": list(arm.joint_names), "locked": locked, "end_frame": arm.end_frame,
                         "allowed_pairs": CONSTANT_PAIRS[robot]}
        run(arm, robot, todo[0], load_scene(todo[0]).obstacles)  # compile, import and load once before timing
        for k, p in enumerate(todo):
            obstacles = load_scene(p).obstacles  # read once, for both methods
            r = run(arm, robot, p, obstacles)
            r["arm"] = robot
            if not args.no_baseline:
                ends = {"q_start": onto_limits(arm, p["q_start"])[0].tolist(),
                        "q_goal": onto_limits(arm, p["q_goal"])[0].tolist()}
                b = run_ompl_coal(arm, dict(p, **ends), obstacles)
                r["baseline"] = {"ok": b["ok"], "time": b["time"], "collisions": b.get("collisions")}
            rows.append(r)
            print(f"[{robot} {k + 1}/{len(todo)}] {r['scene']} {r['index']}: {r['status']} {r['time']:.3f} s "
                  f"start {r['start']} goal {r['goal']}"
                  + (f"; OMPL + coal {r['baseline']['ok']} {r['baseline']['time']:.3f} s" if "baseline" in r else ""),
                  flush=True)
    groups: dict = {}
    for robot in args.arms:
        mine = [r for r in rows if r["arm"] == robot]
        for scene in sorted({r["scene"] for r in mine}):
            groups[(robot, scene)] = summary([r for r in mine if r["scene"] == scene])
        groups[(robot, "all")] = summary(mine)
    load = run_metadata()["load_average"]
    moved = {robot: groups[(robot, "all")]["moved_onto_limits"] for robot in args.arms}
    note = (f"the first {args.per_scene} problems of each scene; one fresh call per problem, wall time end to end "
            f"(building the checker, escapes, search, simplification, timing, verification); plan_motion's defaults, "
            f"{TIME_LIMIT:g} s limit, seed 0, clearance {CLEARANCE * 1e3:g} mm, σ floor 5·10⁻³. Models: "
            + "; ".join(f"{r} {m['nq']} joints, end frame {m['end_frame']}" for r, m in models.items())
            + ". Singular: σ_min/σ_max below the floor; margin: closer than the clearance, not in contact; "
            "(escaped): of those, the ones a planned trajectory leaves or reaches along an escape segment. "
            "min σ ratio outside escapes: over every control sample not on an escape segment. "
            + ("UR5: the body pair base_link_0–upper_arm_link_4 (2.49 mm apart in every configuration) not checked. "
               if "ur5" in args.arms and CONSTANT_PAIRS["ur5"] else "")
            + "Starts/goals moved onto a limit (≤ 1e-5 rad; Fetch's roll joints bounded by ±3.14159): "
            + ", ".join(f"{r} {n}" for r, n in moved.items())
            + (". OMPL + coal: bench_mbm's hand-assembled baseline (RRTConnect, a Pinocchio/coal callback over the "
               "same spheres, 0.01 rad edges, simplifySolution, 10 s; no σ criterion, no clearance, no timing)"
               if not args.no_baseline else "")
            + f". 2 cores shared, load average {'/'.join(f'{x:.1f}' for x in load)} at the end.")
    meta = run_metadata(subset=f"first {args.per_scene} per scene", models=models)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "bench_mbm_arms.json").write_text(json.dumps(
        {"meta": meta, "summary": {f"{a}/{s}": v for (a, s), v in groups.items()}, "rows": rows}, indent=1))
    md = markdown(groups, note)
    md = md.replace("\n\n", f"\n\nMeasured {meta['measured']} on {meta['machine']}, commit {meta['commit']}.\n\n", 1)
    (RESULTS / "bench_mbm_arms.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
