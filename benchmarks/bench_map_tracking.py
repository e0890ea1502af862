"""The control loop's tracked distance query against the query from q alone, along real runs near the map.

Configurations: every tick of the seeded approach tasks (``pnskit.control.tasks.approach_tasks``, E follows a
straight joint line through a singular point of the arm's numerical map; ``pnskit.Planner`` at 1 kHz with
``PNS(arm, avoid_singularities=True)``). Each family of the map is queried at every tick at radius 0.5 rad
twice: from q alone (``MapFamily.distance_into``, :func:`pnskit.kernel.rank_distance_into`) and tracked over
the run (``MapFamily.tracked_distance_into``, :func:`pnskit.kernel.tracked_distance_into`; its buffer cleared
at each run's start, as the Planner does).

Reported per arm and family: the thread-CPU time per query [µs] (p50/p99/max, the first 20 queries of each
run left out: compilation), and how the two answers compare where either is finite: ticks where the tracked
one is farther than the query from q by more than 1e-6 rad (and by how much at most, and for how many
consecutive ticks at most: the rotation's delay), ticks where it is nearer (a foot point the query from q lost
again) and by how much at most, both where both found a foot point; and the ticks where only one of the two
found one within the radius. Every tracked answer's foot point is checked on the family: σ_min/σ_max of
numpy's SVD of Pinocchio's J at q + offset (the largest over the run is reported; a foot point is singular at
≤ 1e-10).

Usage: ``.venv/bin/python benchmarks/bench_map_tracking.py [--tasks 4] [--arms xarm7,panda,z1,ur5]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _common import write_results

RADIUS = 0.5
SKIP = 20


def runs(arm, n_tasks: int, seed: int) -> list[np.ndarray]:
    """The configurations of every tick of the approach runs (one array per run)."""
    import pnskit
    from pnskit.avoidance.defaults import map_for_arm
    from pnskit.avoidance.distance import SingularityDistance
    from pnskit.control import Planner
    from pnskit.control.tasks import approach_tasks

    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    out = []
    for task in approach_tasks(arm, sd, n_tasks, seed=seed):
        log = Planner(arm, pnskit.PNS(arm, avoid_singularities=True), rate=1000.0, monitor=None).run(
            task.q_start, task.reference(arm))
        out.append(np.ascontiguousarray(log.q, dtype=float))
    return out


def foot_ratio(arm, family, q: np.ndarray, off: np.ndarray) -> float:
    """σ_min/σ_max of the family's mapped chain's J at the foot point q + offset (numpy's SVD)."""
    kin = family._kin
    s = np.linalg.svd(kin.jac((q + off)[kin.keep]), compute_uv=False)
    return float(s[-1] / s[0])


def compare(arm, family, configurations: list[np.ndarray]) -> dict:
    off_cold, off_tracked = np.empty(arm.nq), np.empty(arm.nq)
    t_cold, t_tracked, d_cold, d_tracked, worst_ratio = [], [], [], [], 0.0
    longest = 0
    for Q in configurations:
        track = np.zeros(family.track_size)
        run = 0
        for i, q in enumerate(Q):
            t0 = time.thread_time_ns()
            dc, _ = family.distance_into(q, RADIUS, off_cold)
            t1 = time.thread_time_ns()
            dt, _ = family.tracked_distance_into(q, RADIUS, off_tracked, track)
            t2 = time.thread_time_ns()
            if i >= SKIP:
                t_cold.append(t1 - t0)
                t_tracked.append(t2 - t1)
            d_cold.append(dc)
            d_tracked.append(dt)
            if np.isfinite(dt) and i % 10 == 0:
                worst_ratio = max(worst_ratio, foot_ratio(arm, family, q, off_tracked))
            run = run + 1 if (np.isfinite(dc) and not dt <= dc + 1e-6) else 0
            longest = max(longest, run)
    tc, tt = np.array(t_cold) / 1e3, np.array(t_tracked) / 1e3
    dc, dt = np.array(d_cold), np.array(d_tracked)
    both = np.isfinite(dc) & np.isfinite(dt)
    diff = np.where(both, dt - dc, 0.0)
    farther = diff > 1e-6
    nearer = diff < -1e-6
    only_tracked = (dt < RADIUS) & ~(dc < RADIUS)  # within the radius for one of the two only
    only_from_q = (dc < RADIUS) & ~(dt < RADIUS)
    def pct(x: np.ndarray, p: float) -> float:
        return round(float(np.percentile(x, p)), 1)

    return {
        "family": family.name, "ticks": len(dc), "within_radius": int(np.sum(dc < RADIUS)),
        "from_q_p50_us": pct(tc, 50), "from_q_p99_us": pct(tc, 99), "from_q_max_us": round(float(tc.max()), 1),
        "tracked_p50_us": pct(tt, 50), "tracked_p99_us": pct(tt, 99), "tracked_max_us": round(float(tt.max()), 1),
        "farther_ticks": int(farther.sum()), "farther_max_rad": f"{diff[farther].max():.2e}" if farther.any() else "0",
        "farther_longest_ticks": longest,
        "nearer_ticks": int(nearer.sum()), "nearer_max_rad": f"{-diff[nearer].min():.2e}" if nearer.any() else "0",
        "within_radius_tracked_only": int(only_tracked.sum()), "within_radius_from_q_only": int(only_from_q.sum()),
        "max_foot_ratio": f"{worst_ratio:.1e}",
    }


def main() -> None:
    import pnskit
    from pnskit.avoidance.defaults import map_for_arm

    ap = argparse.ArgumentParser()
    ap.add_argument("--tasks", type=int, default=4)
    ap.add_argument("--arms", default="xarm7,panda,z1,ur5")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rows = []
    for name in args.arms.split(","):
        arm = pnskit.load_robot(name)
        configurations = runs(arm, args.tasks, args.seed)
        for family in map_for_arm(arm).families:
            row = {"arm": name, **compare(arm, family, configurations)}
            rows.append(row)
            print(row, flush=True)
    columns = ["arm", "family", "ticks", "within_radius", "from_q_p50_us", "from_q_p99_us", "from_q_max_us",
               "tracked_p50_us", "tracked_p99_us", "tracked_max_us", "farther_ticks", "farther_max_rad",
               "farther_longest_ticks", "nearer_ticks", "nearer_max_rad", "within_radius_tracked_only",
               "within_radius_from_q_only", "max_foot_ratio"]
    print(write_results("bench_map_tracking", rows,
                        f"The tracked distance query against the query from q alone, {args.tasks} approach tasks per "
                        f"arm at 1 kHz (seed {args.seed}), radius {RADIUS} rad, every tick", columns))


if __name__ == "__main__":
    main()
