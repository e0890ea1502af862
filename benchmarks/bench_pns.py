"""Benchmark: median time per inverse-kinematics step, PNS vs baselines vs Pink.

Run: ``.venv/bin/python benchmarks/bench_pns.py [--steps N]``. Prints a table and
writes ``benchmarks/results/bench_pns.json`` and ``bench_pns.md``.

Every solver answers the same request (a random twist of E at a random regular
configuration of the bundled RTR⁶ arm); each call is timed on its own with
``time.perf_counter_ns`` and the median over all calls is reported.

* PNS with 0, 1 and 2 active constraint rows (the rows come from a constraint
  returning fixed random rows, so the count is exact), with B = I and with
  B ≠ I plus a preference z_r, and with the joint-limit constraint evaluated
  but inactive;
* pseudo-inverse, damped least squares, gradient projection (eq. 5) with the
  same posture preference (ConfigurationControl);
* Pink ``solve_ik`` with a FrameTask on E and a PostureTask, solver
  ``"proxqp"``, no limits (``limits=[]``, like PNS's default); the request is
  the same twist, as a target pose of E advanced by ``ẋ·dt``; its step is
  ``configuration.update(q)`` (forward kinematics and Jacobians, which PNS does
  inside its step) + ``set_target`` + ``solve_ik``. A second row uses Pink's
  default limits (configuration and velocity limits of the model); the ratio
  column and the goal use the first, limit-free (cheaper, like-for-like) one.

The breakdown times the pieces of a PNS step in isolation: Jacobian
(Pinocchio), SVD (LAPACK dgesvd), QP (ProxQP update + solve for 1 and 2 rows;
closed form for 0) and the rest ("glue": validation, eq. 13, products,
result object).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import proxsuite
import scipy.linalg.lapack as lapack

from _common import median_us, run_metadata
from pnskit import (
    PNS,
    ConfigurationControl,
    DampedLeastSquares,
    GradientProjection,
    JointLimits,
    PseudoInverse,
    load_arm,
)
from pnskit.pns import ConstraintRows

RESULTS = Path(__file__).resolve().parent / "results"
#: The standing speed goal against Pink without limits (the same as bench_solver.py's).
GOAL_SPEEDUP_VS_PINK = 10.0


class FixedRows:
    """Constraint that always proposes the same k rows (to control the active count)."""

    def __init__(self, A: np.ndarray, b: np.ndarray) -> None:
        self.name = f"fixed{len(b)}"
        self._rows = ConstraintRows(A, b, np.arange(len(b), 0, -1.0), tuple(f"r{i}" for i in range(len(b))))

    def rows(self, q, qdot_unconstrained):
        return self._rows


def main(steps: int = 3000) -> dict:
    arm = load_arm()
    rng = np.random.default_rng(0)
    Q = []
    while len(Q) < steps:
        q = arm.random_configuration(rng)
        if np.linalg.svd(arm.jacobian(q), compute_uv=False)[-1] > 0.02:
            Q.append(q)
    X = [rng.normal(size=6) * 0.2 for _ in range(steps)]
    Z = [rng.normal(size=arm.nq) for _ in range(steps)]
    cases = list(zip(Q, X, strict=True))
    A2 = rng.normal(size=(2, arm.nq))
    b2 = rng.normal(size=2) * 0.1
    cc = ConfigurationControl(arm, q_pref=0.5 * (arm.lower + arm.upper), gain=1.0)
    w = np.linspace(0.5, 2.0, arm.nq)

    pns0 = PNS(arm)
    pns1 = PNS(arm, constraints=[FixedRows(A2[:1], b2[:1])])
    pns2 = PNS(arm, constraints=[FixedRows(A2, b2)])
    pns_w = PNS(arm, weights=w)
    pns_jl = PNS(arm, constraints=[JointLimits(arm, zone=0.05)], preferences=[cc])
    assert len(pns1.step(*cases[0]).active_constraints) == 1
    assert len(pns2.step(*cases[0]).active_constraints) == 2
    rows = {}
    rows["PNS, 0 rows (B = I, min norm)"] = median_us(pns0.step, cases)
    rows["PNS, 1 active row"] = median_us(pns1.step, cases)
    rows["PNS, 2 active rows"] = median_us(pns2.step, cases)
    rows["PNS, 0 rows, B ≠ I, z_r given"] = median_us(
        pns_w.step, [(q, x, z) for (q, x), z in zip(cases, Z, strict=True)])
    rows["PNS + ConfigurationControl + JointLimits (rows inactive)"] = median_us(
        pns_jl.step, [c for c in cases if not pns_jl.step(*c).active_constraints][: steps // 2]
    )
    # Along a trajectory (Fig. 13 scenario: TL decelerated by one joint-limit row),
    # where consecutive QPs are similar and the warm start pays off.
    traj_solver = PNS(arm, constraints=[JointLimits(arm, zone=0.1)])
    qt = np.array([0.2, 0.2, 0.5, 0.3, 0.8, 0.2, 0.6, 0.1])
    x_down = np.array([0.0, 0.0, -0.05, 0.0, 0.0, 0.0])
    traj = []
    for _ in range(1000):
        r = traj_solver.step(qt, x_down)
        if r.active_constraints:
            traj.append((qt.copy(), x_down))
        qt = qt + 0.01 * r.qdot
    rows["PNS, 1 active row along the Fig. 13 trajectory (warm start)"] = median_us(traj_solver.step, traj)
    rows["pseudo-inverse"] = median_us(PseudoInverse(arm).step, cases)
    rows["damped least squares"] = median_us(DampedLeastSquares(arm).step, cases)
    rows["gradient projection (eq. 5)"] = median_us(GradientProjection(arm, preferences=[cc]).step, cases)

    # Pink: FrameTask on E + PostureTask, proxqp.
    pink_info: dict = {}
    try:
        import pink
        import pinocchio as pin
        from pink.tasks import FrameTask, PostureTask

        model = arm.model
        data = model.createData()
        configuration = pink.Configuration(model, data, Q[0])
        frame_task = FrameTask("E", position_cost=1.0, orientation_cost=1.0)
        posture = PostureTask(cost=1e-3)
        posture.set_target(0.5 * (arm.lower + arm.upper))
        tasks = [frame_task, posture]
        dt = 0.01
        # The same request as for PNS: the pose of E advanced by ẋ·dt (computed outside the timing).
        targets = []
        for q, x in cases:
            pose = arm.placement(q, "E")
            targets.append(pin.SE3(pin.exp3(x[3:] * dt) @ pose.rotation, pose.translation + x[:3] * dt))

        def pink_step(q, target):
            configuration.update(q)
            frame_task.set_target(target)
            return pink.solve_ik(configuration, tasks, dt, solver="proxqp", limits=[])

        n_pink = max(500, steps // 3)
        pink_cases = [(q, T) for (q, _), T in zip(cases[:n_pink], targets[:n_pink], strict=True)]
        rows["Pink solve_ik (FrameTask E + PostureTask, proxqp)"] = median_us(pink_step, pink_cases)
        failures = 0

        def pink_step_default_limits(q, target):
            nonlocal failures
            configuration.update(q)
            frame_task.set_target(target)
            try:
                return pink.solve_ik(configuration, tasks, dt, solver="proxqp")
            except pink.exceptions.NoSolutionFound:
                failures += 1

        rows["Pink solve_ik, default limits (configuration + velocity)"] = median_us(
            pink_step_default_limits, pink_cases
        )
        pink_info["pink_default_limits_failures"] = failures
        pink_info["pink_version"] = pink.__version__
    except Exception as exc:  # pragma: no cover - Pink missing
        pink_info = {"pink_error": repr(exc)}

    # Breakdown of a PNS step.
    fid = arm.frame_id("E")
    Js = [arm.frame_jacobian(q, fid) for q in Q]
    lw = int(lapack.dgesvd_lwork(6, arm.nq, compute_uv=1, full_matrices=1)[0])
    t_jac = median_us(arm.frame_jacobian, [(q, fid) for q in Q])
    t_svd = median_us(lambda J: lapack.dgesvd(J, compute_uv=1, full_matrices=1, lwork=lw), [(J,) for J in Js])
    breakdown = {
        "jacobian (pinocchio computeFrameJacobian)": t_jac,
        "SVD (LAPACK dgesvd, 6x8 full)": t_svd,
    }
    # The QP share inside real steps: time the solver's own step QP (pnskit.pns.step_qp) during a
    # run of PNS with 1 row (the paper's step: its inequality rows go to the step QP when violated).
    inner: list[int] = []
    raw_solve = pns1.step_qp.solve

    def timed_solve(*a, **kw):
        t0 = time.perf_counter_ns()
        out = raw_solve(*a, **kw)
        inner.append(time.perf_counter_ns() - t0)
        return out

    pns1.step_qp.solve = timed_solve
    for c in cases[:1000]:
        pns1.step(*c)
    pns1.step_qp.solve = raw_solve
    t_qp_in_step = float(np.median(inner) / 1e3) if inner else 0.0  # equality rows: eq. (7)'s closed form
    if inner:
        breakdown["step QP, inside PNS steps with 1 row (StepQP.solve)"] = t_qp_in_step
    breakdown["glue, 0 rows (= total − jacobian − SVD)"] = rows["PNS, 0 rows (B = I, min norm)"] - t_jac - t_svd
    breakdown["glue, 1 row (= total − jacobian − SVD − QP inside steps)"] = (
        rows["PNS, 1 active row"] - t_jac - t_svd - t_qp_in_step
    )

    pink_us = rows.get("Pink solve_ik (FrameTask E + PostureTask, proxqp)")
    pns_us = rows["PNS, 0 rows (B = I, min norm)"]
    out = {
        "median_us_per_step": rows,
        "breakdown_us": breakdown,
        "speedup_vs_pink": {k: pink_us / v for k, v in rows.items() if pink_us and not k.startswith("Pink")},
        "goal": {"pns_step_us_max": 30.0, "speedup_vs_pink_min": GOAL_SPEEDUP_VS_PINK,
                 "pns_0_rows_us": pns_us, "met_30us": pns_us <= 30.0,
                 "met_speedup": bool(pink_us and pink_us / pns_us >= GOAL_SPEEDUP_VS_PINK)},
        "steps": steps,
        "meta": run_metadata(),
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                    "numpy": np.__version__, "proxsuite": proxsuite.__version__, **pink_info},
    }
    return out


def write(out: dict) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "bench_pns.json").write_text(json.dumps(out, indent=2, ensure_ascii=False) + "\n")
    pink_us = out["median_us_per_step"].get("Pink solve_ik (FrameTask E + PostureTask, proxqp)")
    lines = ["| solver | median µs / step | Pink / this |", "|---|---:|---:|"]
    for k, v in out["median_us_per_step"].items():
        ratio = f"{pink_us / v:.1f}×" if pink_us else "–"
        lines.append(f"| {k} | {v:.1f} | {ratio} |")
    lines += ["", "| PNS step part | median µs |", "|---|---:|"]
    lines += [f"| {k} | {v:.1f} |" for k, v in out["breakdown_us"].items()]
    g = out["goal"]
    lines += ["", f"Goal: PNS ≤ 30 µs → {g['pns_0_rows_us']:.1f} µs ({'met' if g['met_30us'] else 'NOT met'}); "
              f"≥ {g['speedup_vs_pink_min']:g}× faster than Pink → {'met' if g['met_speedup'] else 'NOT met'}. "
              f"{out['steps']} steps, "
              f"Python {out['machine']['python']}, numpy {out['machine']['numpy']}, "
              f"proxsuite {out['machine']['proxsuite']}."]
    text = "\n".join(lines) + "\n"
    (RESULTS / "bench_pns.md").write_text(text)
    print(text)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    write(main(parser.parse_args().steps))
