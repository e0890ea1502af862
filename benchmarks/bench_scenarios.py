"""Every scenario × method: the comparison table of the planner issue.

Columns: max |q̇_i|/limit, max |q̈_i|, RMS and max task error, min σ_min/σ_max,
min d (to the nearest manifold of the map), joint-limit violations (samples).
Run: .venv/bin/python benchmarks/bench_scenarios.py
Writes benchmarks/results/bench_scenarios.{json,md} and the logs to out/logs/.
"""

from __future__ import annotations

import sys
from pathlib import Path

from rich.progress import track

import pnskit
from _common import write_results
from pnskit.control import Planner
from pnskit.scenarios import SCENARIOS, make_scenario, make_solver

OUT = Path(__file__).resolve().parents[1] / "out" / "logs"


def main(scenarios=None, methods=None) -> str:
    arm = pnskit.load_arm()
    rows = []
    jobs = [(s, m) for s in (scenarios or SCENARIOS) for m in (methods or make_scenario(s, arm).methods)]
    for scenario, method in track(jobs, description="scenarios × methods"):
        sc = make_scenario(scenario, arm)
        log = Planner(arm, make_solver(method, arm, sc.q0)).run(sc.q0, sc.reference)
        log.save(OUT / f"{scenario}__{method.replace('+', '_')}.npz")
        m = log.summary(arm)
        rows.append({
            "scenario": scenario, "method": method,
            "max |q̇|/limit": f"{m['max_qdot_over_limit']:.3f}",
            "max |q̈| [rad/s²]": f"{m['max_qddot_rad_s2']:.3g}",
            "RMS task err": f"{m['rms_task_error']:.1e}",
            "max task err": f"{m['max_task_error']:.1e}",
            "max tracking err [m]": f"{m['max_tracking_error_m']:.1e}",
            "min σmin/σmax": f"{m['min_sigma_ratio']:.1e}",
            "min d [rad]": f"{m['min_distance_rad']:.3g}",
            "nearest": str(log.nearest_manifold[int(log.distance.argmin())]),
            "limit violations": m["limit_violations"],
        })
    cols = list(rows[0])
    md = write_results("bench_scenarios", rows, "Scenarios × methods (1 kHz, explicit Euler)", cols)
    print(md)
    return md


if __name__ == "__main__":
    main(*(a.split(",") for a in sys.argv[1:3]))
