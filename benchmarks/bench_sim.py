"""Plans executed on the dynamic arm: scenarios and seeded random tasks × methods in MuJoCo.

Each run is planned twice with the same solver and reference: on the default
(kinematic) plant and on ``MujocoPlant(arm)`` (gravity on, default servo:
PD + velocity feed-forward + gravity compensation + the joints' damping fed forward, 30 Hz, ζ = 1, clamped at
the URDF effort limits; see ``pnskit.sim.servo``). The plant is wrapped in
``pnskit.sim.RecordingPlant`` (``pnskit.sim.compare`` runs both):

* E path err: max ‖E_sim(t) − E_plan(t)‖ [mm], E measured in the simulator
  against E of the kinematic run at the same time;
* E track err: max ‖E − p_d(τ)‖ [mm] against the reference at each run's reference time τ
  (the simulated run's log: E from the measured q; the kinematic run's log);
* saturated: share of control periods in which an actuator was at its effort limit;
* max |τ|/τmax: largest actuator effort over its limit;
* finite: the simulated run stayed finite (no divergence);
* completed: the simulated (and the kinematic) run finished its reference within the
  planner's delay allowance (PNS's envelope may slow the task down);
* plan limit violations: samples of the kinematic plan outside the joint limits (the
  simulated arm stops at a limit: there its servo saturates and E leaves the plan).

Tasks: scenarios (a)–(d) × their methods; ``random`` (0.15 m in 3 s) and
``fast`` (0.3 m in 1 s) straight lines of E from seeded well-conditioned starts.

Run: .venv/bin/python benchmarks/bench_sim.py [SCENARIOS] [METHODS] [N_RANDOM] [N_FAST]
Writes benchmarks/results/bench_sim.{json,md}.
"""

from __future__ import annotations

import inspect
import sys
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from rich.progress import track

import pnskit
from _common import write_results
from pnskit.control import Planner, StraightLine
from pnskit.scenarios import SCENARIOS, TRACKING_GAIN, make_scenario, make_solver

RANDOM_METHODS = ("pinv", "dls", "pns")


@dataclass
class Run:
    """One planning task: a start, a reference of E and a solver factory (a fresh solver per execution)."""

    name: str
    method: str
    q0: np.ndarray
    reference: object
    make_solver: Callable[[], object]


def scenario_runs(arm, scenarios=None, methods=None) -> list[Run]:
    """Scenarios (a)–(d) × their methods."""
    runs = []
    for name in scenarios or SCENARIOS:
        sc = make_scenario(name, arm)
        for method in methods or sc.methods:
            runs.append(Run(name, method, sc.q0, sc.reference,
                            lambda m=method, q=sc.q0: make_solver(m, arm, q)))
    return runs


def random_runs(arm, n: int, seed: int = 0, methods=RANDOM_METHODS, length: float = 0.15,
                duration: float = 3.0, label: str = "random") -> list[Run]:
    """Seeded random tasks: from a well-conditioned start, E moves ``length`` [m] on a straight
    line of random direction in ``duration`` [s] (quintic profile, closed loop, K = TRACKING_GAIN)."""
    rng = np.random.default_rng(seed)
    runs = []
    while len(runs) < n * len(methods):
        q0 = arm.random_configuration(rng)
        s = arm.singular_values(q0)
        margin = np.minimum(q0 - arm.lower, arm.upper - q0) / (arm.upper - arm.lower)
        if s[-1] / s[0] < 0.05 or margin.min() < 0.1:
            continue
        start = arm.placement(q0)
        u = rng.normal(size=3)
        ref = StraightLine(duration=duration, start=start,
                           end=start.translation + length * u / np.linalg.norm(u), gain=TRACKING_GAIN)
        k = len(runs) // len(methods)
        for method in methods:
            runs.append(Run(f"{label}{k}", method, q0, ref, lambda m=method, q=q0: make_solver(m, arm, q)))
    return runs


def execute(arm, run: Run) -> dict:
    """Plan ``run`` kinematically and in MuJoCo (``pnskit.sim.compare``); the row of the table."""
    from pnskit.sim import compare

    c = compare(arm, run.make_solver, run.q0, run.reference)
    m = c.metrics()
    return {
        "task": run.name, "method": run.method,
        "E path err [mm]": f"{1e3 * m['max_path_error']:.3f}",
        "E track err sim [mm]": f"{1e3 * m['sim_tracking_error']:.3f}",
        "E track err plan [mm]": f"{1e3 * m['plan_tracking_error']:.3f}",
        "saturated [%]": f"{100 * m['saturated_share']:.1f}",
        "max |τ|/τmax": f"{m['max_effort_ratio']:.3f}",
        "finite": "yes" if m["finite"] == 1.0 else "no",
        "completed": "yes" if m["sim_completed"] == 1.0 else "no",
        "plan completed": "yes" if m["plan_completed"] == 1.0 else "no",
        "plan limit violations": c.plan.summary(arm)["limit_violations"],
    }


def main(scenarios=None, methods=None, n_random: int = 5, n_fast: int = 3) -> str:
    if "plant" not in inspect.signature(Planner).parameters:
        print("bench_sim: this Planner has no plant= keyword yet; nothing to run")
        return ""
    arm = pnskit.load_arm()
    runs = (scenario_runs(arm, scenarios, methods) + random_runs(arm, n_random)
            + random_runs(arm, n_fast, seed=1, length=0.3, duration=1.0, label="fast"))
    rows = [execute(arm, r) for r in track(runs, description="runs in MuJoCo")]
    cols = list(rows[0])
    md = write_results("bench_sim", rows, "Plans executed in MuJoCo (1 kHz, gravity on, PD+FF+gravity "
                       "compensation at 30 Hz, efforts clamped at the URDF limits)", cols)
    print(md)
    return md


if __name__ == "__main__":
    args = sys.argv[1:]
    main(args[0].split(",") if len(args) > 0 and args[0] else None,
         args[1].split(",") if len(args) > 1 and args[1] else None,
         int(args[2]) if len(args) > 2 else 5,
         int(args[3]) if len(args) > 3 else 3)
