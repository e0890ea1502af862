"""Feasible paths as opaque references (E's target pose and twist only): path error with and without
the Cartesian preview (:mod:`pnskit.control.preview`).

Every feasible path of ``tests/data/tasks_rtr6.json`` (27), given to ``PNS(arm,
avoid_singularities=True)`` through the Planner at 1 kHz as a reference that exposes only
``target``/``twist``, at its own duration and compressed to 0.6 of it (the joint limits then bind).
Per run: the worst distance of E from the reference [mm], the smallest σ_min/σ_max (numpy's SVD of
Pinocchio's J, every 5th step), the delay [s] and whether the reference finished within 3× its
duration of delay. Run: .venv/bin/python benchmarks/bench_preview.py [speedup ...]
Writes benchmarks/results/bench_preview.{json,md}.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

import pnskit
from _common import write_results
from pnskit.control import Planner
from pnskit.control.preview import PreviewOptions
from pnskit.control.reference import PosesOnly
from pnskit.control.tasks import Task

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "tasks_rtr6.json"


def main() -> None:
    arm = pnskit.load_arm()
    tasks = [Task.from_dict(d) for d in json.loads(DATA.read_text())["feasible"]]
    speedups = [float(a) for a in sys.argv[1:]] or [1.0, 0.6]
    rows = []
    for speedup in speedups:
        for preview in (True, False):
            for i, task in enumerate(tasks):
                fast = dataclasses.replace(task, duration=task.duration * speedup)
                inner = fast.reference(arm)
                ref = PosesOnly.of(inner)
                kw = {"preview": PreviewOptions()} if preview else {}
                log = Planner(arm, pnskit.PNS(arm, avoid_singularities=True), rate=1000.0, monitor=None,
                              max_delay=3.0 * fast.duration, **kw).run(fast.q_start, ref)
                S = np.linalg.svd(np.array([arm.jacobian(q) for q in log.q[::5]]), compute_uv=False)
                row = {"speedup": speedup, "preview": preview, "task": i,
                       "max_error_mm": float(np.nanmax(log.tracking_error)) * 1e3,
                       "min_ratio": float(np.min(S[:, -1] / S[:, 0])),
                       "delay_s": float(log.t[-1] - fast.duration), "completed": bool(log.completed)}
                rows.append(row)
                print(row, flush=True)
    summary = []
    for speedup in speedups:
        for preview in (True, False):
            sel = [r for r in rows if r["speedup"] == speedup and r["preview"] == preview]
            e = np.array([r["max_error_mm"] for r in sel])
            summary.append({"speedup": speedup, "preview": preview, "runs": len(sel),
                            "error_p50_mm": float(np.median(e)), "error_max_mm": float(e.max()),
                            "over_1mm": int((e > 1.0).sum()), "not_finished": sum(not r["completed"] for r in sel),
                            "min_ratio": min(r["min_ratio"] for r in sel)})
    for s in summary:
        print(s)
    write_results("bench_preview", summary, "Feasible paths as opaque references: E's path error",
                  ["speedup", "preview", "runs", "error_p50_mm", "error_max_mm", "over_1mm", "not_finished",
                   "min_ratio"], extra={"runs": rows})


if __name__ == "__main__":
    main()
