"""Planning on the map: plan_path against the local planner with PNS, the pseudo-inverse and Pink.

Tasks: the 30 stored *walking tasks* of the bundled arm (``pnskit/data/walking_tasks.json``,
``pnskit.plan.tasks.walking_tasks``, seed 2026): straight lines of E at constant twist for 3 s
(4–10 cm/s, ≤ 0.3 rad/s) along which the pseudo-inverse walks into the singular map
(σ_min/σ_max < 10⁻³), built so that a conditioned joint path for the whole line exists.

Methods, on the same lines from the same start:

* ``plan_path`` — :func:`pnskit.plan.plan_path` (look-ahead over the redundancy, TOPP-RA); its
  planning time is the call's wall time (and CPU time) after one untimed warm-up call;
* ``pns+avoid`` — the local :class:`~pnskit.control.Planner` at 1 kHz with
  ``pnskit.PNS(arm, avoid_singularities=True)`` (path, not clock; feedback K = 50/s);
* ``pinv`` — the Planner with :class:`pnskit.PseudoInverse` (K = 50/s);
* ``pink`` — Pink's ``solve_ik`` (FrameTask, configuration and velocity limits, ProxQP) at 1 kHz,
  the target at the clock time (as in ``bench_envelope.py``).

Per method: success (E within 1 mm of the line at every sample, σ_min/σ_max ≥ 5·10⁻³ all along,
no collision, the whole line done), time (planning, or the local planner's compute time for the
run), max path error (Pinocchio FK against the line at the sample's path time), trajectory
duration, min σ_min/σ_max (numpy SVD), samples in collision (coal). A second table:
:func:`pnskit.plan.plan_motion` on seeded start/goal pairs whose straight joint line crosses the
map (``crossing_pairs``).

Writes ``results/bench_planning.{json,md}`` (date, machine, commit).
Usage: ``python bench_planning.py [--tasks N] [--pairs N] [--skip-local]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import time

import numpy as np
import pinocchio as pin

from _common import write_results

RATIO_MIN, PATH_TOL = 5e-3, 1e-3


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _ratios(arm, Q) -> np.ndarray:
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId("E")
    J = np.array([pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED) for q in Q])
    s = np.linalg.svd(J, compute_uv=False)
    return s[:, -1] / s[:, 0]


def _path_error(arm, Q, ref, tau) -> float:
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId("E")
    worst = 0.0
    for q, t in zip(Q, tau, strict=True):
        pin.framesForwardKinematics(model, data, q)
        worst = max(worst, float(np.linalg.norm(data.oMf[fid].translation - ref.target(float(t))[0])))
    return worst


def _collisions(cm, Q) -> int:
    return sum(cm.in_collision(np.ascontiguousarray(q)) for q in Q)


def _row(arm, cm, ref, Q, tau, done: bool, seconds: float, duration: float, cpu: float | None = None) -> dict:
    r = _ratios(arm, Q[::2])
    err = _path_error(arm, Q[::2], ref, tau[::2])
    hits = _collisions(cm, Q[::5])
    ok = bool(done and err <= PATH_TOL and r.min() >= RATIO_MIN and hits == 0)
    return {"ok": ok, "time": seconds, "cpu": cpu, "error": err, "duration": duration, "ratio": float(r.min()),
            "collisions": hits, "done": bool(done)}


def run_plan_path(arm, cm, task) -> dict:
    from pnskit.plan import PathOptions, plan_path

    ref = task.reference(arm)
    w0, c0 = time.perf_counter(), time.process_time()
    traj = plan_path(arm, task.q0, ref, options=PathOptions(seed=task.index))
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return _row(arm, cm, ref, traj.q, traj.tau, traj.success, wall, traj.duration, cpu)


def run_local(arm, cm, task, method: str) -> dict:
    import pnskit
    from pnskit.control import Planner

    ref = task.reference(arm, gain=50.0)
    solver = pnskit.PNS(arm, avoid_singularities=True) if method == "pns+avoid" else pnskit.PseudoInverse(arm)
    w0 = time.perf_counter()
    log = Planner(arm, solver, monitor=None).run(task.q0, ref)
    wall = time.perf_counter() - w0
    return _row(arm, cm, ref, log.q, log.reference_time, bool(log.completed), wall, float(log.t[-1]))


def run_pink(arm, cm, task) -> dict:
    import pink
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask

    ref = task.reference(arm)
    model = arm.model
    conf = pink.Configuration(model, model.createData(), task.q0.copy())
    frame = FrameTask("E", position_cost=1.0, orientation_cost=1.0)
    limits = [ConfigurationLimit(model), VelocityLimit(model)]
    dt, n = 1e-3, int(round(ref.duration * 1000)) + 1
    Q = np.empty((n, arm.nq))
    w0 = time.perf_counter()
    for k in range(n):
        p, R = ref.target(min((k + 1) * dt, ref.duration))
        frame.set_target(pin.SE3(R, p))
        try:
            v = pink.solve_ik(conf, [frame], dt, solver="proxqp", limits=limits)
        except Exception:  # Pink's NoSolutionFound: hold still (counted as a tracking failure by the error)
            v = np.zeros(arm.nq)
        Q[k] = conf.q
        conf.integrate_inplace(v, dt)
    wall = time.perf_counter() - w0
    return _row(arm, cm, ref, Q, np.arange(n) * dt, True, wall, ref.duration)


def summarise(method: str, rows: list[dict]) -> dict:
    times = [r["time"] for r in rows]
    out = {
        "method": method,
        "success": f"{sum(r['ok'] for r in rows)}/{len(rows)}",
        "time median / max [s]": f"{statistics.median(times):.2f} / {max(times):.2f}",
        "max path error median / worst [mm]": f"{1e3 * statistics.median(r['error'] for r in rows):.3g} / "
                                              f"{1e3 * max(r['error'] for r in rows):.3g}",
        "duration median [s]": f"{statistics.median(r['duration'] for r in rows):.2f}",
        "min σmin/σmax median / worst": f"{statistics.median(r['ratio'] for r in rows):.1e} / "
                                        f"{min(r['ratio'] for r in rows):.1e}",
        "runs with a collision": str(sum(r["collisions"] > 0 for r in rows)),
    }
    if rows[0]["cpu"] is not None:
        cpu = [r["cpu"] for r in rows]
        out["time median / max [s]"] += f" (CPU {statistics.median(cpu):.2f} / {max(cpu):.2f})"
    return out


def motion_rows(arm, n: int) -> list[dict]:
    from pnskit.plan import MotionOptions, plan_motion
    from pnskit.plan.tasks import crossing_pairs

    rows = []
    for i, (qa, qb) in enumerate(crossing_pairs(arm, n, seed=101)):
        w0, c0 = time.perf_counter(), time.process_time()
        traj = plan_motion(arm, qa, qb, options=MotionOptions(seed=i))
        rows.append({"ok": traj.success, "time": time.perf_counter() - w0, "cpu": time.process_time() - c0,
                     "duration": traj.duration, "ratio": float(_ratios(arm, traj.q[::2]).min()),
                     "line_ratio": float(_ratios(arm, qa + np.linspace(0, 1, 200)[:, None] * (qb - qa)).min())})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", type=int, default=30)
    ap.add_argument("--pairs", type=int, default=50)
    ap.add_argument("--skip-local", action="store_true", help="plan_path and plan_motion only")
    args = ap.parse_args()
    from pnskit import load_arm
    from pnskit.collision import CollisionModel
    from pnskit.plan import plan_path
    from pnskit.plan.tasks import load_walking_tasks

    arm = load_arm()
    cm = CollisionModel(arm)
    tasks = load_walking_tasks()[: args.tasks]
    plan_path(arm, tasks[0].q0, tasks[0].reference(arm))  # warm-up: imports (TOPP-RA ~2 s), compiled kernels
    runners = {"plan_path": lambda t: run_plan_path(arm, cm, t)}
    if not args.skip_local:
        runners.update({"pns+avoid": lambda t: run_local(arm, cm, t, "pns+avoid"),
                        "pinv": lambda t: run_local(arm, cm, t, "pinv"), "pink": lambda t: run_pink(arm, cm, t)})
    results = {}
    for method, fn in runners.items():
        results[method] = []
        for k, task in enumerate(tasks):
            results[method].append(fn(task))
            print(f"{method:10s} task {k + 1:2d}/{len(tasks)}: {results[method][-1]}", flush=True)
    rows = [summarise(m, rs) for m, rs in results.items()]
    extra = {"commit": _commit(), "tasks": len(tasks), "raw": results}
    md = write_results("bench_planning", rows, f"Planning a 3 s line of E on the map ({len(tasks)} walking tasks)",
                       list(rows[0]), extra)
    print(md)
    mrows = motion_rows(arm, args.pairs)
    times, cpu = [r["time"] for r in mrows], [r["cpu"] for r in mrows]
    motion = [{"planner": "plan_motion (RRTConnect + TOPP-RA)", "pairs": str(len(mrows)),
               "success": f"{sum(r['ok'] for r in mrows)}/{len(mrows)}",
               "time median / max [s]": f"{statistics.median(times):.2f} / {max(times):.2f} "
                                        f"(CPU {statistics.median(cpu):.2f} / {max(cpu):.2f})",
               "duration median [s]": f"{statistics.median(r['duration'] for r in mrows):.2f}",
               "min σmin/σmax worst (straight line's worst)": f"{min(r['ratio'] for r in mrows if r['ok']):.1e} "
                                                              f"({min(r['line_ratio'] for r in mrows):.1e})"}]
    print(write_results("bench_planning_motion", motion, "plan_motion on start/goal pairs whose straight joint "
                        "line crosses the map", list(motion[0]), {"commit": _commit(), "raw": mrows}))


if __name__ == "__main__":
    main()
