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
* ``active_set, null space first`` — the compiled step as the Planner runs it (``NULLSPACE_FIRST``):
  the null-space solve where it is the same problem, the q̇ solve otherwise (``active_set`` alone is
  the q̇ solve, the reference of the Δ columns),

all on the problem the compiled step assembles (:mod:`pnskit.pns.step_qp`), relaxed in the same
stages. Reported per solver: thread-CPU µs per solve of the whole step (p50, p99, max), its
iterations (p50/max; DAQP through qpsolvers reports none), how often it reached the optimum of the
held task, how often it ended at its iteration cap or with no solution at all (the closed form
clamped into the box is then the command), how often it relaxed more than the active-set method,
and its largest difference in q̇ from the active-set solution where both held the task.

Beside them, the same steps in the paper's coordinates (:mod:`pnskit.pns.nullspace_qp`: q̇ = s q̇_p + N t,
k + 1 = 3 variables on this arm, q̇_p the step's handled closed form), from the problem the step
assembles (recorded by wrapping the kernel entry the step calls): ``q̇ kernel`` is today's compiled
solve alone on those arrays (no gateway), ``null space: active_set`` the reduction (with its own SVD
of J) and the compiled solve in one call, ``…, the step's SVD`` the same given V of J (the step has
it: the PNS core's; full rank here), ``…, in compiled code`` the mean of 50 solves in a compiled loop
(no call from Python: what a step that is one compiled call pays; p50/p99/max over the problems of that
mean), the libraries the reduction (compiled) plus their own API or qpsolvers. Their
"no solution" counts the steps they hand back to the full q̇ problem (infeasible, cap, none); Δq̇
and Δs are against today's active-set command where both hold the task with s > 0 (today's uses
its ±4·10⁻⁷ task band, on whose edge its optimum sits: tests/test_nullspace_qp.py).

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

        def solve(*a, **k):  # copies: V is a view of the solver's buffer, rewritten every step
            self.problems.append((tuple(np.array(x, copy=True) if isinstance(x, np.ndarray) else x for x in a),
                                  {n: np.array(x, copy=True) if isinstance(x, np.ndarray) else x
                                   for n, x in k.items()}))
            return original(*a, **k)

        qp.solve = solve
        # the solver's own methods, so the Planner reads their signatures (qdot_prev, dt, qdot_ref: the
        # envelope and the tracked path; a ``*a, **k`` proxy got neither, and PNS ran the paper's step)
        self.build_problem, self.step = solver.build_problem, solver.step


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    import pnskit
    import pnskit.pns.step_qp as step_qp_module
    from pnskit.avoidance.defaults import map_for_arm
    from pnskit.avoidance.distance import SingularityDistance
    from pnskit.control import Planner
    from pnskit.control.tasks import approach_tasks
    from pnskit.kernel import warmup
    from pnskit.kernel.step_records import StepConstants, StepProblem
    from pnskit.pns.step_qp import StepQP, available_backends

    warmup()
    arm = pnskit.load_arm()
    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    problems = []
    kernel_args: list[tuple] = []
    original = step_qp_module.control_step_fields_into

    def record(problem, constants, out):
        kernel_args.append((StepProblem(*(np.array(x, copy=True) if isinstance(x, np.ndarray) else x
                                          for x in problem)), StepConstants(*constants)))
        return original(problem, constants, out)

    step_qp_module.control_step_fields_into = record
    # the composed step, whose step QP calls the entry recorded here (the one-call step poses the same
    # problems inside its compiled call: tests/test_avoidance_step.py)
    fused_step, path_step = pnskit.PNS._fused_step, pnskit.PNS.path_step
    pnskit.PNS._fused_step = lambda self, *a: None  # type: ignore[method-assign]
    pnskit.PNS.path_step = lambda self, *a: None  # type: ignore[method-assign]  # the one-call tick, too
    try:
        for task in approach_tasks(arm, sd, args.tasks, seed=args.seed):
            rec = Recorder(pnskit.PNS(arm, avoid_singularities=True))
            Planner(arm, rec, rate=1000.0, monitor=None).run(task.q_start, task.reference(arm))
            problems += rec.problems
    finally:
        step_qp_module.control_step_fields_into = original
        pnskit.PNS._fused_step = fused_step  # type: ignore[method-assign]
        pnskit.PNS.path_step = path_step  # type: ignore[method-assign]
    assert len(kernel_args) == len(problems)  # one kernel call per step QP solve (the compiled backend)
    solvers = {b: StepQP(np.ones(arm.nq), backend=b, nullspace_first=False) for b in available_backends()}
    # the compiled step as it runs: the null-space solve first where it is the same problem, else the above
    solvers["active_set, null space first"] = StepQP(np.ones(arm.nq), nullspace_first=True)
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
    reduced = _reduced_rows([kernel_args[i] for i in keep], [results["active_set"][i][1] for i in keep], clk)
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
        it = np.array([s.iterations for s in sols])
        rows.append({"solver": b, "problem": "q̇, s (m + 1 = 9)", "solves": len(keep),
                     "p50 [µs]": f"{np.percentile(t, 50):.1f}", "p99 [µs]": f"{np.percentile(t, 99):.1f}",
                     "max [µs]": f"{t.max():.1f}", "iterations p50/max": f"{np.median(it):.0f}/{it.max()}",
                     "task held": f"{sum(held)}/{len(keep)}", "iteration cap": capped, "no solution": none,
                     "relaxed more than active_set": false_inf, "max |Δq̇| vs active_set [rad/s]": f"{diff:.1e}"})
        print(rows[-1], flush=True)
    rows += reduced
    md = write_results("bench_step_qp", rows,
                       f"The step QP's solvers on the same {len(keep)} problems (every QP step of {args.tasks} "
                       "approach runs near the map, bundled arm), in q̇ and in the paper's null-space coordinates",
                       ["solver", "problem", "solves", "p50 [µs]", "p99 [µs]", "max [µs]", "iterations p50/max",
                        "task held", "iteration cap", "no solution", "relaxed more than active_set",
                        "max |Δq̇| vs active_set [rad/s]", "max |Δs| vs active_set", "|Δq̇| > 1e-6"],
                       extra={"args": vars(args)})
    print(md)


_REPEAT = 50  # solves per problem in the compiled loops (the mean of these is that problem's time)


def _compiled_loops():
    """Loops in compiled code over today's solve and the null-space solve: the cost without the call from Python
    (what a step that is one compiled call would pay)."""
    from numba import njit

    from pnskit.kernel.nullspace_qp import solve_nullspace_basis_into
    from pnskit.kernel.step_qp import solve_step_qp

    @njit
    def q_loop(n, qp, cap, y, on):
        for _ in range(n):
            solve_step_qp(qp, cap, y, on)

    @njit
    def ns_loop(n, J, xdot, V, rank, qp, H, g, Hr, gr, lo_y, hi_y, A_y, l_y, u_y, w_slack, n_hs, n_task, q, info):
        for _ in range(n):
            solve_nullspace_basis_into(J, xdot, V, rank, qp, H, g, Hr, gr, lo_y, hi_y, A_y, l_y, u_y, w_slack, n_hs,
                                       n_task, 0, q, info)

    return q_loop, ns_loop


def _reduced_rows(kernel_args: list[tuple], today: list, clk) -> list[dict]:
    """The rows of the null-space problem (module doc) on the recorded kernel inputs of the QP steps."""
    from pnskit.kernel.control_step import assemble_step, prepare_step
    from pnskit.kernel.linalg import small_svd
    from pnskit.kernel.nullspace_qp import NS_INFO_SIZE, solve_nullspace_basis_into
    from pnskit.kernel.step_qp import solve_step_qp
    from pnskit.pns.nullspace_qp import ReducedOutcome, reduce_step, solve_reduced, solve_step_nullspace
    from pnskit.pns.step_qp import available_backends

    libraries = [(b, False) for b in ("proxqp", "daqp") if b in available_backends()]
    libraries += [(b, True) for b in available_backends()[1:]]
    q_loop, ns_loop = _compiled_loops()
    names = ["q̇ kernel: active_set", "null space: active_set", "null space: active_set, the step's SVD",
             "q̇ kernel: active_set, in compiled code", "null space: active_set, the step's SVD, in compiled code"] + [
        f"null space: {b}" + (" (qpsolvers)" if v else "") for b, v in libraries]
    out: dict[str, list] = {n: [] for n in names}
    # the first step twice: its first pass loads each solver's code and is dropped
    for k, (args, ref) in enumerate([(kernel_args[0], today[0]), *zip(kernel_args, today, strict=True)]):
        problem, consts = args
        J, xdot, qdot_unc = problem.jacobian, problem.xdot, problem.qdot_unc
        prep = prepare_step(problem)
        qp = assemble_step(problem, prep, consts)
        H, g, Hr, gr, lo_y, hi_y, A_y, l_y, u_y, stages, w_slack = qp
        counts = prep.counts
        m, n_hs, n_task = J.shape[1], int(counts[0] + counts[1]), J.shape[0]
        y, on = np.empty(m + 1), np.empty(len(l_y))
        t0 = clk()
        rep = solve_step_qp(qp, 4 * (m + 1 + 2 * len(l_y)), y, on)
        dt = clk() - t0
        held = rep.status == 0 and rep.relax_from >= n_hs + n_task
        if k:
            out[names[0]].append((dt, y[:m].copy(), float(y[m]), held, rep.iterations, "", ref))
        t0 = clk()
        sol = solve_step_nullspace(J, xdot, qdot_unc, H, g, Hr, gr, lo_y, hi_y, A_y, l_y, u_y, w_slack, n_hs, n_task)
        dt = clk() - t0
        if k:
            out[names[1]].append((dt, sol.qdot, sol.task_scale, sol.outcome is ReducedOutcome.HELD, sol.iterations,
                                  sol.outcome.value, ref))
        V = small_svd(J)[2]  # the SVD the step has computed already (the PNS core's), not timed
        qd, info = np.empty(m), np.empty(NS_INFO_SIZE)
        t0 = clk()
        solve_nullspace_basis_into(J, xdot, V, J.shape[0], qdot_unc, H, g, Hr, gr, lo_y, hi_y, A_y, l_y, u_y, w_slack,
                                   n_hs, n_task, 0, qd, info)
        dt = clk() - t0
        if k:
            ok = info[0] == 0
            out[names[2]].append((dt, qd.copy() if ok else None, float(info[4]), ok and info[2] == 0, int(info[1]),
                                  "", ref))
        cap = 4 * (m + 1 + 2 * len(l_y))
        t0 = clk()
        q_loop(_REPEAT, qp, cap, y, on)
        dt = (clk() - t0) / _REPEAT
        if k:
            out[names[3]].append((dt, y[:m].copy(), float(y[m]), held, rep.iterations, "", ref))
        t0 = clk()
        ns_loop(_REPEAT, J, xdot, V, J.shape[0], qdot_unc, H, g, Hr, gr, lo_y, hi_y, A_y, l_y, u_y, w_slack, n_hs,
                n_task, qd, info)
        dt = (clk() - t0) / _REPEAT
        if k:
            ok = info[0] == 0
            out[names[4]].append((dt, qd.copy() if ok else None, float(info[4]), ok and info[2] == 0, int(info[1]),
                                  "", ref))
        for name, (b, via) in zip(names[5:], libraries, strict=True):
            t0 = clk()
            problem = reduce_step(J, xdot, qdot_unc, H, g, Hr, gr, lo_y, hi_y, A_y, l_y, u_y, w_slack, n_hs, n_task)
            sol = solve_reduced(problem, b, via_qpsolvers=via)
            dt = clk() - t0
            if k:
                out[name].append((dt, sol.qdot, sol.task_scale, sol.outcome is ReducedOutcome.HELD,
                                  sol.iterations, sol.outcome.value, ref))
    rows = []
    for name in names:
        res = out[name]
        t = np.array([r[0] for r in res]) / 1e3
        it = np.array([r[4] for r in res])
        both = [r for r in res if r[1] is not None and r[6].relaxation < 2 and r[2] > 0 and r[6].task_scale > 0]
        dqs = [float(np.abs(r[1] - r[6].qdot).max()) for r in both]
        dq = max(dqs, default=float("nan"))
        ds = max((abs(r[2] - r[6].task_scale) for r in both), default=float("nan"))
        relaxed_more = sum(r[6].relaxation == 0 and not r[3] for r in res)
        rows.append({"solver": name, "problem": "q̇, s (m + 1 = 9)" if name.startswith("q̇") else "t, s (k + 1 = 3)",
                     "solves": len(res), "p50 [µs]": f"{np.percentile(t, 50):.1f}",
                     "p99 [µs]": f"{np.percentile(t, 99):.1f}", "max [µs]": f"{t.max():.1f}",
                     "iterations p50/max": f"{np.median(it):.0f}/{it.max()}",
                     "task held": f"{sum(r[3] for r in res)}/{len(res)}",
                     "iteration cap": sum(r[5] == "iteration_cap" for r in res),
                     "no solution": sum(r[1] is None for r in res), "relaxed more than active_set": relaxed_more,
                     "max |Δq̇| vs active_set [rad/s]": f"{dq:.1e}", "max |Δs| vs active_set": f"{ds:.1e}",
                     "|Δq̇| > 1e-6": f"{sum(d > 1e-6 for d in dqs)}/{len(dqs)}"})
        print(rows[-1], flush=True)
    return rows


if __name__ == "__main__":
    main()
