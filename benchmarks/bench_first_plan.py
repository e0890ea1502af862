"""The first ``plan_motion`` of a process: what a user waits for before the first trajectory.

Each sample is a fresh process that imports pnskit and ``pnskit.plan``, loads the bundled arm and
times two ``plan_motion`` calls on the same crossing pair (its straight joint line passes through
the map; the pair is computed once by this script and handed over as numbers, so that nothing of
the planner runs before the timed call). The first call pays for what the planner imports on
first use (OMPL, TOPP-RA, scipy.interpolate) and the caches it fills; the second is the plan alone.

Two ways of importing TOPP-RA, alternating sample by sample:

* ``deferred pyplot``: pnskit's ``import_toppra`` (TOPP-RA's ``matplotlib.pyplot`` replaced by a
  proxy imported on first use: TOPP-RA plots nothing while pnskit plans);
* ``toppra as is``: ``import toppra`` as the package does it (matplotlib.pyplot at import).

The processes run as an installed pnskit does: with Python's bytecode cache (a private
``PYTHONPYCACHEPREFIX``, filled by one unrecorded process per way first; ``PYTHONDONTWRITEBYTECODE``
is dropped), else every import would compile its modules from source again.

Reported per way: p50, p99 and max over the samples of the first and the second call [s] (wall
clock; the first also in CPU time of the process, less sensitive to a loaded machine), and whether
matplotlib was imported by the end of the first. The machine is shared: the load
average is in the table's header; compare the rows of one table.

Run: .venv/bin/python benchmarks/bench_first_plan.py [--samples 7]
Writes benchmarks/results/bench_first_plan.{json,md}.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import write_results  # noqa: E402

WAYS = ("deferred pyplot", "toppra as is")


def child(way: str, qa: list[float], qb: list[float]) -> dict:
    t0 = time.perf_counter()
    import pnskit
    from pnskit.plan import plan_motion

    if way == "toppra as is":
        import importlib

        import pnskit.plan.timing as timing

        timing.import_toppra = lambda: importlib.import_module("toppra")  # type: ignore[assignment]
    arm = pnskit.load_arm()
    t1, c1 = time.perf_counter(), time.process_time()
    first = plan_motion(arm, qa, qb, seed=0)
    t2, c2 = time.perf_counter(), time.process_time()
    pyplot = "matplotlib.pyplot" in sys.modules
    second = plan_motion(arm, qa, qb, seed=0)
    t3 = time.perf_counter()
    assert first.success and second.success, (first.reason, second.reason)
    return {"import": t1 - t0, "first": t2 - t1, "first CPU": c2 - c1, "second": t3 - t2, "pyplot": pyplot}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=7, help="fresh processes per way")
    args = parser.parse_args()
    import pnskit
    from pnskit.plan.tasks import crossing_pairs

    qa, qb = crossing_pairs(pnskit.load_arm(), 1, seed=17)[0]
    runs: dict[str, list[dict]] = {w: [] for w in WAYS}
    cache = tempfile.mkdtemp(prefix="pnskit-pycache-")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = cache
    for k in range(args.samples + 1):  # the first round fills the bytecode cache: not recorded
        for way in WAYS:
            out = subprocess.run([sys.executable, __file__, "--child", way, json.dumps([qa.tolist(), qb.tolist()])],
                                 capture_output=True, text=True, check=True, timeout=600, env=env)
            if k:
                runs[way].append(json.loads(out.stdout.strip().splitlines()[-1]))
    rows = []
    for way in WAYS:
        row: dict = {"way": way, "samples": len(runs[way])}
        for key in ("import", "first", "first CPU", "second"):
            x = np.array([r[key] for r in runs[way]])
            row[f"{key} p50 [s]"] = f"{np.percentile(x, 50):.3f}"
            row[f"{key} p99 [s]"] = f"{np.percentile(x, 99):.3f}"
            row[f"{key} max [s]"] = f"{x.max():.3f}"
        row["pyplot imported"] = "yes" if any(r["pyplot"] for r in runs[way]) else "no"
        rows.append(row)
    columns = ["way", "samples", "import p50 [s]", "first p50 [s]", "first p99 [s]", "first max [s]",
               "first CPU p50 [s]", "first CPU max [s]", "second p50 [s]", "second max [s]", "pyplot imported"]
    print(write_results("bench_first_plan", rows, "The first plan_motion of a process", columns,
                        {"samples": args.samples, "pair": "crossing_pairs(arm, 1, seed=17)[0]",
                         "bytecode": "cached (PYTHONPYCACHEPREFIX, one warm-up process per way)"}))


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        qa_, qb_ = json.loads(sys.argv[3])
        print(json.dumps(child(sys.argv[2], qa_, qb_)))
    else:
        main()
