"""Planner speed: a 10 s trajectory at 1 kHz (10,001 steps), with a per-step breakdown.

Goal (planner issue): ≤ 1 s for the whole run on this machine. The run is
scenario (a)'s line through L2, stretched to 10 s, with each method; the
breakdown times the parts of one step separately at a fixed configuration.
Run: .venv/bin/python benchmarks/bench_planner.py
Writes benchmarks/results/bench_planner.{json,md}.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

import pnskit
from _common import median_time, write_results
from pnskit.control import Planner
from pnskit.scenarios import make_solver, straight_line_through


def main() -> None:
    arm = pnskit.load_arm()
    q_sing = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.4, 1.0, 0.2])
    q0, ref = straight_line_through(arm, q_sing, (0.0, 1.0, 0.0), speed=0.02, duration=10.0)
    rows = []
    for method in ("pinv", "dls", "gp", "pns", "pns+force", "pns+sphere"):
        solver = make_solver(method, arm, q0)
        for monitor in ("default", None):
            planner = Planner(arm, solver, rate=1000.0, monitor=monitor)
            planner.run(q0, ref, duration=0.2)  # warm-up
            t0 = time.perf_counter()
            log = planner.run(q0, ref)
            wall = time.perf_counter() - t0
            rows.append({
                "method": method,
                "logged distance": "yes" if monitor else "no",
                "steps": len(log),
                "wall time [s]": f"{wall:.3f}",
                "µs/step": f"{wall / len(log) * 1e6:.1f}",
                "max task err": f"{log.task_error.max():.1e}",
            })
            print(rows[-1])

    # breakdown of one step at a regular configuration
    q = q0.copy()
    fid = arm.frame_id("E")
    xdot = ref.twist(0.0)
    parts = {}
    parts["Jacobian (pin.computeFrameJacobian)"] = median_time(lambda: arm.frame_jacobian(q, fid))
    J = arm.frame_jacobian(q, fid)
    from scipy.linalg import lapack

    parts["full SVD of J (LAPACK dgesvd, as PNS calls it)"] = median_time(
        lambda: lapack.dgesvd(J.T, compute_uv=1, full_matrices=1))
    parts["forward kinematics for the reference"] = median_time(
        lambda: pin.framesForwardKinematics(arm.model, arm.data, q))
    parts["reference twist"] = median_time(lambda: ref.twist(0.5))
    M = arm.placement(q)
    ref.gain = 100.0
    parts["closed-loop command (twist + K·pose error)"] = median_time(
        lambda: ref.command_at(0.5, M.translation, M.rotation))
    ref.gain = 0.0
    from pnskit.avoidance.distance import SingularityDistance

    sd = SingularityDistance()
    q_zone = q_sing + np.array([0, 0, 0.05, 0.05, 0.05, 0, 0, 0])  # inside L2's safety sphere
    parts["distance to the map, one q inside a safety zone"] = median_time(
        lambda: sd(q_zone + 1e-9 * np.random.rand(8)), repeat=500)
    Q = arm.random_configuration(0, 10_000)
    t0 = time.perf_counter()
    sd.nearest_batch(Q)
    parts["logged distance, batched, per configuration"] = (time.perf_counter() - t0) / len(Q)
    # q is perturbed by 1e-9 rad per call (≈3 µs of the figure) so no per-q cache is hit
    rng = np.random.default_rng(1)
    for method in ("pns", "pns+force", "pns+sphere"):
        solver = make_solver(method, arm, q0)
        for where, qq in (("at q0 (outside the zones)", q), ("inside L2's safety sphere", q_zone)):
            parts[f"{method}: solver.step {where}"] = median_time(
                lambda solver=solver, qq=qq: solver.step(qq + 1e-9 * rng.random(8), xdot), repeat=1000)
    brk = [{"part": k, "median µs": f"{v * 1e6:.1f}"} for k, v in parts.items()]
    md = write_results("bench_planner", rows, "Planner: 10 s at 1 kHz", list(rows[0]))
    md2 = write_results("bench_planner_breakdown", brk, "Planner: per-step breakdown", ["part", "median µs"])
    print(md)
    print(md2)


if __name__ == "__main__":
    main()
