"""``map_arm`` on UR5, UR10, Panda, xArm7 and Z1 with the default search, checked independently.

For each arm: mapping time, families (pinned values, condition, members), held-out coverage,
and the map's classification of (a) an independent singular set — random starts driven to
σ_min = 0 by ``scipy.optimize.least_squares`` on r(q) = J(q)ᵀu(q) (u the left singular vector
of σ_min, ‖r‖ = σ_min), never the mapper's own search — and (b) uniform random configurations.

Writes benchmarks/results/map_arms.json and .md.
Usage: .venv/bin/python benchmarks/map_arms.py [--independent 200] [--uniform 2000] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from _common import run_metadata

RESULTS = Path(__file__).resolve().parent / "results"
ROBOTS = ("ur5", "ur10", "panda", "xarm7", "z1")


def independent_singular_set(arm, n: int, seed: int) -> np.ndarray:
    """n configurations with σ_min/σ_max ≤ 1e-11, from uniform random starts (see module docstring)."""
    fid = arm.frame_id(arm.end_frame)
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        last = {"u": None}

        def r(q, last=last):
            J = arm.frame_jacobian(q, fid)
            U, S, _ = np.linalg.svd(J)
            u = U[:, -1] if last["u"] is None or U[:, -1] @ last["u"] >= 0 else -U[:, -1]
            last["u"] = u
            return J.T @ u / S[0]

        x = least_squares(r, rng.uniform(-np.pi, np.pi, arm.nq), method="lm", xtol=1e-15, ftol=1e-15,
                          gtol=1e-15, max_nfev=400).x
        s = np.linalg.svd(arm.frame_jacobian(x, fid), compute_uv=False)
        if s[-1] / s[0] <= 1e-11:
            out.append(x)
    return np.array(out)


def main() -> None:
    import pnskit
    from pnskit.singularity import map_arm

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--independent", type=int, default=200)
    ap.add_argument("--uniform", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rows = {}
    for name in ROBOTS:
        arm = pnskit.load_robot(name)
        t0 = time.perf_counter()
        m = map_arm(arm, seed=args.seed, progress=False)
        elapsed = time.perf_counter() - t0
        S = independent_singular_set(arm, args.independent, seed=777 + args.seed)
        U = np.random.default_rng(4242 + args.seed).uniform(-np.pi, np.pi, size=(args.uniform, arm.nq))
        rows[name] = {
            "frame": m.frame, "time_s": elapsed, "starts": m.meta["starts"], "rounds": m.meta["rounds"],
            "held_out": m.meta["held_out"], "coverage": m.meta["coverage"],
            "families": [{"name": f.name, "pinned": f.pins_text(), "condition": f.condition, "members": f.count}
                         for f in m.families],
            "independent": float(m.on_map(S).mean()), "independent_n": len(S),
            "uniform": float(m.on_map(U).mean()), "uniform_n": len(U), "notes": m.meta["notes"],
        }
        print(name, f"{elapsed:.1f} s", len(m.families), "families", flush=True)
    meta = run_metadata(date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), cpus=os.cpu_count(),
                        python=platform.python_version(), seed=args.seed)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "map_arms.json").write_text(json.dumps({"meta": meta, "robots": rows}, indent=1, ensure_ascii=False))
    lines = [f"# map_arm on five arms\n\nMeasured {meta['date']}, {meta['cpus']} CPUs, Python {meta['python']}, "
             f"seed {args.seed}, default search.\n",
             "| arm | frame | families (members) | held-out coverage | independent singular set "
             "| uniform random | time [s] |",
             "|---|---|---|---|---|---|---|"]
    for name, r in rows.items():
        fams = "; ".join(f"{f['name']} {f['pinned']} ({f['members']})" for f in r["families"])
        lines.append(f"| {name} | {r['frame']} | {fams} | {r['coverage']:.1%} of {r['held_out']} | "
                     f"{r['independent']:.1%} of {r['independent_n']} | {r['uniform']:.2%} of {r['uniform_n']} | "
                     f"{r['time_s']:.1f} ({r['starts']} starts, {r['rounds']} round(s)) |")
    (RESULTS / "map_arms.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
