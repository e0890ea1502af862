"""The first ``plan_motion`` of a process: what a user waits for before the first trajectory.

Each sample is a fresh process that imports pnskit and ``pnskit.plan``, loads the bundled arm and
times two ``plan_motion`` calls on the same crossing pair (its straight joint line passes through
the map; the pair is computed once by this script and handed over as numbers, so that nothing of
the planner runs before the timed call). The first call pays for what the planner needs on first
use and nothing before it has loaded (numba's compiler context and the cached kernels of the plan
path, scipy.interpolate with TOPP-RA, OMPL); the second is the plan alone.

Two tables:

* ``bench_first_plan`` — per process: ``import`` (``import pnskit`` + ``from pnskit.plan import
  plan_motion`` + ``load_arm()``), the first call, its CPU time (the process's, less sensitive to a
  loaded machine than the wall clock), the second call; p50, p99 and max over the samples [s].
  ``first − second`` is the first call's one-time cost; the target is a first call ≤ 0.5 s
  (``target`` says met, or missed by how much at p50). Also per first call: blocks read from disk
  and involuntary context switches (``getrusage``), which tell disk reads from a busy machine when
  the wall clock exceeds the CPU time, and the optional modules that were imported by the end
  (none of matplotlib.pyplot, meshcat, mujoco, dask, typer, rich is expected).
* ``bench_first_plan_parts`` — the same import and first call taken apart, in fresh processes
  that load each part on its own before the first call, in the order the first plan needs them
  (p50 over the samples of wall and CPU time [s]): what remains of the first call is its own work
  plus the cache loads of the kernels not yet used.

The processes run as an installed pnskit does: with Python's bytecode cache (a private
``PYTHONPYCACHEPREFIX``, filled by one unrecorded process of each kind first;
``PYTHONDONTWRITEBYTECODE`` is dropped), else every import would compile its modules from source
again. The machine is shared: the load average is in the tables' header.

Run: .venv/bin/python benchmarks/bench_first_plan.py [--samples 5]
Writes benchmarks/results/bench_first_plan{,_parts}.{json,md}.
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

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import write_results  # noqa: E402  (numpy: imported where it is measured, in the children)

#: The first call's target [s] (issue: "first plan ≤ 0.5 s").
TARGET = 0.5

#: Optional dependencies (viewer, simulation, CLI, figures, the mapper's cluster) that neither
#: ``import pnskit.plan`` nor ``plan_motion`` should import.
OPTIONAL = ("matplotlib.pyplot", "meshcat", "mujoco", "dask", "typer", "rich")


def _clock() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def child_plan(qa: list[float], qb: list[float]) -> dict:
    """One process as a user's script: import, load the arm, plan twice."""
    import resource

    w0, _ = _clock()
    import pnskit
    from pnskit.plan import plan_motion

    arm = pnskit.load_arm()
    w1, c1 = _clock()
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    first = plan_motion(arm, qa, qb)  # seed 0
    w2, c2 = _clock()
    r2 = resource.getrusage(resource.RUSAGE_SELF)
    optional = [m for m in OPTIONAL if m in sys.modules]
    second = plan_motion(arm, qa, qb)
    w3, c3 = _clock()
    assert first.success and second.success, (first.reason, second.reason)
    return {"import": w1 - w0, "first": w2 - w1, "first CPU": c2 - c1, "second": w3 - w2,
            "second CPU": c3 - c2, "blocks read": r2.ru_inblock - r1.ru_inblock,
            "involuntary switches": r2.ru_nivcsw - r1.ru_nivcsw, "optional": optional}


def _parts(arm_box: dict, qa: list[float], qb: list[float]) -> list[tuple[str, object]]:
    """The import and the first call as separate loads, in the order the first plan meets them."""
    import importlib

    def numba_first_dispatch() -> None:
        import numpy as np

        from pnskit.kernel import singular_values

        singular_values(np.eye(6, 8))

    def toppra() -> None:
        from pnskit.plan._extras import import_toppra

        import_toppra()
        importlib.import_module("toppra.algorithm")
        importlib.import_module("toppra.constraint")

    def load_arm() -> None:
        import pnskit

        arm_box["arm"] = pnskit.load_arm()

    def plan() -> None:
        from pnskit.plan import plan_motion

        assert plan_motion(arm_box["arm"], qa, qb).success

    def imp(*names: str):
        return lambda: [importlib.import_module(n) for n in names]

    return [
        ("import numpy", imp("numpy")),
        ("import pinocchio, coal", imp("pinocchio", "coal")),
        ("import numba", imp("numba")),
        ("import scipy.linalg (its array-API layer imports numpy.f2py, numpy.testing, numpy.ma)",
         imp("scipy.linalg")),
        ("import pnskit, pnskit.plan: pnskit's own modules", imp("pnskit", "pnskit.plan")),
        ("load_arm()", load_arm),
        ("numba's first dispatch: its compiler context, one kernel from the disk cache", numba_first_dispatch),
        ("import scipy.interpolate (TOPP-RA's spline; imports scipy.optimize, scipy.special)",
         imp("scipy.interpolate")),
        ("import toppra (matplotlib.pyplot deferred)", toppra),
        ("import ompl", imp("ompl.base", "ompl.geometric", "ompl.util")),
        ("first plan_motion: the rest (the other kernels' cache loads, the plan)", plan),
        ("second plan_motion (the plan alone)", plan),
    ]


def child_parts(qa: list[float], qb: list[float]) -> dict:
    box: dict = {}
    out = {}
    for name, fn in _parts(box, qa, qb):
        w0, c0 = _clock()
        fn()  # type: ignore[operator]
        w1, c1 = _clock()
        out[name] = [w1 - w0, c1 - c0]
    return out


def _stats(x) -> tuple[str, str, str]:
    import numpy as np

    return f"{np.percentile(x, 50):.3f}", f"{np.percentile(x, 99):.3f}", f"{x.max():.3f}"


def main() -> None:
    import numpy as np

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=5, help="fresh processes of each kind (≥ 4)")
    args = parser.parse_args()
    if args.samples < 4:
        parser.error("--samples must be ≥ 4 (p99 and max of fewer say little)")
    import pnskit
    from pnskit.plan.tasks import crossing_pairs

    qa, qb = crossing_pairs(pnskit.load_arm(), 1, seed=17)[0]
    pair = json.dumps([qa.tolist(), qb.tolist()])
    cache = tempfile.mkdtemp(prefix="pnskit-pycache-")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = cache
    runs: dict[str, list[dict]] = {"plan": [], "parts": []}
    for k in range(args.samples + 1):  # the first round fills the bytecode cache: not recorded
        for kind in runs:
            out = subprocess.run([sys.executable, __file__, "--child", kind, pair], capture_output=True, text=True,
                                 check=True, timeout=600, env=env)
            if k:
                runs[kind].append(json.loads(out.stdout.strip().splitlines()[-1]))
    plan = runs["plan"]
    row: dict = {"samples": len(plan)}
    for key in ("import", "first", "first CPU", "second", "second CPU"):
        p50, p99, mx = _stats(np.array([r[key] for r in plan]))
        row[f"{key} p50 [s]"], row[f"{key} p99 [s]"], row[f"{key} max [s]"] = p50, p99, mx
    once = np.array([r["first"] - r["second"] for r in plan])
    row["first − second p50 [s]"] = f"{np.percentile(once, 50):.3f}"
    first50 = float(np.percentile([r["first"] for r in plan], 50))
    row["target (first ≤ 0.5 s)"] = "met" if first50 <= TARGET else f"missed by {first50 - TARGET:.2f} s"
    row["blocks read"] = int(max(r["blocks read"] for r in plan))
    row["involuntary switches p50"] = int(np.percentile([r["involuntary switches"] for r in plan], 50))
    row["optional modules imported"] = ", ".join(sorted({m for r in plan for m in r["optional"]})) or "none"
    columns = ["samples", "import p50 [s]", "import max [s]", "first p50 [s]", "first p99 [s]", "first max [s]",
               "first CPU p50 [s]", "first CPU max [s]", "second p50 [s]", "second max [s]",
               "second CPU p50 [s]", "first − second p50 [s]", "target (first ≤ 0.5 s)", "blocks read",
               "involuntary switches p50", "optional modules imported"]
    meta = {"samples": args.samples, "pair": "crossing_pairs(arm, 1, seed=17)[0]",
            "bytecode": "cached (PYTHONPYCACHEPREFIX, one warm-up process of each kind)", "target_s": TARGET}
    print(write_results("bench_first_plan", [row], "The first plan_motion of a process", columns, meta))
    rows = []
    for name, _ in _parts({}, [], []):
        w = np.array([r[name][0] for r in runs["parts"]])
        c = np.array([r[name][1] for r in runs["parts"]])
        rows.append({"part": name, "wall p50 [s]": f"{np.percentile(w, 50):.3f}",
                     "CPU p50 [s]": f"{np.percentile(c, 50):.3f}", "CPU max [s]": f"{c.max():.3f}"})
    total = {"part": "sum up to the first plan_motion (not the second)"}
    for key, i in (("wall p50 [s]", 0), ("CPU p50 [s]", 1)):
        sums = [sum(v[i] for n, v in r.items() if not n.startswith("second")) for r in runs["parts"]]
        total[key] = f"{np.percentile(sums, 50):.3f}"
    rows.append(total)
    print(write_results("bench_first_plan_parts", rows, "The first plan_motion taken apart",
                        ["part", "wall p50 [s]", "CPU p50 [s]", "CPU max [s]"], meta))


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        qa_, qb_ = json.loads(sys.argv[3])
        print(json.dumps((child_plan if sys.argv[2] == "plan" else child_parts)(qa_, qb_)))
    else:
        main()
