"""Real-time cost of a control step near the singular map: percentiles per step, against Pink.

Tasks (seeded, :func:`pnskit.control.tasks.approach_tasks`): E follows the motion of a straight
joint line through a singular point of the arm's map, starting ≥ d_safe = 0.3 rad away — the
steps where the singularity layer works hardest. Per arm, the same tasks run through

* ``pnskit``: ``pnskit.Planner`` at 1 kHz with ``pnskit.PNS(arm, avoid_singularities=True)``
  (the default envelope, the braking-aware sphere with its speed cap, the conditioning guard);
* ``pink``: Pink's ``solve_ik`` on the same URDF with its configuration, velocity and
  acceleration limits (ProxQP), tracking the same reference pose at the clock's time;
* ``mink``: its ``solve_ik`` (DAQP) with its configuration and velocity limits (it has no
  acceleration limit) on the arm's MuJoCo model (pnskit.sim's URDF import, a site at the end
  frame), tracking the same reference pose; skipped when mink is not installed (``make test``
  installs it with the dev extra).

A step's cost is the wall time from one control tick to the next (reference, kinematics, the
solver, logging/integration: the whole loop body), measured with ``perf_counter_ns``; the first
50 ticks of every run are left out (imports, first calls). Beside it the same interval in the
thread's CPU time (``thread_time_ns``), for every method alike: on a shared machine the wall
clock's tail is mostly the scheduler's (a preempted tick waits a time slice, ~4 ms), the CPU time's
is the step's own. Reported per arm and method: p50,
p90, p99 and max [µs] over all ticks of all tasks, and the pnskit/Pink ratios the issue asks for
(p99 ≤ Pink's median, max ≤ 5× Pink's median). Also: the smallest distance to the map and
σ_min/σ_max along the pnskit runs (numpy's SVD of Pinocchio's J), as a check that the runs were
the hard ones. Results: ``results/bench_realtime.{json,md}``.

Usage: ``.venv/bin/python benchmarks/bench_realtime.py [--tasks 4] [--arms rtr6,panda,xarm7]``.
Run it on a quiet machine: the percentiles are wall-clock.
"""

from __future__ import annotations

import argparse
import subprocess
import time
from pathlib import Path

import numpy as np

from _common import write_results

WARMUP_TICKS = 50


class TickClock:
    """A solver proxy that records the wall time of every tick (from one step call to the next)."""

    def __init__(self, solver) -> None:
        self.solver = solver
        self.frame = solver.frame
        self.name = getattr(solver, "name", type(solver).__name__)
        self.stamps: list[int] = []
        self.cpu: list[int] = []
        self.path_ticks = 0
        self._declined = False  # the last path_step declined: the step that follows is the same tick

    def build_problem(self, *a, **k):  # the planner shares its ArmState with solvers that have this
        return self.solver.build_problem(*a, **k)

    def _stamp(self) -> None:
        self.stamps.append(time.perf_counter_ns())
        self.cpu.append(time.thread_time_ns())

    def path_step(self, state, path, sample, qdot_prev, dt, scale_max):
        # the one-call tick of a joint path (PNS.path_step), as the Planner calls it on the bare solver
        self._stamp()
        res = self.solver.path_step(state, path, sample, qdot_prev, dt, scale_max)
        self._declined = res is None
        self.path_ticks += res is not None
        return res

    def step(self, q, xdot, qdot_prev=None, dt=None, qdot_ref=None, qdot_correction=None, scale_max=1.0):
        # the Planner passes the reference's joint path and preview to a step that takes them
        if not self._declined:
            self._stamp()
        self._declined = False
        return self.solver.step(q, xdot, qdot_prev=qdot_prev, dt=dt, qdot_ref=qdot_ref,
                                qdot_correction=qdot_correction, scale_max=scale_max)

    def ticks_us(self) -> np.ndarray:
        return np.diff(np.array(self.stamps, dtype=np.int64))[WARMUP_TICKS:] / 1e3

    def cpu_us(self) -> np.ndarray:
        return np.diff(np.array(self.cpu, dtype=np.int64))[WARMUP_TICKS:] / 1e3


def load(name: str):
    import pnskit

    return pnskit.load_arm() if name == "rtr6" else pnskit.load_robot(name)


def run_pnskit(arm, task, rate: float):
    import pnskit
    from pnskit.control import Planner

    clock = TickClock(pnskit.PNS(arm, avoid_singularities=True))
    log = Planner(arm, clock, rate=rate, monitor=None).run(task.q_start, task.reference(arm))
    if not clock.path_ticks:
        raise RuntimeError("the Planner never called the one-call tick (PNS.path_step): the benchmark would time "
                           "the two-call tick users do not run")
    return (clock.ticks_us(), clock.cpu_us()), log


def run_pink(arm, task, rate: float) -> tuple[np.ndarray, np.ndarray]:
    import pink
    from pink.limits import AccelerationLimit, ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask

    model = arm.model
    conf = pink.Configuration(model, model.createData(), task.q_start.copy())
    ftask = FrameTask(arm.end_frame, position_cost=1.0, orientation_cost=1.0)
    acc = AccelerationLimit(model, arm.acceleration_limit)
    limits = [ConfigurationLimit(model), VelocityLimit(model), acc]
    ref = task.reference(arm)
    dt = 1.0 / rate
    n = int(round(ref.duration * rate)) + 1
    stamps = np.empty(n + 1, dtype=np.int64)
    cpu = np.empty(n + 1, dtype=np.int64)
    vprev = np.zeros(arm.nq)
    for k in range(n):
        stamps[k] = time.perf_counter_ns()
        cpu[k] = time.thread_time_ns()
        ftask.set_target(ref.pose(min((k + 1) * dt, ref.duration)))
        acc.set_last_integration(vprev, dt)
        try:
            vel = pink.solve_ik(conf, [ftask], dt, solver="proxqp", limits=limits)
        except Exception:  # NoSolutionFound: hold still (counted by bench_envelope, not here)
            vel = np.zeros(arm.nq)
        conf.integrate_inplace(vel, dt)
        vprev = vel
    stamps[n] = time.perf_counter_ns()
    cpu[n] = time.thread_time_ns()
    return np.diff(stamps)[WARMUP_TICKS:] / 1e3, np.diff(cpu)[WARMUP_TICKS:] / 1e3


def mink_model(arm):
    """The arm's MuJoCo model (pnskit.sim's URDF import, no gravity) with a site at the end frame."""
    import mujoco

    from pnskit.sim import SimModel

    sim = SimModel(arm, gravity=False, gravity_compensation=False)
    body, M = sim._frame(None)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(M.rotation).ravel())
    sim.spec.body(sim.model.body(body).name).add_site(name="pnskit_end", pos=M.translation.copy(), quat=quat)
    return sim.spec.compile(), sim.qpos_adr


def run_mink(arm, task, rate: float) -> tuple[np.ndarray, np.ndarray] | None:
    """mink's ``solve_ik`` (DAQP, the solver its examples use) with its configuration and velocity
    limits (mink has no acceleration limit), tracking the same reference pose at the clock's time."""
    try:
        import mink
    except ImportError:
        return None
    model, adr = mink_model(arm)
    conf = mink.Configuration(model)
    q0 = conf.q.copy()
    q0[adr] = task.q_start
    conf.update(q0)
    ftask = mink.FrameTask("pnskit_end", "site", position_cost=1.0, orientation_cost=1.0)
    limits = [mink.ConfigurationLimit(model),
              mink.VelocityLimit(model, dict(zip(arm.joint_names, arm.velocity_limit, strict=True)))]
    ref = task.reference(arm)
    dt = 1.0 / rate
    n = int(round(ref.duration * rate)) + 1
    stamps = np.empty(n + 1, dtype=np.int64)
    cpu = np.empty(n + 1, dtype=np.int64)
    for k in range(n):
        stamps[k] = time.perf_counter_ns()
        cpu[k] = time.thread_time_ns()
        M = ref.pose(min((k + 1) * dt, ref.duration))
        ftask.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(M.rotation), M.translation))
        try:
            vel = mink.solve_ik(conf, [ftask], dt, solver="daqp", limits=limits)
        except Exception:  # no solution: hold still
            vel = np.zeros(model.nv)
        conf.integrate_inplace(vel, dt)
    stamps[n] = time.perf_counter_ns()
    cpu[n] = time.thread_time_ns()
    return np.diff(stamps)[WARMUP_TICKS:] / 1e3, np.diff(cpu)[WARMUP_TICKS:] / 1e3


def percentiles(t: np.ndarray, cpu: np.ndarray) -> dict:
    return {"p50": float(np.percentile(t, 50)), "p90": float(np.percentile(t, 90)),
            "p99": float(np.percentile(t, 99)), "max": float(t.max()), "ticks": int(t.size),
            "cpu_p50": float(np.percentile(cpu, 50)), "cpu_p99": float(np.percentile(cpu, 99)),
            "cpu_max": float(cpu.max())}


def conditioning(arm, log) -> tuple[float, float]:
    import pinocchio as pin

    from pnskit.avoidance.defaults import map_for_arm
    from pnskit.avoidance.distance import SingularityDistance

    fid = arm.frame_id(arm.end_frame)
    data = arm.model.createData()
    r = np.inf
    for q in log.q[::5]:
        s = np.linalg.svd(pin.computeFrameJacobian(arm.model, data, q, fid, pin.LOCAL_WORLD_ALIGNED), compute_uv=False)
        r = min(r, float(s[-1] / s[0]))
    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    d = float(np.min(sd.nearest_batch(log.q[::5])[1]))
    return d, r


def _summary(runs: list[dict]) -> dict:
    """Each statistic's median over the repeats, and its range (the machine is a shared VM)."""
    out = {c: float(np.median([r[c] for r in runs])) for c in ("p50", "p90", "p99", "max", "cpu_p50", "cpu_p99",
                                                               "cpu_max")}
    out["range"] = {c: (min(r[c] for r in runs), max(r[c] for r in runs)) for c in ("p50", "p99", "max")}
    out["ticks"] = int(sum(r["ticks"] for r in runs))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=4)
    ap.add_argument("--arms", default="rtr6,panda,xarm7")
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3, help="whole passes over the tasks (medians reported)")
    args = ap.parse_args()
    from pnskit.avoidance.defaults import map_for_arm
    from pnskit.avoidance.distance import SingularityDistance
    from pnskit.control.tasks import approach_tasks
    from pnskit.kernel import warmup

    warmup()
    rows = []
    all_passes: dict[str, dict] = {}
    for name in args.arms.split(","):
        arm = load(name)
        sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
        tasks = approach_tasks(arm, sd, args.tasks, seed=args.seed)
        passes: dict[str, list[dict]] = {"pnskit": [], "pink": [], "mink": []}
        dmin, rmin = np.inf, np.inf
        for rep in range(args.repeats):
            ours, theirs, minks = [], [], []
            for i, task in enumerate(tasks):
                t, log = run_pnskit(arm, task, args.rate)
                ours.append(t)
                t = t[0]
                theirs.append(run_pink(arm, task, args.rate))
                m = run_mink(arm, task, args.rate)
                if m is not None:
                    minks.append(m)
                if rep == 0:  # the runs are bit-identical across repeats (tests/test_reproducible.py)
                    d, r = conditioning(arm, log)
                    dmin, rmin = min(dmin, d), min(rmin, r)
                peer = "" if m is None else f", mink p50 {np.percentile(m[0], 50):.0f} µs"
                print(f"{name} pass {rep} task {i}: pnskit p99 {np.percentile(t, 99):.0f} µs, pink p50 "
                      f"{np.percentile(theirs[-1][0], 50):.0f} µs{peer}", flush=True)
            for method, runs in (("pnskit", ours), ("pink", theirs), ("mink", minks)):
                if runs:
                    passes[method].append(percentiles(np.concatenate([w for w, _ in runs]),
                                                      np.concatenate([c for _, c in runs])))
        p, k = _summary(passes["pnskit"]), _summary(passes["pink"])
        peers = [("Pink (limits: q, v, a)", k)]
        if passes["mink"]:
            peers.append(("mink (limits: q, v)", _summary(passes["mink"])))
        for method, st in (("pnskit PNS + avoidance", p), *peers):
            lo, hi = st["range"]["p99"]
            mlo, mhi = st["range"]["max"]
            rows.append({"arm": name, "method": method, "p50": f"{st['p50']:.0f}", "p90": f"{st['p90']:.0f}",
                         "p99": f"{st['p99']:.0f} ({lo:.0f}–{hi:.0f})", "max": f"{st['max']:.0f} ({mlo:.0f}–{mhi:.0f})",
                         "CPU p50": f"{st['cpu_p50']:.0f}", "CPU p99": f"{st['cpu_p99']:.0f}",
                         "CPU max": f"{st['cpu_max']:.0f}", "ticks": st["ticks"]})
        all_passes[name] = passes
        ours_row = rows[-1 - len(peers)]
        ours_row["p99 / Pink p50"] = f"{p['p99'] / k['p50']:.2f}"
        ours_row["max / Pink p50"] = f"{p['max'] / k['p50']:.2f}"
        ours_row["CPU p99 / Pink CPU p50"] = f"{p['cpu_p99'] / k['cpu_p50']:.2f}"
        if passes["mink"]:
            ours_row["p99 / mink p50"] = f"{p['p99'] / peers[1][1]['p50']:.2f}"
        ours_row["min d [rad]"] = f"{dmin:.3f}"
        ours_row["min σ ratio"] = f"{rmin:.1e}"
        if not passes["mink"]:
            rows.append({"arm": name, "method": "mink", "p50": "not run (not installed)"})
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).parent).stdout.strip()
    md = write_results("bench_realtime", rows,
                       f"Cost of a control step near the map [µs per tick], {args.tasks} approach tasks per arm at "
                       f"{args.rate:g} Hz, the median of {args.repeats} passes (their range in brackets; goal: "
                       f"p99 ≤ Pink's p50, max ≤ 5× Pink's p50)",
                       ["arm", "method", "p50", "p90", "p99", "max", "CPU p50", "CPU p99", "CPU max", "ticks",
                        "p99 / Pink p50", "max / Pink p50", "CPU p99 / Pink CPU p50", "p99 / mink p50", "min d [rad]",
                        "min σ ratio"],
                       extra={"commit": commit, "args": vars(args), "passes": all_passes})
    print(md)


if __name__ == "__main__":
    main()
