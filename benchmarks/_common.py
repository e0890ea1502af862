"""Helpers shared by the benchmark scripts: timing and result files."""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import time
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def machine() -> str:
    """One-line description of this machine for result files."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


#: What a benchmark measures: a change here (not in the docs, not in the result files) makes a run "+dirty".
MEASURED_PATHS = ("src", "robot", "benchmarks", ":(exclude)benchmarks/results", "pyproject.toml")


def commit() -> str:
    """The checkout's commit (short hash; ``+dirty`` when the measured code, :data:`MEASURED_PATHS`,
    differs from it), or ``"unknown"``."""
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "rev-parse", "--short=10", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", *MEASURED_PATHS],
                               cwd=root, capture_output=True, text=True, check=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


#: The packages a result depends on (pnskit's stack and the libraries it is compared with), by distribution name.
VERSIONED = ("pin", "numpy", "numba", "proxsuite", "daqp", "pin-pink", "mink", "mujoco", "ompl", "toppra")


def versions() -> dict[str, str]:
    """The installed version of each of :data:`VERSIONED` (those not installed are left out): Pink's median,
    for one, moved from 236 to 101–181 µs between two environments of this machine on one day."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in VERSIONED:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            continue
    return out


def run_metadata(**extra) -> dict:
    """What every result file records about its run: ``measured`` (UTC), ``machine``, ``commit``, ``load_average``,
    ``versions`` (:func:`versions`)."""
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = []
    return {"measured": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "machine": machine(),
            "commit": commit(), "load_average": load, "versions": versions(), **extra}


def median_time(fn: Callable[[], object], repeat: int = 2000, warmup: int = 200, batch: int = 10) -> float:
    """Median seconds per call of ``fn`` over ``repeat`` calls, timed in batches of ``batch``."""
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(max(1, repeat // batch)):
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        samples.append((time.perf_counter() - t0) / batch)
    return statistics.median(samples)


def write_results(name: str, rows: list[dict], title: str, columns: list[str], extra: dict | None = None) -> str:
    """Write ``results/<name>.json`` and ``results/<name>.md``; return the markdown table."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    meta = run_metadata(**(extra or {}))
    stamp = meta["measured"]
    (RESULTS / f"{name}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    lines = [f"### {title}", "", f"Measured {stamp} on {meta['machine']}, commit {meta['commit']}.", "",
             "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        lines.append("| " + " | ".join(str(r.get(c, "")) for c in columns) + " |")
    md = "\n".join(lines) + "\n"
    (RESULTS / f"{name}.md").write_text(md)
    return md


def call_times_us(fn: Callable[..., object], args_list: list, repeat: int = 1, warmup: int = 50):
    """Wall time of every call [µs] of ``fn(*args)`` over ``args_list`` (``repeat`` passes), each call
    timed on its own with ``perf_counter_ns`` (after ``warmup`` calls); a numpy array."""
    import numpy as np

    for a in args_list[:warmup]:
        fn(*a)
    times = np.empty(len(args_list) * repeat)
    i = 0
    clock = time.perf_counter_ns
    for _ in range(repeat):
        for a in args_list:
            t0 = clock()
            fn(*a)
            times[i] = clock() - t0
            i += 1
    return times / 1e3


def median_us(fn: Callable[..., object], args_list: list, repeat: int = 1, warmup: int = 50) -> float:
    """Median wall time per call [µs] of ``fn(*args)`` over ``args_list`` (:func:`call_times_us`)."""
    import numpy as np

    return float(np.median(call_times_us(fn, args_list, repeat, warmup)))
