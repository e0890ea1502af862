"""Memory of a long planner run: RSS growth of a 300 s run at 1 kHz.

The bundled arm follows a slow circle of E (radius 5 cm, one turn in the run's
duration, closed loop K = 100/s) with ``pnskit.PNS(arm, avoid_singularities=True)``
and the default envelope. Each recording mode runs in a fresh process:

* ``default``: every step kept in memory;
* ``record_every=10``: one step in ten;
* ``spool``: every step, spooled to disk in chunks (``Planner.run(..., log_path=...)``).

Reported per mode: RSS before the run (after a 0.2 s warm-up run that loads every
module and cache), RSS after it with the log alive, the peak RSS of the process, the
growth (after − before, and peak − before), the bytes the log's arrays hold and per
recorded step, and the run time. RSS is read with psutil when installed, else /proc.

Run: .venv/bin/python benchmarks/bench_memory.py [--duration 300] [--rate 1000]
Writes benchmarks/results/bench_memory.{json,md}.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODES = ("default", "record_every=10", "spool")


def rss_bytes() -> int:
    """Resident set size of this process now."""
    try:
        import psutil

        return int(psutil.Process().memory_info().rss)
    except ImportError:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def peak_rss_bytes() -> int:
    """Largest RSS this process has had (ru_maxrss, KiB on Linux)."""
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


def child(mode: str, duration: float, rate: float) -> dict:
    import numpy as np

    import pnskit
    from pnskit.control import Circle, Planner

    arm = pnskit.load_arm()
    q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    start = arm.placement(q0)

    def circle(T: float) -> Circle:
        return Circle(duration=T, start=start, centre=start.translation + [0.05, 0.0, 0.0], normal=[0, 0, 1],
                      gain=100.0)

    every = 10 if mode == "record_every=10" else 1
    solver = pnskit.PNS(arm, avoid_singularities=True)
    planner = Planner(arm, solver, rate=rate, record_every=every)
    with tempfile.TemporaryDirectory() as tmp:
        planner.run(q0, circle(0.2), log_path=Path(tmp) / "warm" if mode == "spool" else None)  # warm-up
        import gc

        gc.collect()
        before = rss_bytes()
        t0 = time.perf_counter()
        log = planner.run(q0, circle(duration), log_path=Path(tmp) / "run" if mode == "spool" else None)
        seconds = time.perf_counter() - t0
        after = rss_bytes()
        peak = peak_rss_bytes()
        summary = log.summary(arm)
        on_disk = sum(p.stat().st_size for p in (Path(tmp) / "run").iterdir()) if mode == "spool" else 0
        out = {
            "mode": mode, "duration_s": duration, "rate_hz": rate, "steps": int(round(duration * rate)) + 1,
            "recorded": len(log), "completed": bool(log.completed), "run_s": round(seconds, 1),
            "rss_before_MB": before / 1e6, "rss_after_MB": after / 1e6, "peak_rss_MB": peak / 1e6,
            "growth_MB": (after - before) / 1e6, "peak_growth_MB": (peak - before) / 1e6,
            "log_in_memory_MB": (0 if mode == "spool" else log.nbytes) / 1e6,
            "bytes_per_recorded_step": (0 if mode == "spool" else log.nbytes) / max(1, len(log)),
            "on_disk_MB": on_disk / 1e6,
            "max_tracking_error_mm": 1e3 * summary["max_tracking_error_m"],
            "envelope_violations": summary.get("envelope_violations"),
        }
        del log
    return out


def main(duration: float = 300.0, rate: float = 1000.0, modes=MODES) -> str:
    sys.path.insert(0, str(HERE))
    from _common import write_results

    rows = []
    env = dict(os.environ)
    for mode in modes:
        proc = subprocess.run([sys.executable, __file__, "--child", mode, "--duration", str(duration),
                               "--rate", str(rate)], env=env, check=True, capture_output=True, text=True)
        row = json.loads(proc.stdout.strip().splitlines()[-1])
        rows.append({k: (float(f"{v:.3g}") if k == "max_tracking_error_mm" else round(v, 1)) if isinstance(v, float)
                     else v for k, v in row.items()})
        print(rows[-1], flush=True)
    cols = ["mode", "duration_s", "recorded", "run_s", "rss_before_MB", "rss_after_MB", "growth_MB",
            "peak_growth_MB", "log_in_memory_MB", "bytes_per_recorded_step", "on_disk_MB", "completed",
            "max_tracking_error_mm", "envelope_violations"]
    md = write_results("bench_memory", rows,
                       f"Memory of a {duration:g} s run at {rate:g} Hz (slow circle, PNS with avoidance and "
                       "the default envelope; one fresh process per mode)", cols,
                       extra={"target": "growth ≤ 100 MB for the default recording"})
    print(md)
    return md


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--child", choices=MODES)
    ap.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    a = ap.parse_args()
    if a.child:
        print(json.dumps(child(a.child, a.duration, a.rate)))
    else:
        main(a.duration, a.rate, a.modes)
