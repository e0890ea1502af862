"""The step QP's solvers side by side on the same problems: cost per solve and what each returns.

Problems: every control step of seeded approach runs near the map (the bundled arm,
``PNS(arm, avoid_singularities=True)`` through the Planner at 1 kHz) where the closed form did not
apply — the steps that need a QP. Each is solved again by every backend this environment has
(``pnskit.pns.step_qp.available_backends()``), through the gateway ``StepQP(backend=…)``:

* ``active_set`` — pnskit's compiled dual active-set method (Goldfarb–Idnani; the default);
* every solver qpsolvers finds installed, by name through ``qpsolvers.solve_problem`` (here DAQP, a
  dual active-set method in C, and ProxQP), with its own default settings except ProxQP's tolerance
  and bounded iteration budget (no warm start carried from one solve to the next);
* ``proxqp`` is listed twice: by proxsuite's own dense API (what ``qp="proxqp"`` calls) and through
  qpsolvers (``via_qpsolvers=True``) — the measurement behind that choice,

all on the problem the compiled step assembles (:mod:`pnskit.pns.step_qp`), relaxed in the same
stages. Reported per solver: thread-CPU µs per solve of the whole step (p50, p99, max), how often
it reached the optimum of the held task, how often it ended at its iteration cap or with no
solution at all (the closed form clamped into the box is then the command), how often it relaxed
more than the active-set method, and its largest difference in q̇ from the active-set solution
where both held the task.

Usage: ``.venv/bin/python benchmarks/bench_step_qp.py [--tasks 3]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _common import write_results


class Recorder:
    """A solver proxy that keeps the arguments of every step QP solve of a run."""

    def __init__(self, solver) -> None:
        self.solver, self.frame, self.problems = solver, solver.frame, []
        qp = solver.step_qp
        original = qp.solve

        def solve(*a, **k):
            self.problems.append((a, k))
            return original(*a, **k)

        qp.solve = solve

    def build_problem(self, *a, **k):
        return self.solver.build_problem(*a, **k)

    def step(self, *a, **k):
        return self.solver.step(*a, **k)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    import pnskit
    from pnskit.avoidance.defaults import map_for_arm
    from pnskit.avoidance.distance import SingularityDistance
    from pnskit.control import Planner
    from pnskit.control.tasks import approach_tasks
    from pnskit.kernel import warmup
    from pnskit.pns.step_qp import StepQP, available_backends

    warmup()
    arm = pnskit.load_arm()
    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    problems = []
    for task in approach_tasks(arm, sd, args.tasks, seed=args.seed):
        rec = Recorder(pnskit.PNS(arm, avoid_singularities=True))
        Planner(arm, rec, rate=1000.0, monitor=None).run(task.q_start, task.reference(arm))
        problems += rec.problems
    solvers = {b: StepQP(np.ones(arm.nq), backend=b) for b in available_backends()}
    if "proxqp" in solvers:
        solvers["proxqp (qpsolvers)"] = StepQP(np.ones(arm.nq), backend="proxqp", via_qpsolvers=True)
    results: dict[str, list] = {b: [] for b in solvers}
    clk = time.thread_time_ns
    for a, k in problems:
        for b, qp in solvers.items():
            t0 = clk()
            sol = qp.solve(*a, **k)
            results[b].append((clk() - t0, sol))
    keep = [i for i, (_, s) in enumerate(results["active_set"]) if s.status != "closed_form"]
    rows = []
    for b in solvers:
        t = np.array([results[b][i][0] for i in keep]) / 1e3
        sols = [results[b][i][1] for i in keep]
        ref = [results["active_set"][i][1] for i in keep]
        held = [s.relaxation == 0 for s in sols]
        capped = sum(s.status.endswith(":iteration_cap") for s in sols)
        none = sum(s.status.endswith(":infeasible") for s in sols)
        false_inf = sum(s.relaxation > r.relaxation for s, r in zip(sols, ref, strict=True))
        diff = max((float(np.abs(s.qdot - r.qdot).max()) for s, r in zip(sols, ref, strict=True)
                    if s.relaxation == r.relaxation == 0), default=float("nan"))
        rows.append({"solver": b, "solves": len(keep), "p50 [µs]": f"{np.percentile(t, 50):.1f}",
                     "p99 [µs]": f"{np.percentile(t, 99):.1f}", "max [µs]": f"{t.max():.1f}",
                     "task held": f"{sum(held)}/{len(keep)}", "iteration cap": capped, "no solution": none,
                     "relaxed more than active_set": false_inf, "max |Δq̇| vs active_set [rad/s]": f"{diff:.1e}"})
        print(rows[-1], flush=True)
    md = write_results("bench_step_qp", rows,
                       f"The step QP's solvers on the same {len(keep)} problems (every QP step of {args.tasks} "
                       "approach runs near the map, bundled arm)",
                       ["solver", "solves", "p50 [µs]", "p99 [µs]", "max [µs]", "task held", "iteration cap",
                        "no solution", "relaxed more than active_set", "max |Δq̇| vs active_set [rad/s]"],
                       extra={"args": vars(args)})
    print(md)


if __name__ == "__main__":
    main()
