"""plan_path through MotionBenchMaker's Panda scenes, against the same lines with no obstacle.

Issue 22's check that a Cartesian path through a cluttered scene plans as in an empty one. For the
first problems of each scene of the vendored set (``benchmarks/data/mbm``, the Panda with VAMP's 59
spheres): from the problem's goal (a grasp among the scene's shelves and boxes) a seeded straight
joint segment of :data:`LENGTH` rad, kept only if all of its :data:`SAMPLES` samples are inside the
limits, at least 5 mm from every obstacle and σ_min/σ_max ≥ 2 × the floor. E's poses along it
(Pinocchio's FK) are the path given to ``plan_path``: a conditioned, collision-free joint path for it
exists by construction, so every line is feasible. Each line is planned twice, one fresh call each:
in the scene (its obstacles) and with no obstacle.

Checked on the result, outside the timing: E's position and orientation by Pinocchio's FK against the
trajectory's target at every sample, and E's last pose against the path's last pose; σ_min/σ_max by
numpy's SVD; every sample collision-free by coal (the collision model's query at clearance 0).

Usage::

    python bench_mbm_path.py                 # 3 problems per scene (21 lines)
    python bench_mbm_path.py --per-scene 1
"""

from __future__ import annotations

import argparse
import gzip
import json
import statistics
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from _common import RESULTS, run_metadata
from pnskit import load_arm
from pnskit.collision import CollisionModel
from pnskit.plan import PathOptions, ValidityChecker, load_scene, plan_path

DATA = Path(__file__).resolve().parent / "data" / "mbm"
LENGTH = 0.4  # rad, the joint segment's length
SAMPLES = 60
ATTEMPTS = 40  # seeded directions tried per problem
POSITION_TOL = 1e-3  # m
ANGLE_TOL = 1e-2  # rad


def problems(per_scene: int) -> list[dict]:
    out, seen = [], {}
    for p in json.load(gzip.open(DATA / "mbm_panda.json.gz", "rt"))["problems"]:
        seen[p["scene"]] = seen.get(p["scene"], 0) + 1
        if seen[p["scene"]] <= per_scene:
            out.append(p)
    return out


def feasible_segment(arm, checker: ValidityChecker, q0: np.ndarray, rng: np.random.Generator) -> np.ndarray | None:
    """A seeded straight joint segment from ``q0`` whose samples are all valid (module doc), or ``None``."""
    s = np.linspace(0.0, 1.0, SAMPLES)
    for _ in range(ATTEMPTS):
        d = rng.normal(size=arm.nq)
        Q = q0[None, :] + s[:, None] * (LENGTH / np.linalg.norm(d) * d)[None, :]
        if all(r is None for r in checker.reasons(Q, floor=2.0)):
            return Q
    return None


def check(arm, cm: CollisionModel, traj, last: pin.SE3) -> dict:
    """The independent checks of one plan_path result (module doc)."""
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId(arm.end_frame)
    pos = rot = 0.0
    J = np.empty((len(traj.q), 6, arm.nq))
    for i, q in enumerate(traj.q):
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[fid]
        pos = max(pos, float(np.linalg.norm(M.translation - traj.target_position[i])))
        rot = max(rot, float(np.linalg.norm(pin.log3(traj.target_rotation[i].T @ M.rotation))))
        J[i] = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    end = pin.log6(last.actInv(data.oMf[fid])).vector  # FK of the last sample: still in data
    s = np.linalg.svd(J, compute_uv=False)
    hits = sum(cm.in_collision(np.ascontiguousarray(q), 0.0) for q in traj.q)
    return {"position_error": pos, "angle_error": rot, "end_error": float(np.linalg.norm(end[:3])),
            "min_ratio": float((s[:, -1] / s[:, 0]).min()), "collisions": int(hits), "duration": float(traj.duration)}


def run(arm, Q: np.ndarray, obstacles, seed: int) -> dict:
    poses = [arm.placement(q) for q in Q]
    w0, c0 = time.perf_counter(), time.process_time()
    traj = plan_path(arm, Q[0], poses, obstacles, PathOptions(seed=seed))
    row = {"time": time.perf_counter() - w0, "cpu": time.process_time() - c0, "fraction": float(traj.fraction),
           "status": traj.status.name.lower()}
    row.update(check(arm, CollisionModel(arm, obstacles), traj, poses[-1]))
    row["ok"] = bool(row["fraction"] == 1.0 and row["position_error"] <= POSITION_TOL
                     and row["angle_error"] <= ANGLE_TOL and row["end_error"] <= POSITION_TOL
                     and row["collisions"] == 0 and row["min_ratio"] >= 5e-3)
    return row


def summary(rows: list[dict]) -> dict:
    out = {"lines": len(rows)}
    for where in ("scene", "empty"):
        rs = [r[where] for r in rows]
        times = sorted(r["time"] for r in rs)
        out[where] = {"ok": sum(r["ok"] for r in rs), "time_p50": statistics.median(times), "time_max": times[-1],
                      "position_error": max(r["position_error"] for r in rs),
                      "angle_error": max(r["angle_error"] for r in rs),
                      "min_ratio": min(r["min_ratio"] for r in rs), "collisions": sum(r["collisions"] for r in rs),
                      "duration_p50": statistics.median(r["duration"] for r in rs),
                      "statuses": sorted({r["status"] for r in rs})}
    return out


def markdown(groups: dict, note: str) -> str:
    lines = ["| scene | lines | where | planned and checked | time p50 / max [s] | E position / angle error max "
             "[mm / mrad] | min σ ratio | coal collisions | duration p50 [s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for scene, g in groups.items():
        for where in ("scene", "empty"):
            s = g[where]
            lines.append(f"| {scene} | {g['lines']} | {'in the scene' if where == 'scene' else 'no obstacle'} | "
                         f"{s['ok']}/{g['lines']} | {s['time_p50']:.2f} / {s['time_max']:.2f} | "
                         f"{s['position_error'] * 1e3:.3f} / {s['angle_error'] * 1e3:.2f} | {s['min_ratio']:.1e} | "
                         f"{s['collisions']} | {s['duration_p50']:.2f} |")
    return "\n".join(lines) + "\n\n" + note + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-scene", type=int, default=3, help="the first N problems of each scene (default 3)")
    args = ap.parse_args()
    arm = load_arm(str(DATA / "panda_spherized.urdf"))
    rng = np.random.default_rng(0)
    rows: list[dict] = []
    skipped = 0
    todo = problems(args.per_scene)
    for k, p in enumerate(todo):
        obstacles = load_scene(p).obstacles
        Q = feasible_segment(arm, ValidityChecker.from_options(arm, obstacles), np.asarray(p["q_goal"], float), rng)
        if Q is None:
            skipped += 1
            print(f"[{k + 1}/{len(todo)}] {p['scene']} {p['index']}: no valid segment in {ATTEMPTS} directions")
            continue
        if not rows:
            run(arm, Q, obstacles, 0)  # compile, import and load once before timing
        scene = p["scene"].removesuffix("_panda")
        row = {"scene_name": scene, "index": p["index"], "scene": run(arm, Q, obstacles, k),
               "empty": run(arm, Q, (), k)}
        rows.append(row)
        print(f"[{k + 1}/{len(todo)}] {scene} {p['index']}: scene {row['scene']['status']} "
              f"{row['scene']['time']:.2f} s, empty {row['empty']['status']} {row['empty']['time']:.2f} s", flush=True)
    groups = {s: summary([r for r in rows if r["scene_name"] == s]) for s in sorted({r["scene_name"] for r in rows})}
    groups["all"] = summary(rows)
    meta = run_metadata(subset=f"first {args.per_scene} per scene")
    load = meta["load_average"]
    note = (f"From the goal of the first {args.per_scene} problems of each scene, a seeded straight joint segment of "
            f"{LENGTH:g} rad whose {SAMPLES} samples are all inside the limits, ≥ 5 mm from every obstacle and at "
            f"σ_min/σ_max ≥ 1·10⁻² ({skipped} problems without one in {ATTEMPTS} directions); E's poses along it are "
            "the path (feasible by construction). plan_path's defaults (PathOptions(seed=problem number)), one fresh "
            "call each, wall time. Planned and checked: fraction 1, E by Pinocchio's FK within "
            f"{POSITION_TOL * 1e3:g} mm and {ANGLE_TOL * 1e3:g} mrad of the trajectory's target at every sample and "
            "of the path's last pose at the end, σ_min/σ_max ≥ 5·10⁻³ (numpy SVD), no sample in collision by coal. "
            f"2 cores shared, load average {'/'.join(f'{x:.1f}' for x in load)} at the end.")
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "bench_mbm_path.json").write_text(json.dumps({"meta": meta, "summary": groups, "rows": rows},
                                                            indent=1))
    md = markdown(groups, note)
    md = (f"### plan_path through MotionBenchMaker's Panda scenes\n\nMeasured {meta['measured']} on "
          f"{meta['machine']}, commit {meta['commit']}.\n\n" + md)
    (RESULTS / "bench_mbm_path.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
