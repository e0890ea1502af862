"""The local planner of Fig. 11: resolved-rate motion with a PNS (or baseline) solver.

At each tick (rate f, dt = 1/f):

1. the reference gives the commanded twist of E at its *own* time τ,
   ``ẋ = ẋ_ff(τ) + K e(τ)``;
2. the solver returns ``q̇`` for that twist, with the previous command and the
   period (``step(q, ẋ, qdot_prev=…, dt=…)``): PNS keeps it inside the physical
   envelope (speed, acceleration and position limits) and reports the
   time-scale ``s ∈ [0, 1]`` at which it could follow the task;
3. *path, not clock*: the reference time advances by ``s·dt`` (not ``dt``), so
   when the solver slows the task down, the reference waits for the arm — E
   stays on the path and arrives late instead of cutting corners. The run ends
   when τ reaches the reference's duration (or after ``max_delay`` more seconds);
4. the set-point is sent to the plant: by default the ideal position-controlled
   arm, ``q ← q + q̇ dt``; with ``plant=`` (e.g. ``pnskit.sim.MujocoPlant``) a
   dynamic arm whose *measured* q is fed back to the solver;
5. the log records q, q̇, q̈, the singular values, the task error, s and τ; the
   nearest manifold of the map and its distance (eq. 9) are evaluated once,
   batched, over the finished run (they do not feed back into it).

The loop keeps no per-step Jacobian: its memory is the log's arrays, a fixed
number of floats per step (``record_every`` decimates them for long runs).

Real time: Python's cyclic garbage collector is paused while the loop runs (``pause_gc``, on by
default) and restored after it. A collection of the older generations costs ~1 ms in a process
holding many objects, which is a tick's whole budget at 1 kHz (measured: the only ticks above
1 ms in ``benchmarks/bench_realtime.py``); reference counting still frees everything a tick drops,
and the loop creates no reference cycles (``benchmarks/bench_memory.py``: the same growth per
recorded step with and without the collector).
"""

from __future__ import annotations

import gc
import inspect
import math
from collections.abc import Callable

import numpy as np

from ..arm import Arm
from ..errors import InputError
from ..kernel import warmup
from ..state import ArmState
from ..validation import as_vector, is_clean_vector
from .log import Log, Recorder
from .plant import Plant
from .trajectory import Point, Reference

__all__ = ["Planner"]

TwistSource = Reference | Callable[[float], np.ndarray]

#: Tolerance [rad | m] for "inside the joint limits" at the start of a run.
START_TOLERANCE = 1e-9


def _default_monitor(arm: Arm):
    """Distance to the analytic map for the RTR⁶ arm (COMPLETE when available), else ``None``."""
    from ..avoidance.distance import SingularityDistance, default_manifolds

    manifolds = default_manifolds()
    if tuple(getattr(manifolds[0], "joint_names", ())) != arm.joint_names:
        return None
    return SingularityDistance(manifolds)


def _takes_state(step) -> bool:
    """Whether ``step`` accepts ``qdot_prev`` and ``dt`` (PNS does; the baselines ignore the envelope)."""
    try:
        params = inspect.signature(step).parameters
    except (TypeError, ValueError):
        return False
    return "dt" in params and "qdot_prev" in params


def _takes_preference(step) -> bool:
    """Whether ``step`` accepts a joint velocity to track, ``qdot_ref`` (PNS does)."""
    try:
        return "qdot_ref" in inspect.signature(step).parameters
    except (TypeError, ValueError):
        return False


def _takes_arm_state(solver) -> bool:
    """Whether the solver's ``step`` takes an :class:`~pnskit.state.ArmState` for ``q`` (PNS does)."""
    return callable(getattr(solver, "build_problem", None))


class Planner:
    """Run a solver along a task-space reference at a fixed rate.

    Args:
        arm: the arm.
        solver: anything with ``step(q, xdot) -> StepResult`` (``PNS`` or a baseline);
            if it also takes ``qdot_prev`` and ``dt`` (PNS), they are passed every step.
        rate: control rate f [Hz] (default 1 kHz).
        monitor: a :class:`~pnskit.avoidance.SingularityDistance` (its ``nearest_batch``
            gives the logged distance); default: the arm's analytic map if it has one.
        clip_to_limits: also clip q to the joint limits after integration (off
            by default: the planner reports violations instead of hiding them).
        plant: what executes the set-points (:class:`~pnskit.planner.plant.Plant`);
            ``None``: the ideal kinematic arm, ``q ← q + q̇ dt``.
        max_delay: how long [s] a reference may run late before the run stops
            (default: the reference's duration, at least 1 s).
        record_every: keep every n-th sample in the log (1: all).
        pause_gc: pause Python's cyclic garbage collector while the loop runs (module doc).
    """

    def __init__(self, arm: Arm, solver, rate: float = 1000.0, monitor="default", clip_to_limits: bool = False,
                 plant: Plant | None = None, max_delay: float | None = None, record_every: int = 1,
                 pause_gc: bool = True) -> None:
        if not np.isfinite(rate) or rate <= 0:
            raise InputError(f"rate must be a positive number of Hz, got {rate}")
        if not hasattr(solver, "step"):
            raise TypeError(f"solver must have a step(q, xdot) method, got {type(solver).__name__}")
        if plant is not None and not isinstance(plant, Plant):
            raise TypeError(
                f"plant must have reset(q0) and step(q_cmd, qdot_cmd, dt) methods, got {type(plant).__name__}"
            )
        if max_delay is not None and not (np.isfinite(max_delay) and max_delay >= 0):
            raise InputError(f"max_delay must be a number of seconds ≥ 0, got {max_delay!r}")
        if int(record_every) != record_every or record_every < 1:
            raise InputError(f"record_every must be a positive integer, got {record_every!r}")
        self.arm = arm
        self.solver = solver
        self.rate = float(rate)
        self.dt = 1.0 / self.rate
        self.monitor = _default_monitor(arm) if monitor == "default" else monitor
        self.clip_to_limits = clip_to_limits
        self.plant = plant
        self.max_delay = max_delay
        self.record_every = int(record_every)
        self.pause_gc = bool(pause_gc)

    def check_start(self, q0) -> np.ndarray:
        """``q0`` validated and inside the joint limits (InputError naming the joints otherwise)."""
        arm = self.arm
        q = arm.check_q(q0, "q0").copy()
        out = (q < arm.lower - START_TOLERANCE) | (q > arm.upper + START_TOLERANCE)
        if out.any():
            bad = ", ".join(f"{arm.joint_names[i]}={q[i]:.6g} not in [{arm.lower[i]:.6g}, {arm.upper[i]:.6g}]"
                            for i in np.flatnonzero(out))
            raise InputError(f"q0 is outside the joint limits: {bad}")
        return np.clip(q, arm.lower, arm.upper)

    def run(self, q0, twist: TwistSource, duration: float | None = None, progress: bool = False,
            log_path=None) -> Log:
        """Run from ``q0`` (at rest) until the reference is done (default: its duration).

        Args:
            q0: initial configuration (nq,), inside the joint limits.
            twist: a :class:`~pnskit.planner.trajectory.Reference` (closed loop when
                its gain > 0; its time follows the task scale, module doc) or a
                callable ``t -> (6,)`` twist of E [m/s; rad/s], world-aligned,
                linear first (wall-clock time: a bare twist cannot wait).
            duration: seconds; required for a bare callable.
            progress: show a progress bar (rich).
            log_path: a directory to spool the log to in chunks while running (the run then
                keeps only one chunk in memory); the log returned is mapped from there, and
                :meth:`Log.load` reads it back.

        Raises:
            InputError: ``q0`` not finite, of the wrong shape, or outside the joint limits;
                no usable duration.
        """
        q = self.check_start(q0)
        duration = self._run_duration(twist, duration)
        warmup()  # every kernel loaded before the first tick, not during the run
        reference = twist if isinstance(twist, Reference) else None
        if reference is not None:  # its preview is tabulated now, not in a tick (JointPath: ~3 ms)
            reference.preview_scale(0.0, self.arm.velocity_limit, self.arm.acceleration_limit)
        n_nominal = int(round(duration * self.rate)) + 1
        max_delay = 0.0
        if reference is not None:
            max_delay = max(float(duration), 1.0) if self.max_delay is None else self.max_delay
        n_max = n_nominal + int(round(max_delay * self.rate))
        n_rec = (n_max - 1) // self.record_every + 1
        nq = self.arm.nq
        # E is the solver's task frame: the reference commands its twist.
        fid = self.arm.frame_id(getattr(self.solver, "frame", None) or self.arm.end_frame)
        rec = Recorder(n_rec, nq, min(6, nq), plant=self.plant is not None, store_qddot=self.record_every != 1,
                       path=log_path)
        if self.plant is not None:
            q = np.array(self.plant.reset(q.copy()).q, dtype=float)
        bar, task = self._progress_bar(n_nominal) if progress else (None, None)
        collecting = gc.isenabled()
        if self.pause_gc:
            gc.disable()
        try:
            tau = self._loop(q, fid, twist, reference, duration, n_nominal, n_max, rec, bar, task)
        finally:
            if collecting:
                gc.enable()
            if bar is not None:
                bar.stop()
        completed = (tau >= duration - 1e-9 * duration) if reference is not None else True

        # the monitor's distance: batched over the finished run (in chunks), not one per tick
        return rec.finish(self.monitor, method=self._solver_name(), joint_names=self.arm.joint_names,
                          duration=float(duration), completed=bool(completed), rate=self.rate / self.record_every)

    def _solver_name(self) -> str:
        """The solver's name for the log and the progress bar (its class name if it has none)."""
        return str(getattr(self.solver, "name", type(self.solver).__name__))

    @staticmethod
    def _run_duration(twist, duration: float | None) -> float:
        """The run's duration [s]: ``duration``, else the reference's (InputError if neither is usable)."""
        if duration is None:
            duration = getattr(twist, "duration", None)
            if duration is None:
                raise InputError("duration is required when twist is a plain callable")
        if not np.isfinite(duration) or duration <= 0:
            raise InputError(f"duration must be a positive number of seconds, got {duration}")
        if not callable(twist):  # a Reference is callable too
            raise TypeError("twist must be a Reference or a callable t -> 6-vector")
        return duration

    def _progress_bar(self, n_nominal: int):
        """A started rich progress bar over the nominal steps and its task id."""
        from rich.progress import Progress

        bar = Progress(transient=True)
        bar.start()
        return bar, bar.add_task(f"planning ({self._solver_name()})", total=n_nominal)

    def _loop(self, q: np.ndarray, fid: int, twist: TwistSource, reference: Reference | None, duration: float,
              n_nominal: int, n_max: int, rec: Recorder, bar, task) -> float:
        """The control loop from ``q`` (module doc, steps 1–4) with task frame ``fid``, filling ``rec``;
        returns the final τ."""
        arm = self.arm
        dt = self.dt
        every = self.record_every
        step = self.solver.step
        stateful = _takes_state(step)
        shares_state = _takes_arm_state(self.solver)
        guided = reference is not None and _takes_preference(step)
        q_shape = (arm.nq,)
        q_cmd = q.copy()
        qdot_prev = np.zeros(arm.nq)
        p_d: Point | None = None
        tau = 0.0
        k = 0
        while True:
            # One kinematics pass per tick: the state's J and E's placement serve the
            # reference, the solver and the log.
            if not is_clean_vector(q, q_shape):
                q = arm.check_q(q)  # a diverged plant stops here, naming the joints
            st = ArmState(arm, q, fid)
            if reference is not None:
                xdot, p_d = reference.command_at(tau, st.translation, st.rotation)
            else:
                xdot = as_vector(twist(k * dt), 6, f"twist at t={k * dt:.4f} s")
            q_in = st if shares_state else q
            if stateful:
                res = self._step(step, q_in, q, xdot, qdot_prev, reference if guided else None, tau)
            else:
                res = step(q_in, xdot)
            qdot = res.qdot
            s = float(getattr(res, "task_scale", 1.0))
            keep = k % every == 0
            if keep:
                self._record(rec, k * dt, tau, q, qdot, qdot_prev, xdot, s, res, st.translation, p_d)
            q_cmd = q_cmd + dt * qdot
            q = self._actuate(q_cmd, qdot, rec if keep else None)
            qdot_prev = qdot
            done = (tau >= duration - 1e-9 * duration) if reference is not None else (k >= n_nominal - 1)
            k += 1
            if done or k >= n_max:
                return tau
            if reference is not None:
                tau += s * dt  # not clamped: the last sample may pass the end by < dt
            if bar is not None and k % 200 == 0:
                bar.update(task, completed=min(k, n_nominal))

    def _step(self, step, q_in, q: np.ndarray, xdot: np.ndarray, qdot_prev: np.ndarray, reference: Reference | None,
              tau: float):
        """A control step; with a reference that knows its joint path, that path to track (scaled with
        the task) and its preview of the path speed (module doc, step 2)."""
        if reference is None:
            return step(q_in, xdot, qdot_prev=qdot_prev, dt=self.dt)
        arm = self.arm
        s_max = reference.preview_scale(tau, arm.velocity_limit, arm.acceleration_limit)
        joint = reference.joint_preference(tau, q)
        if joint is None:
            return step(q_in, xdot, qdot_prev=qdot_prev, dt=self.dt, scale_max=s_max)
        return step(q_in, xdot, qdot_prev=qdot_prev, dt=self.dt, qdot_ref=joint[0], qdot_correction=joint[1],
                    scale_max=s_max)

    def _record(self, rec: Recorder, t: float, tau: float, q: np.ndarray, qdot: np.ndarray, qdot_prev: np.ndarray,
                xdot: np.ndarray, s: float, res, position: np.ndarray, p_d: Point | None) -> None:
        """One kept sample of the log (step 5); ``p_d`` is the reference's desired position (None: a bare twist)."""
        if p_d is not None:
            e = p_d - position
            track = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        else:
            track = math.nan
        qddot = (qdot - qdot_prev) * self.rate if self.record_every != 1 else None
        rec.record(t, tau, q, qdot, qddot, res.singular_values, xdot,
                   float(np.linalg.norm(res.jacobian.dot(qdot) - s * xdot)), s, position, track,
                   res.active_constraints, res.dropped_constraints)

    def _actuate(self, q_cmd: np.ndarray, qdot: np.ndarray, rec: Recorder | None) -> np.ndarray:
        """Send the set-point (step 4, clipped first with ``clip_to_limits``); the q measured next.

        ``q_cmd`` is clipped in place. With a plant its state goes to ``rec`` (when the sample is kept).
        """
        if self.clip_to_limits:
            np.clip(q_cmd, self.arm.lower, self.arm.upper, out=q_cmd)
        if self.plant is None:
            return q_cmd
        state = self.plant.step(q_cmd, qdot, self.dt)
        if rec is not None:
            rec.record_plant(q_cmd, state.qdot, state.effort, state.saturated)
        return np.array(state.q, dtype=float)
