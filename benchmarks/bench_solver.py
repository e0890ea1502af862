"""The solver stack against Pink and against the compiled floor, in one run.

Run: ``.venv/bin/python benchmarks/bench_solver.py [--steps N]``. Prints the tables and
writes ``benchmarks/results/bench_solver.{json,md}``.

Every solver answers the same requests: a random twist of E (‖v‖ ~ 0.1 m/s) at a random
regular configuration of the bundled RTR⁶ arm (σ_min > 0.02). Rows:

* bare PNS (``PNS.paper``: no envelope, no rows) against Pink's ``solve_ik`` without limits
  (FrameTask on E + PostureTask, ProxQP; the same request as a target pose advanced by ẋ·dt;
  its step includes ``configuration.update(q)``, the forward kinematics PNS does inside);
* PNS with avoidance and the safety envelope (``pnskit.PNS(arm, avoid_singularities=True)``,
  ``step(q, ẋ, qdot_prev, dt)``) against Pink with its default limits (configuration and
  velocity);
* a 10 s run at 1 kHz through the Planner (scenario (a)'s line through L2, stretched to 10 s):
  PNS with avoidance and the envelope against the pseudo-inverse;
* the stages of a bare PNS step, each timed alone, and the compiled floor: the Jacobian and
  the 6 × 8 SVD alone (Pinocchio + LAPACK; the compiled kernel when it is there).

Timings are medians of per-call ``perf_counter_ns`` samples (the per-call rows' p99 and max are
printed and kept in the JSON, ``per_call_us``); the machine has 2 cores and other work may run on
it, so compare rows of one run, not runs.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin
import scipy.linalg.lapack as lapack

import pnskit
from _common import call_times_us, write_results
from _common import median_us as _median_us
from pnskit.control import Planner
from pnskit.scenarios import straight_line_through
from pnskit.state import ArmState


def median_us(fn, args_list, repeat: int = 1) -> float:
    """:func:`_common.median_us` after 100 warm-up calls."""
    return _median_us(fn, args_list, repeat, warmup=100)


def percentiles_us(fn, args_list, repeat: int = 1) -> tuple[float, float, float]:
    """``(p50, p99, max)`` wall time per call [µs] of ``fn(*args)`` over ``args_list``, each call timed
    on its own with ``perf_counter_ns`` after 100 warm-up calls (the median is :func:`median_us`'s)."""
    times = call_times_us(fn, args_list, repeat, warmup=100)
    return float(np.median(times)), float(np.percentile(times, 99)), float(times.max())


def requests(arm, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    Q, X = [], []
    while len(Q) < n:
        q = arm.random_configuration(rng)
        s = np.linalg.svd(arm.jacobian(q), compute_uv=False)
        if s[-1] > 0.02:
            Q.append(q)
            X.append(np.r_[rng.normal(size=3) * 0.06, rng.normal(size=3) * 0.1])
    return Q, X


def pink_steppers(arm, Q, X, dt: float = 1e-3):
    import pink
    from pink.tasks import FrameTask, PostureTask

    configuration = pink.Configuration(arm.model, arm.model.createData(), Q[0])
    frame_task = FrameTask(arm.end_frame, position_cost=1.0, orientation_cost=1.0)
    posture = PostureTask(cost=1e-3)
    posture.set_target(0.5 * (arm.lower + arm.upper))
    tasks = [frame_task, posture]
    targets = []
    for q, x in zip(Q, X, strict=True):
        pose = arm.placement(q)
        targets.append(pin.SE3(pin.exp3(x[3:] * dt) @ pose.rotation, pose.translation + x[:3] * dt))
    failures = {"n": 0}

    def free(q, target):
        configuration.update(q)
        frame_task.set_target(target)
        return pink.solve_ik(configuration, tasks, dt, solver="proxqp", limits=[])

    def limited(q, target):
        configuration.update(q)
        frame_task.set_target(target)
        try:
            return pink.solve_ik(configuration, tasks, dt, solver="proxqp")
        except pink.exceptions.NoSolutionFound:
            failures["n"] += 1

    return free, limited, list(zip(Q, targets, strict=True)), failures, pink.__version__


def stage_breakdown(arm, Q, X) -> dict[str, float]:
    """Each stage of a bare PNS step timed alone [µs]."""
    solver = pnskit.pns.PNS.paper(arm)
    fid = arm.frame_id(arm.end_frame)
    states = [ArmState(arm, q, fid) for q in Q]
    for st in states:
        st.jacobian  # noqa: B018 - J computed outside the stages that reuse it
    problems = [solver.build_problem(st, x) for st, x in zip(states, X, strict=True)]
    lw = int(lapack.dgesvd_lwork(8, 6, compute_uv=1, full_matrices=1)[0])
    out = {
        "state + Jacobian (ArmState, Pinocchio)": median_us(
            lambda q: ArmState(arm, q, fid).jacobian, [(q,) for q in Q]),
        "build_problem (stages 1–4)": median_us(solver.build_problem, list(zip(Q, X, strict=True))),
        "solve (stages 5–7, no rows)": median_us(solver.solve, [(p,) for p in problems]),
        "floor: computeFrameJacobian": median_us(
            lambda q: pin.computeFrameJacobian(arm.model, arm.data, q, fid, pin.LOCAL_WORLD_ALIGNED),
            [(q,) for q in Q]),
        "floor: LAPACK dgesvd 6×8": median_us(
            lambda J: lapack.dgesvd(J.T, compute_uv=1, full_matrices=1, lwork=lw), [(st.jacobian,) for st in states]),
    }
    from pnskit import kernel

    chain = kernel.ChainKernel.from_model(arm.model, fid)
    out["floor: compiled Jacobian + SVD (two calls)"] = median_us(
        lambda q: kernel.small_svd(chain.jacobian(q)), [(q,) for q in Q])
    buf = np.empty(kernel.step_layout(arm.nq)["size"][0])
    out["kernel: stages 1–4 in one call (chain_step_into)"] = median_us(
        lambda q, x: kernel.chain_step_into(q, chain.chain, x, 1e-3, kernel.SIGMA_FLOOR, np.empty(0),
                                            np.ones(arm.nq), True, buf), list(zip(Q, X, strict=True)))
    return out


def planner_runs(arm) -> dict[str, float]:
    q_sing = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.4, 1.0, 0.2])
    q0, ref = straight_line_through(arm, q_sing, (0.0, 1.0, 0.0), speed=0.02, duration=10.0)
    out = {}
    for name, solver in (("pseudo-inverse", pnskit.PseudoInverse(arm)),
                         ("PNS + avoidance + envelope", pnskit.PNS(arm, avoid_singularities=True))):
        planner = Planner(arm, solver, rate=1000.0, monitor=None)
        planner.run(q0, ref, duration=0.2)  # warm-up
        t0 = time.perf_counter()
        log = planner.run(q0, ref)
        out[name] = time.perf_counter() - t0
        out[name + " steps"] = len(log)
    return out


def main(steps: int = 3000) -> None:
    arm = pnskit.load_arm()
    Q, X = requests(arm, steps)
    bare = pnskit.pns.PNS.paper(arm)
    safe = pnskit.PNS(arm, avoid_singularities=True)
    dt = 1e-3
    p_bare = percentiles_us(bare.step, list(zip(Q, X, strict=True)))
    # mid-trajectory: the previous command is the paper's solution of the same request
    prev = [bare.step(q, x).qdot for q, x in zip(Q, X, strict=True)]
    p_safe = percentiles_us(lambda q, x, p: safe.step(q, x, qdot_prev=p, dt=dt), list(zip(Q, X, prev, strict=True)))
    free, limited, pink_cases, failures, pink_version = pink_steppers(arm, Q, X, dt)
    n_pink = max(500, steps // 3)
    p_pink = percentiles_us(free, pink_cases[:n_pink])
    p_pink_lim = percentiles_us(limited, pink_cases[:n_pink])
    (t_bare, t_safe, t_pink, t_pink_lim) = (p_bare[0], p_safe[0], p_pink[0], p_pink_lim[0])
    tails = {"bare PNS": p_bare, "PNS + avoidance + envelope": p_safe, "Pink (no limits)": p_pink,
             "Pink (default limits)": p_pink_lim}
    stages = stage_breakdown(arm, Q, X)
    runs = planner_runs(arm)
    floor = stages["floor: computeFrameJacobian"] + stages["floor: LAPACK dgesvd 6×8"]
    floor = min(floor, stages["floor: compiled Jacobian + SVD (two calls)"])
    ratio_run = runs["PNS + avoidance + envelope"] / runs["pseudo-inverse"]
    rows = [
        {"comparison": "bare PNS vs Pink (no limits)", "pnskit [µs]": f"{t_bare:.1f}", "other [µs]": f"{t_pink:.1f}",
         "ratio": f"{t_pink / t_bare:.1f}×", "goal": "≥ 10×", "met": "yes" if t_pink / t_bare >= 10 else "no"},
        {"comparison": "PNS + avoidance + envelope vs Pink (default limits)", "pnskit [µs]": f"{t_safe:.1f}",
         "other [µs]": f"{t_pink_lim:.1f}", "ratio": f"{t_pink_lim / t_safe:.1f}×", "goal": "≥ 10×",
         "met": "yes" if t_pink_lim / t_safe >= 10 else "no"},
        {"comparison": "10 s at 1 kHz: PNS + avoidance + envelope vs pseudo-inverse [s]",
         "pnskit [µs]": f"{runs['PNS + avoidance + envelope']:.3f} s", "other [µs]": f"{runs['pseudo-inverse']:.3f} s",
         "ratio": f"{ratio_run:.2f}×", "goal": "≤ 1.5×", "met": "yes" if ratio_run <= 1.5 else "no"},
        {"comparison": "bare PNS vs the floor (Jacobian + SVD alone)", "pnskit [µs]": f"{t_bare:.1f}",
         "other [µs]": f"{floor:.1f}", "ratio": f"{t_bare / floor:.1f}×", "goal": "—", "met": "—"},
    ]
    md = write_results("bench_solver", rows, "Solver stack: pnskit against Pink and the compiled floor",
                       ["comparison", "pnskit [µs]", "other [µs]", "ratio", "goal", "met"],
                       extra={"stages_us": stages, "runs_s": runs, "pink_version": pink_version,
                              "per_call_us": {k: dict(zip(("p50", "p99", "max"), v, strict=True))
                                              for k, v in tails.items()},
                              "pink_default_limits_failures": failures["n"], "steps": steps})
    stage_rows = [{"stage": k, "median µs": f"{v:.2f}"} for k, v in stages.items()]
    md2 = write_results("bench_solver_stages", stage_rows, "Stages of a bare PNS step (each timed alone)",
                        ["stage", "median µs"])
    print(md)
    print(md2)
    print("per call [µs]:  p50 / p99 / max (one process; the machine is shared: the tails are noisy)")
    for k, (p50, p99, mx) in tails.items():
        print(f"  {k:30s} {p50:8.1f} {p99:8.1f} {mx:9.1f}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=3000)
    main(ap.parse_args().steps)
