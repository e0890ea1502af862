"""plan_motion from singular starts, and the timing quality of motions across the map.

1. **Singular starts**: the bundled arm's home pose q = (0, 0.3, 0, …, 0) (five families of
   Table 1 meet there) to seeded goals, and seeded members of each Table 1 family to the same
   goals: planned or not, the escape's length [rad], σ_min/σ_max at its end, planning time.
2. **Timing quality**: ``plan_motion`` on seeded start–goal pairs whose straight joint line
   crosses the map (``crossing_pairs``): the duration against the rest-to-rest bound
   ``max_i T_i``, ``T_i`` the bang-bang (trapezoid) time of joint i alone over |Δq_i| under its
   speed and acceleration limits (no motion between the two can be faster). Target: ≥ 95 % of
   the motions within 1.5 × the bound. Beside it, in units of the bound: the path the search and
   the shortening left, its time estimated (``info["detour"]["before"]``), whether
   :mod:`pnskit.plan.detour` replaced it; the timed path's length against the straight line's,
   and its own lower bound (each joint's bang-bang time over its total variation on the path:
   no timing of that path is faster); the timing method, and the timing and detour times.

Wall-clock times on a shared machine are noisy. Writes ``results/bench_singular_starts.{json,md}``.
Usage: ``python bench_singular_starts.py [--pairs N] [--goals N] [--seed S] [--skip-starts]``
(the pairs: ``crossing_pairs(arm, N, seed=S)``, S = 101 as in ``bench_planning.py``).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from _common import write_results


def rest_to_rest_bound(dq: np.ndarray, v: np.ndarray, a: np.ndarray) -> float:
    """max_i of joint i's fastest rest-to-rest time over |Δq_i| (trapezoid or triangle) [s]."""
    d = np.abs(dq)
    T = np.where(d < v * v / a, 2.0 * np.sqrt(d / a), d / v + v / a)
    return float(T.max())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--goals", type=int, default=5)
    ap.add_argument("--seed", type=int, default=101, help="of the crossing pairs (bench_planning.py's)")
    ap.add_argument("--skip-starts", action="store_true", help="only the timing quality")
    args = ap.parse_args()
    import pnskit
    from pnskit.plan import MotionOptions, PlanStatus, plan_motion
    from pnskit.plan.tasks import crossing_pairs
    from pnskit.singularity import PUBLISHED

    arm = pnskit.load_arm()
    rows = []
    goals = [qb for _, qb in crossing_pairs(arm, args.goals, seed=17)]
    home = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    starts = [("home", home)]
    index = [arm.joint_names.index(j) for j in PUBLISHED[0].joint_names]
    for m in PUBLISHED:
        Q = np.zeros((40, arm.nq))
        Q[:, index] = m.sample(40, rng=11)
        Q[:, arm.joint_index("TL")] = 0.3
        inside = [q for q in Q if ((q >= arm.lower) & (q <= arm.upper)).all()]
        if inside:
            starts.append((m.name, inside[0]))
    plan_motion(arm, goals[0], goals[1], options=MotionOptions(time_limit=5.0))  # warm-up
    for name, qs in ([] if args.skip_starts else starts):
        done, times, lengths = 0, [], []
        statuses: dict[str, int] = {}
        for k, qg in enumerate(goals):
            t0 = time.perf_counter()
            traj = plan_motion(arm, qs, qg, options=MotionOptions(seed=k, time_limit=5.0))
            times.append(time.perf_counter() - t0)
            statuses[traj.status.name] = statuses.get(traj.status.name, 0) + 1
            if traj.status is PlanStatus.PLANNED:
                done += 1
                lengths.append(traj.info.get("start_escape", {}).get("length", 0.0))
        rows.append({"start": name, "planned": f"{done}/{len(goals)}",
                     "statuses": ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())),
                     "escape [rad] max": f"{max(lengths):.3f}" if lengths else "—",
                     "time [s] p50 / max": f"{np.median(times):.2f} / {max(times):.2f}"})
        print(rows[-1], flush=True)
    quality = []
    for k, (qa, qb) in enumerate(crossing_pairs(arm, args.pairs, seed=args.seed)):
        traj = plan_motion(arm, qa, qb, options=MotionOptions(seed=k))
        if traj.status is not PlanStatus.PLANNED:
            quality.append({"pair": k, "status": traj.status.name})
            continue
        bound = rest_to_rest_bound(qb - qa, arm.velocity_limit, arm.acceleration_limit)
        # the timed path's own lower bound: each joint's bang-bang time over its total variation on it
        path_bound = rest_to_rest_bound(np.abs(np.diff(traj.q, axis=0)).sum(axis=0), arm.velocity_limit,
                                        arm.acceleration_limit)
        length = float(np.linalg.norm(np.diff(traj.q, axis=0), axis=1).sum() / np.linalg.norm(qb - qa))
        detour = traj.info.get("detour", {})
        quality.append({"pair": k, "status": traj.status.name, "duration [s]": f"{traj.duration:.3f}",
                        "bound [s]": f"{bound:.3f}", "ratio": f"{traj.duration / bound:.2f}",
                        "searched path (est.)": f"{detour.get('before', math.nan) / bound:.2f}",
                        "detour": "yes" if detour.get("replaced") else "no",
                        "length / line": f"{length:.2f}", "path bound": f"{path_bound / bound:.2f}",
                        "timing": traj.info.get("timing_method", ""),
                        "refinements": str(traj.info.get("spline_refinements", "")),
                        "timing [ms]": f"{1e3 * traj.info.get('timing_time', math.nan):.0f}",
                        "detour [ms]": f"{1e3 * traj.info.get('detour_time', math.nan):.0f}"})
        print(quality[-1], flush=True)
    ratios = [float(r["ratio"]) for r in quality if "ratio" in r]
    within = sum(r <= 1.5 for r in ratios)
    summary = (f"{within}/{len(ratios)} planned motions within 1.5 × the rest-to-rest bound "
               f"(median {np.median(ratios):.2f}×, worst {max(ratios):.2f}×)" if ratios else "none planned")
    print(summary)
    if rows:
        print(write_results("bench_singular_starts", rows, "plan_motion from singular starts to seeded goals",
                            ["start", "planned", "statuses", "escape [rad] max", "time [s] p50 / max"]))
    quality.append({"pair": "all", "status": summary})
    print(write_results("bench_timing_quality", quality, f"plan_motion's durations against the rest-to-rest bound: "
                        f"{summary}", ["pair", "status", "duration [s]", "bound [s]", "ratio", "searched path (est.)",
                                       "detour", "length / line", "path bound", "timing", "refinements",
                                       "timing [ms]", "detour [ms]"], extra={"summary": summary}))


if __name__ == "__main__":
    main()
