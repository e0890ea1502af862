"""Seeded tasks near the singular map, written to ``tests/data/tasks_<arm>.json`` (for the tests
and the benchmarks): approach tasks through the map and feasible paths (conditioned straight joint
paths on which the pseudo-inverse is driven below σ_min/σ_max = 1e-3); :mod:`pnskit.control.tasks`.

Feasible paths are rare (about 1 in 100–300 candidates): minutes per arm. The files are data, not
answers: the tests re-check every task's qualifying property with their own oracle before using it.

Usage: .venv/bin/python benchmarks/make_tasks.py [--arm rtr6|panda|xarm7|ur5] [--feasible 30] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import pnskit
from pnskit.avoidance.defaults import map_for_arm
from pnskit.avoidance.distance import SingularityDistance
from pnskit.control.tasks import approach_tasks, feasible_paths

OUT = Path(__file__).resolve().parents[1] / "tests" / "data"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", default="rtr6")
    ap.add_argument("--feasible", type=int, default=30)
    ap.add_argument("--approach", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-tries", type=int, default=60000, help="feasible-path candidates to screen at most")
    args = ap.parse_args()
    arm = pnskit.load_arm() if args.arm == "rtr6" else pnskit.load_robot(args.arm)
    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    t0 = time.time()
    approach = approach_tasks(arm, sd, args.approach, seed=args.seed)

    def show(tries: int, found: int) -> None:
        if tries % 200 == 0:
            print(f"  {args.arm}: {tries} candidates, {found} feasible paths ({time.time() - t0:.0f} s)", flush=True)

    feasible = feasible_paths(arm, sd, args.feasible, seed=args.seed, max_tries=args.max_tries, progress=show)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"tasks_{args.arm}.json"
    path.write_text(json.dumps({"arm": args.arm, "seed": args.seed,
                                "approach": [t.to_dict() for t in approach],
                                "feasible": [t.to_dict() for t in feasible]}, indent=1))
    print(f"{path}: {len(approach)} approach tasks, {len(feasible)} feasible paths in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
