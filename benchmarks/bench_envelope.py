"""The safety envelope on seeded random tasks: pnskit's solvers against the baselines and Pink.

Tasks (seeded): regular starts (σ_min/σ_max > 0.02, 0.1 from every joint limit), constant
twists of E with 4–10 cm/s and up to 0.3 rad/s of rotation, 3 s at 1 kHz — the tasks on which
the pseudo-inverse walks into the singular map (mostly L4). Each task is a
:class:`~pnskit.control.ConstantTwist` reference (closed loop, K = 10 /s), so every method
follows the same path; pnskit's planner slows the reference down when the envelope scales the
task (path, not clock), Pink follows the clock.

Methods: ``pinv`` and ``dls`` (no envelope), ``pns`` (PNS with joint-limit rows, the envelope
on by default), ``pns+avoid`` (plus the singularity layer: force, sphere, conditioning guard),
``pink`` (Pink's ``solve_ik`` with its default limits: configuration and velocity, ProxQP) and
``pink+acc`` (plus Pink's ``AccelerationLimit`` with the same acceleration limits).

Printed and written to ``results/bench_envelope.{md,json}``: runs with an envelope violation
(any step over a speed, acceleration or position limit), the worst ratio to the limits, QP
failures (Pink raising ``NoSolutionFound``; the step then holds q̇ = 0), the smallest
σ_min/σ_max, the end-point path error ‖p_E − p_target‖ when the run ends, time spent scaled
and µs per step.

Usage: ``python bench_envelope.py [--tasks N] [--duration T] [--workers W]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import date
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from _common import run_metadata

RESULTS = Path(__file__).parent / "results"
METHODS = ("pinv", "dls", "pns", "pns+avoid", "pink", "pink+acc")


def make_tasks(n: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    from pnskit import load_arm

    arm = load_arm()
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q0 = rng.uniform(arm.lower + 0.1, arm.upper - 0.1)
        s = arm.singular_values(q0)
        if s[-1] / s[0] < 0.02:
            continue
        v = rng.normal(size=3)
        v *= rng.uniform(0.04, 0.10) / np.linalg.norm(v)
        w = rng.normal(size=3)
        w *= rng.uniform(0.0, 0.3) / np.linalg.norm(w)
        out.append((q0, np.r_[v, w]))
    return out


def _metrics(arm, t, q, qdot, dt, target_end, position_end, sigma, us, failures=0, scaled=0.0):
    v, a = arm.velocity_limit, arm.acceleration_limit
    qdd = np.diff(np.vstack([np.zeros(arm.nq), qdot]), axis=0) / dt
    speed = np.abs(qdot) / v
    acc = np.abs(qdd) / a
    q_next = q + dt * qdot
    pos = np.maximum(q_next - arm.upper, arm.lower - q_next).max(axis=1)
    over = (speed > 1 + 1e-9).any(axis=1) | (acc > 1 + 1e-6).any(axis=1) | (pos > 1e-9)
    return {
        "violating_steps": int(over.sum()),
        "max_speed_ratio": float(speed.max()),
        "max_acc_ratio": float(acc.max()),
        "qp_failures": int(failures),
        "min_sigma_ratio": float(sigma.min()),
        "end_error": float(np.linalg.norm(position_end - target_end)),
        "time_scaled": float(scaled),
        "us_per_step": us,
        "steps": int(len(t)),
    }


def run_pnskit(method: str, q0, twist, duration: float, rate: float) -> dict:
    import pnskit
    from pnskit import PNS, JointLimits, load_arm
    from pnskit.control import ConstantTwist, Planner

    arm = load_arm()
    dt = 1.0 / rate
    ref = ConstantTwist(duration=duration, gain=10.0, start=arm.placement(q0), twist_value=twist)
    if method == "pinv":
        solver = pnskit.PseudoInverse(arm)
    elif method == "dls":
        solver = pnskit.DampedLeastSquares(arm)
    elif method == "pns":
        solver = PNS(arm, constraints=[JointLimits(arm, zone=0.1)])
    else:
        solver = PNS(arm, constraints=[JointLimits(arm, zone=0.1)], avoid_singularities=True)
    t0 = time.perf_counter()
    log = Planner(arm, solver, rate=rate, monitor=None).run(q0, ref)
    us = (time.perf_counter() - t0) / len(log) * 1e6
    target_end = ref.target(duration)[0]
    position_end = arm.position(log.q[-1] + dt * log.qdot[-1])
    return _metrics(arm, log.t, log.q, log.qdot, dt, target_end, position_end, log.sigma_ratio, us,
                    scaled=log.summary(arm)["time_scaled_s"])


def run_pink(method: str, q0, twist, duration: float, rate: float) -> dict:
    import pink
    import pinocchio as pin
    from pink.limits import AccelerationLimit, ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask

    from pnskit import load_arm

    arm = load_arm()
    model = arm.model
    data = model.createData()
    dt = 1.0 / rate
    ref_p0, ref_R0 = arm.placement(q0).translation, arm.placement(q0).rotation
    v, w = twist[:3], twist[3:]
    conf = pink.Configuration(model, data, q0.copy())
    task = FrameTask("E", position_cost=1.0, orientation_cost=1.0)
    limits = [ConfigurationLimit(model), VelocityLimit(model)]
    acc_limit = None
    if method == "pink+acc":
        acc_limit = AccelerationLimit(model, arm.acceleration_limit)
        limits.append(acc_limit)
    n = int(round(duration * rate)) + 1
    Q = np.empty((n, arm.nq))
    QD = np.empty((n, arm.nq))
    SIG = np.empty(n)
    failures = 0
    vprev = np.zeros(arm.nq)
    t0 = time.perf_counter()
    for k in range(n):
        tk = min((k + 1) * dt, duration)
        task.set_target(pin.SE3(pin.exp3(w * tk) @ ref_R0, ref_p0 + v * tk))
        if acc_limit is not None:
            acc_limit.set_last_integration(vprev, dt)
        try:
            vel = solve_ik_safe(pink, conf, task, dt, limits)
        except Exception:  # Pink's NoSolutionFound (and ProxQP errors): hold still, count it
            vel = np.zeros(arm.nq)
            failures += 1
        Q[k] = conf.q
        QD[k] = vel
        s = np.linalg.svd(arm.jacobian(conf.q), compute_uv=False)
        SIG[k] = s[-1] / s[0]
        conf.integrate_inplace(vel, dt)
        vprev = vel
    us = (time.perf_counter() - t0) / n * 1e6
    return _metrics(arm, np.arange(n) * dt, Q, QD, dt, ref_p0 + v * duration, arm.position(conf.q), SIG, us,
                    failures=failures)


def solve_ik_safe(pink, conf, task, dt, limits):
    return pink.solve_ik(conf, [task], dt, solver="proxqp", limits=limits)


def one(args):
    method, i, q0, twist, duration, rate = args
    fn = run_pink if method.startswith("pink") else run_pnskit
    return method, i, fn(method, q0, twist, duration, rate)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", type=int, default=100)
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    tasks = make_tasks(args.tasks)
    jobs = [(m, i, q0, tw, args.duration, args.rate) for m in METHODS for i, (q0, tw) in enumerate(tasks)]
    started = time.perf_counter()
    results: dict[str, list[dict]] = {m: [] for m in METHODS}
    try:
        from rich.progress import track
    except ImportError:  # pragma: no cover
        def track(x, **_):
            return x
    with Pool(args.workers) as pool:
        for method, _, r in track(pool.imap_unordered(one, jobs), total=len(jobs), description="runs"):
            results[method].append(r)
    rows = []
    for m in METHODS:
        rs = results[m]
        rows.append({
            "method": m,
            "runs with a violation": f"{sum(r['violating_steps'] > 0 for r in rs)}/{len(rs)}",
            "worst |q̇|/v": f"{max(r['max_speed_ratio'] for r in rs):.3g}",
            "worst |q̈|/a": f"{max(r['max_acc_ratio'] for r in rs):.3g}",
            "QP failures (runs)": f"{sum(r['qp_failures'] for r in rs)} ({sum(r['qp_failures'] > 0 for r in rs)})",
            "min σmin/σmax (median)": f"{np.median([r['min_sigma_ratio'] for r in rs]):.2e}",
            "min σmin/σmax (worst)": f"{min(r['min_sigma_ratio'] for r in rs):.2e}",
            "end error median / max [mm]": f"{1e3 * np.median([r['end_error'] for r in rs]):.2f} / "
                                           f"{1e3 * max(r['end_error'] for r in rs):.1f}",
            "time scaled (median) [s]": f"{np.median([r['time_scaled'] for r in rs]):.2f}",
            "µs/step (median)": f"{np.median([r['us_per_step'] for r in rs]):.0f}",
        })
    head = list(rows[0])
    md = [f"Measured {date.today().isoformat()} on {platform.machine()} ({platform.processor() or 'cpu'}), "
          f"Python {platform.python_version()}, {args.tasks} tasks × {args.duration:g} s at {args.rate:g} Hz, "
          f"{args.workers} processes, {time.perf_counter() - started:.0f} s in all.", "",
          "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    md += ["| " + " | ".join(r[h] for h in head) + " |" for r in rows]
    text = "\n".join(md)
    print(text)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_envelope.md").write_text(text + "\n")
    meta = run_metadata(seconds=round(time.perf_counter() - started))
    (RESULTS / "bench_envelope.json").write_text(json.dumps({"meta": meta, "args": vars(args), "results": results},
                                                            indent=1))


if __name__ == "__main__":
    main()
