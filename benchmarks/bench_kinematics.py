"""Median time per call of Arm.jacobian / Arm.singular_values next to raw Pinocchio.

Run: .venv/bin/python benchmarks/bench_kinematics.py
Writes benchmarks/results/bench_kinematics.{json,md}.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import pnskit
from _common import median_time, write_results


def main() -> None:
    arm = pnskit.load_arm()
    q = arm.random_configuration(0)
    fid = arm.frame_id("E")
    model, data = arm.model, arm.model.createData()
    ref = pin.LOCAL_WORLD_ALIGNED
    cases = {
        "pin.computeFrameJacobian (raw)": lambda: pin.computeFrameJacobian(model, data, q, fid, ref),
        "Arm.jacobian(q, 'E')": lambda: arm.jacobian(q, "E"),
        "Arm.frame_jacobian (hot path)": lambda: arm.frame_jacobian(q, fid),
        "np.linalg.svd(J) (values only, raw)": lambda: np.linalg.svd(
            pin.computeFrameJacobian(model, data, q, fid, ref), compute_uv=False),
        "Arm.singular_values(q)": lambda: arm.singular_values(q),
        "Arm.manipulability(q)": lambda: arm.manipulability(q),
    }
    raw = None
    rows = []
    for name, fn in cases.items():
        t = median_time(fn, repeat=20000, warmup=2000, batch=50)
        raw = raw or t
        rows.append({"call": name, "median µs": f"{t * 1e6:.2f}", "× raw Jacobian": f"{t / raw:.2f}"})
    md = write_results("bench_kinematics", rows, "Kinematics: median time per call",
                       ["call", "median µs", "× raw Jacobian"])
    print(md)


if __name__ == "__main__":
    main()
