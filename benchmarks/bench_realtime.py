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
thread's CPU time (``thread_time_ns``), for every method alike: a tick preempted by another process
waits a time slice (~4 ms) on the wall clock only. Reported per arm and method: p50,
p90, p99 and max [µs] over all ticks of all tasks, and the pnskit/Pink ratios the issue asks for
(p99 ≤ Pink's median, max ≤ 5× Pink's median). Also: the smallest distance to the map and
σ_min/σ_max along the pnskit runs (numpy's SVD of Pinocchio's J), as a check that the runs were
the hard ones.

The machine's own tail, measured beside them:

* **constant work**: the compiled call of one recorded tick (the middle tick of the middle task) on copies of
  the same inputs, and one Pink ``solve_ik`` at that task's middle configuration, each ``IDENTICAL_CALLS``
  times (the rows "the same inputs"): what the p99 of work that does not vary is here;
* **the slowest ticks replayed** (:func:`replayed_slowest`, ``results/bench_realtime_replay``): the slowest 1 %
  of one run's compiled calls, each replayed on copies of its own inputs, against ordinary calls replayed alike:
  slow work stays slow when replayed, a slow machine does not;
* **interruptions** (:func:`machine_gaps`, ``results/bench_realtime_machine``): a loop that only reads the
  clock for 2 s before and after the runs; every gap over 5 µs is time the process did not run. In this VM
  the thread's CPU clock counts those gaps too (the guest does not see the host's work), which is why the CPU
  columns do not remove them.

Results: ``results/bench_realtime.{json,md}``, ``results/bench_realtime_machine.{json,md}``.

Usage: ``.venv/bin/python benchmarks/bench_realtime.py [--tasks 4] [--arms rtr6,panda,xarm7]``.
Run it on a quiet machine: the percentiles are wall-clock.
"""

from __future__ import annotations

import argparse
import math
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

    def reset(self, q=None, dt=None) -> None:  # the Planner primes the first step's query here (PNS.reset)
        self.solver.reset(q, dt)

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


IDENTICAL_CALLS = 2000
#: A gap of the clock-reading loop longer than this is an interruption of the process [µs].
GAP_THRESHOLD_US = 5.0


def machine_gaps(seconds: float = 2.0) -> dict:
    """The interruptions this process sees on this machine: a loop that only reads ``perf_counter_ns`` for
    ``seconds``, every gap between two readings over :data:`GAP_THRESHOLD_US` counted (the host's and the
    kernel's work, invisible to the thread's CPU clock in a VM). Their rate, durations [µs], median period and
    the share of the time they took."""
    threshold = int(GAP_THRESHOLD_US * 1e3)
    start = last = time.perf_counter_ns()
    end = start + int(seconds * 1e9)
    at: list[int] = []
    length: list[int] = []
    while last < end:
        now = time.perf_counter_ns()
        if now - last > threshold:
            at.append(last)
            length.append(now - last)
        last = now
    dur = np.array(length, dtype=float) / 1e3
    total = (last - start) / 1e3
    if not dur.size:
        return {"per_s": 0.0, "p50": 0.0, "p90": 0.0, "p99": 0.0, "max": 0.0, "period": math.inf, "lost": 0.0}
    return {"per_s": dur.size / (total * 1e-6), "p50": float(np.median(dur)), "p90": float(np.percentile(dur, 90)),
            "p99": float(np.percentile(dur, 99)), "max": float(dur.max()),
            "period": float(np.median(np.diff(at))) / 1e3 if len(at) > 1 else math.inf,
            "lost": float(dur.sum() / total)}


def _copied(a):
    """A copy of a compiled call's argument (arrays and the tuples and lists that hold them)."""
    if isinstance(a, np.ndarray):
        return a.copy()
    if isinstance(a, (tuple, list)):
        return type(a)(_copied(x) for x in a)
    return a


def _timed_calls(fn, make_args, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Wall and thread-CPU time [µs] of ``fn(*make_args())`` ``n`` times, the arguments made (untimed) before
    each call, after 50 untimed calls."""
    wall, cpu = np.empty(n), np.empty(n)
    for i in range(-WARMUP_TICKS, n):
        a = make_args()
        t0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        fn(*a)
        c1, t1 = time.thread_time_ns(), time.perf_counter_ns()
        if i >= 0:
            wall[i], cpu[i] = (t1 - t0) / 1e3, (c1 - c0) / 1e3
    return wall, cpu


def _run_with_tick_hook(arm, task, rate: float, hook):
    """One run of ``task`` through the Planner (``PNS(arm, avoid_singularities=True)``) with the one-call tick's
    compiled entry (``kernel.control_tick.joint_path_tick_into``) called through ``hook(entry, *arguments)``;
    returns the entry."""
    import pnskit
    import pnskit.pns.solver as solver_module
    from pnskit.control import Planner

    entry = solver_module.joint_path_tick_into
    solver_module.joint_path_tick_into = lambda *a: hook(entry, *a)
    try:
        Planner(arm, pnskit.PNS(arm, avoid_singularities=True), rate=rate, monitor=None).run(
            task.q_start, task.reference(arm))
    finally:
        solver_module.joint_path_tick_into = entry
    return entry


def identical_pnskit(arm, task, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """The machine's own tail on constant work: the compiled call of the run's middle tick (its arguments
    recorded) on copies of the same inputs."""
    calls: list = []

    def recorded(entry, *a):
        calls.append(_copied(a))
        return entry(*a)

    entry = _run_with_tick_hook(arm, task, rate, recorded)
    if not calls:
        raise RuntimeError("the Planner never called the one-call tick: nothing to replay")
    middle = calls[len(calls) // 2]
    return _timed_calls(entry, lambda: _copied(middle), IDENTICAL_CALLS)


def replayed_slowest(arm, task, rate: float, share: float = 0.01, repeats: int = 5) -> dict:
    """Whether the slowest ticks are slow work or a slow machine: one run of ``task`` with every tick's compiled
    call timed and its inputs kept for the slowest ``share`` of calls (and every 50th call), then each kept call
    replayed ``repeats`` times on copies of its inputs (the median of those). Returns the medians [µs] of the
    slowest calls as run and as replayed, and of the ordinary calls replayed."""
    import heapq

    keep = max(1, int(share * (int(round(task.duration * rate)) + 1)))
    slowest: list = []  # a heap of (time, index, inputs): the slowest ``keep`` calls so far
    ordinary: list = []
    count = [0]

    def timed(entry, *a):
        saved = _copied(a)
        t0 = time.perf_counter_ns()
        out = entry(*a)
        t = (time.perf_counter_ns() - t0) / 1e3
        i = count[0] = count[0] + 1
        if i > WARMUP_TICKS:
            item = (t, i, saved)
            if len(slowest) < keep:
                heapq.heappush(slowest, item)
            elif t > slowest[0][0]:
                heapq.heapreplace(slowest, item)
            if i % 50 == 0:
                ordinary.append(item)
        return out

    entry = _run_with_tick_hook(arm, task, rate, timed)

    def replay(saved) -> float:
        return float(np.median(_timed_calls(entry, lambda: _copied(saved), repeats)[0]))

    return {"slowest_as_run": float(np.median([t for t, _, _ in slowest])),
            "slowest_replayed": float(np.median([replay(s) for _, _, s in slowest])),
            "ordinary_replayed": float(np.median([replay(s) for _, _, s in ordinary])),
            "slowest_calls": len(slowest), "ordinary_calls": len(ordinary)}


def identical_pink(arm, task, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Pink's ``solve_ik`` (as :func:`run_pink` calls it) at the task's middle configuration and target, the
    same call ``IDENTICAL_CALLS`` times."""
    import pink
    from pink.limits import AccelerationLimit, ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask

    model = arm.model
    ref = task.reference(arm)
    q = ref.joint_position(0.5 * ref.duration)
    conf = pink.Configuration(model, model.createData(), np.array(q, dtype=float))
    ftask = FrameTask(arm.end_frame, position_cost=1.0, orientation_cost=1.0)
    dt = 1.0 / rate
    ftask.set_target(ref.pose(0.5 * ref.duration + dt))
    acc = AccelerationLimit(model, arm.acceleration_limit)
    acc.set_last_integration(np.zeros(arm.nq), dt)
    limits = [ConfigurationLimit(model), VelocityLimit(model), acc]
    return _timed_calls(lambda: pink.solve_ik(conf, [ftask], dt, solver="proxqp", limits=limits), tuple,
                        IDENTICAL_CALLS)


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
    gaps = [("before the runs", machine_gaps())]
    rows = []
    replay_rows = []
    all_passes: dict[str, dict] = {}
    for name in args.arms.split(","):
        arm = load(name)
        sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
        tasks = approach_tasks(arm, sd, args.tasks, seed=args.seed)
        passes: dict[str, list[dict]] = {"pnskit": [], "pink": [], "mink": [], "pnskit_same": [], "pink_same": []}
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
            # the machine's tail on constant work: one tick's call, the same inputs again and again
            same = tasks[len(tasks) // 2]
            for method, runs in (("pnskit", ours), ("pink", theirs), ("mink", minks),
                                 ("pnskit_same", [identical_pnskit(arm, same, args.rate)]),
                                 ("pink_same", [identical_pink(arm, same, args.rate)])):
                if runs:
                    passes[method].append(percentiles(np.concatenate([w for w, _ in runs]),
                                                      np.concatenate([c for _, c in runs])))
        slow = replayed_slowest(arm, tasks[len(tasks) // 2], args.rate)
        replay_rows.append({"arm": name, "slowest 1 % as run [µs]": f"{slow['slowest_as_run']:.1f}",
                            "the same, replayed [µs]": f"{slow['slowest_replayed']:.1f}",
                            "every 50th, replayed [µs]": f"{slow['ordinary_replayed']:.1f}",
                            "calls": f"{slow['slowest_calls']} / {slow['ordinary_calls']}"})
        p, k = _summary(passes["pnskit"]), _summary(passes["pink"])
        peers = [("Pink (limits: q, v, a)", k)]
        if passes["mink"]:
            peers.append(("mink (limits: q, v)", _summary(passes["mink"])))
        times = f"the same inputs ×{IDENTICAL_CALLS}"
        same = [(f"pnskit, one tick's compiled call, {times}", _summary(passes["pnskit_same"])),
                (f"Pink, one solve_ik, {times}", _summary(passes["pink_same"]))]
        first = len(rows)
        for method, st in (("pnskit PNS + avoidance", p), *peers, *same):
            lo, hi = st["range"]["p99"]
            mlo, mhi = st["range"]["max"]
            rows.append({"arm": name, "method": method, "p50": f"{st['p50']:.0f}", "p90": f"{st['p90']:.0f}",
                         "p99": f"{st['p99']:.0f} ({lo:.0f}–{hi:.0f})", "max": f"{st['max']:.0f} ({mlo:.0f}–{mhi:.0f})",
                         "p99 / p50": f"{st['p99'] / st['p50']:.2f}",
                         "CPU p50": f"{st['cpu_p50']:.0f}", "CPU p99": f"{st['cpu_p99']:.0f}",
                         "CPU max": f"{st['cpu_max']:.0f}", "ticks": st["ticks"]})
        all_passes[name] = passes
        ours_row = rows[first]
        ours_row["p99 / Pink p50"] = f"{p['p99'] / k['p50']:.2f}"
        ours_row["max / Pink p50"] = f"{p['max'] / k['p50']:.2f}"
        ours_row["CPU p99 / Pink CPU p50"] = f"{p['cpu_p99'] / k['cpu_p50']:.2f}"
        if passes["mink"]:
            ours_row["p99 / mink p50"] = f"{p['p99'] / peers[1][1]['p50']:.2f}"
        ours_row["min d [rad]"] = f"{dmin:.3f}"
        ours_row["min σ ratio"] = f"{rmin:.1e}"
        if not passes["mink"]:
            rows.append({"arm": name, "method": "mink", "p50": "not run (not installed)"})
    gaps.append(("after the runs", machine_gaps()))
    gap_rows = [{"when": when, "interruptions per s": f"{g['per_s']:.0f}", "median period [µs]": f"{g['period']:.0f}",
                 "duration p50 [µs]": f"{g['p50']:.1f}", "p90": f"{g['p90']:.1f}", "p99": f"{g['p99']:.1f}",
                 "max": f"{g['max']:.1f}", "time lost": f"{100 * g['lost']:.1f} %"} for when, g in gaps]
    gap_md = write_results("bench_realtime_machine", gap_rows,
                           f"The machine's interruptions: gaps over {GAP_THRESHOLD_US:g} µs in a loop that only reads "
                           "the clock, 2 s before and after the runs",
                           ["when", "interruptions per s", "median period [µs]", "duration p50 [µs]", "p90", "p99",
                            "max", "time lost"], extra={"gaps": dict(gaps)})
    print(gap_md)
    print(write_results("bench_realtime_replay", replay_rows,
                        "The slowest ticks replayed: one run of the middle task per arm, the slowest 1 % of its "
                        "compiled calls (and every 50th) replayed 5 times each on copies of their inputs (medians)",
                        ["arm", "slowest 1 % as run [µs]", "the same, replayed [µs]", "every 50th, replayed [µs]",
                         "calls"]))
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).parent).stdout.strip()
    md = write_results("bench_realtime", rows,
                       f"Cost of a control step near the map [µs per tick], {args.tasks} approach tasks per arm at "
                       f"{args.rate:g} Hz, the median of {args.repeats} passes (their range in brackets; goal: "
                       f"p99 ≤ Pink's p50, max ≤ 5× Pink's p50)",
                       ["arm", "method", "p50", "p90", "p99", "max", "p99 / p50", "CPU p50", "CPU p99", "CPU max",
                        "ticks", "p99 / Pink p50", "max / Pink p50", "CPU p99 / Pink CPU p50", "p99 / mink p50",
                        "min d [rad]", "min σ ratio"],
                       extra={"commit": commit, "args": vars(args), "passes": all_passes})
    print(md)


if __name__ == "__main__":
    main()
