"""The compiled control step alone on recorded real steps near the map: its cost by how the step ended.

Problems: every call of the compiled control step (``kernel.control_step.control_step_into``) in
seeded approach runs near the map (``PNS(arm, avoid_singularities=True)`` through the Planner at
1 kHz), recorded by wrapping the entry the step QP calls, on RTR⁶ and xArm7. Each is replayed from
Python; the thread-CPU time of a call is the minimum of ``--repeats`` calls (the dispatch included).
Reported per arm: p50/p99/max over all steps, and per relaxation (0 every row held — the closed form,
the null-space solve, or the q̇ QP; 1 the soft rows relaxed; 2 the task; 3 the safety rows and the
task) with the iterations. This is the tail ``bench_realtime``'s p99 is made of, without the rest of
the tick (a faster run than ``bench_step_qp``, which solves every step with every library too).

Usage: ``.venv/bin/python benchmarks/bench_step_tail.py [--tasks 4] [--repeats 4]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _common import write_results


def record(arm, n_tasks: int, seed: int) -> list:
    """``(problem, constants, buffers)`` tuples (copies) of every compiled control step of the runs."""
    import pnskit
    import pnskit.pns.step_qp as step_qp_module
    from pnskit.avoidance.defaults import map_for_arm
    from pnskit.avoidance.distance import SingularityDistance
    from pnskit.control import Planner
    from pnskit.control.tasks import approach_tasks

    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    calls: list = []
    original = step_qp_module.control_step_fields_into

    def wrapped(problem, constants, out):
        calls.append((tuple(np.array(x, copy=True) if isinstance(x, np.ndarray) else x for x in problem),
                      tuple(constants), tuple(np.array(x, copy=True) for x in out)))
        return original(problem, constants, out)

    step_qp_module.control_step_fields_into = wrapped
    # the composed step, whose step QP calls the entry recorded here (the one-call step poses the same
    # problems inside its compiled call: tests/test_avoidance_step.py)
    fused_step, path_step = pnskit.PNS._fused_step, pnskit.PNS.path_step
    pnskit.PNS._fused_step = lambda self, *a: None  # type: ignore[method-assign]
    pnskit.PNS.path_step = lambda self, *a: None  # type: ignore[method-assign]  # the one-call tick, too
    try:
        for task in approach_tasks(arm, sd, n_tasks, seed=seed):
            Planner(arm, pnskit.PNS(arm, avoid_singularities=True), rate=1000.0, monitor=None).run(
                task.q_start, task.reference(arm))
    finally:
        step_qp_module.control_step_fields_into = original
        pnskit.PNS._fused_step = fused_step  # type: ignore[method-assign]
        pnskit.PNS.path_step = path_step  # type: ignore[method-assign]
    return calls


def replay(calls: list, repeats: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per call: the minimum thread-CPU µs over ``repeats``, the relaxation, the iterations."""
    from pnskit.kernel.control_step import control_step_into

    clk = time.thread_time_ns
    t = np.empty(len(calls))
    relax = np.empty(len(calls), np.int64)
    iters = np.empty(len(calls), np.int64)
    for i, (problem, constants, out0) in enumerate(calls):
        best = np.inf
        for _ in range(repeats):
            out = tuple(np.array(x, copy=True) for x in out0)
            t0 = clk()
            rep = control_step_into(problem, constants, out)
            best = min(best, clk() - t0)
        t[i], relax[i], iters[i] = best / 1e3, rep.relaxation, rep.iterations
    return t, relax, iters


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=4)
    args = ap.parse_args()
    import pnskit
    from pnskit.kernel import warmup

    warmup()
    rows = []
    for name in ("rtr6", "xarm7"):
        arm = pnskit.load_arm() if name == "rtr6" else pnskit.load_robot(name)
        t, relax, iters = replay(record(arm, args.tasks, args.seed), args.repeats)
        groups = [("all steps", np.ones(len(t), bool))] + [(f"relaxation {r}", relax == r) for r in np.unique(relax)]
        for label, sel in groups:
            ts, it = t[sel], iters[sel]
            rows.append({"arm": name, "steps": label, "n": int(sel.sum()), "share": f"{sel.mean():.1%}",
                         "p50 [µs]": f"{np.percentile(ts, 50):.1f}", "p99 [µs]": f"{np.percentile(ts, 99):.1f}",
                         "max [µs]": f"{ts.max():.1f}", "iterations p50/max": f"{np.median(it):.0f}/{it.max()}",
                         "iterations total": int(it.sum())})
            print(rows[-1], flush=True)
    md = write_results("bench_step_tail", rows,
                       f"The compiled control step alone on the recorded steps of {args.tasks} approach tasks per arm "
                       f"(thread CPU, the minimum of {args.repeats} calls)",
                       ["arm", "steps", "n", "share", "p50 [µs]", "p99 [µs]", "max [µs]", "iterations p50/max",
                        "iterations total"], extra={"args": vars(args)})
    print(md)


if __name__ == "__main__":
    main()
