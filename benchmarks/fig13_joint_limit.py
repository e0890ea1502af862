"""Figs. 12 and 13 of the paper: the quadratic scaling and a joint driven into its limit.

Run: ``.venv/bin/python benchmarks/fig13_joint_limit.py``. Writes
``benchmarks/results/fig12_scaling.png``, ``fig13_joint_limit.png`` and
``fig13_joint_limit.json`` (the numbers the figure shows).

Scenario: the end point E of the RTR⁶ arm is commanded straight down at
5 cm/s (ẋ = [0, 0, −0.05, 0, 0, 0]) from a regular configuration with the tower
lift TL at 0.2 m. The minimum-norm solution drives TL down at ≈ −0.05 m/s, into
its lower limit (0 m). PNS with :class:`pnskit.JointLimits` (safety zone
0.1 m, condition 8, scaling of Fig. 12) decelerates TL inside the zone; the
other joints take over the task (task error stays at round-off). The planner
integrates with explicit Euler at 100 Hz for 10 s.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from _common import run_metadata
from pnskit import PNS, JointLimits, figures, load_arm
from pnskit.control import Planner

RESULTS = Path(__file__).resolve().parent / "results"
Q0 = np.array([0.2, 0.2, 0.5, 0.3, 0.8, 0.2, 0.6, 0.1])
XDOT = np.array([0.0, 0.0, -0.05, 0.0, 0.0, 0.0])
ZONE = 0.1
RATE = 100.0


def main() -> dict:
    RESULTS.mkdir(parents=True, exist_ok=True)
    arm = load_arm()
    j = arm.joint_index("TL")
    solver = PNS(arm, constraints=[JointLimits(arm, zone=ZONE)])
    log = Planner(arm, solver, rate=RATE, monitor=None).run(Q0, lambda t: XDOT, 10.0)
    t, q, qd, qdd = log.t, log.q[:, j], log.qdot[:, j], log.qddot[:, j]
    lower = float(arm.lower[j])
    figures.scaling_function(zone=ZONE, path=RESULTS / "fig12_scaling.png")
    figures.joint_limit_response(t, q, qd, qdd, ZONE, lower, joint="TL", unit="m",
                                 path=RESULTS / "fig13_joint_limit.png")
    summary = {
        "meta": run_metadata(),
        "joint": "TL",
        "dt_s": 1.0 / RATE,
        "min_q_m": float(q.min()),
        "limit_m": lower,
        "crossed_limit": bool((q < lower).any()),
        "initial_qdot_m_s": float(qd[0]),
        "final_qdot_m_s": float(qd[-1]),
        "max_abs_qddot_m_s2": float(np.abs(qdd).max()),
        "max_step_change_qddot_m_s2": float(np.abs(np.diff(qdd[1:])).max()),
        "max_task_error": float(log.task_error.max()),
        "zone_entry_s": float(t[np.argmax(q < lower + ZONE)]),
    }
    (RESULTS / "fig13_joint_limit.json").write_text(json.dumps(summary, indent=2) + "\n")
    for k, v in summary.items():
        print(f"{k:28s} {v}")
    return summary


if __name__ == "__main__":
    main()
