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

Faults (:mod:`pnskit.control.outcome`): when the plant, the reference or the step raises or
returns something unusable (a non-finite or mis-shaped q, twist or q̇), when the plant's
measurement freezes while the set-points move (:class:`~pnskit.control.outcome.FrozenMeasurement`),
or on Ctrl-C, the loop stops at that tick and commands a braking ramp inside the envelope from the
last command the plant accepted (:mod:`pnskit.control.stop`), open loop, while the plant takes
commands. The log of every tick before the fault is returned with ``outcome``, ``fault`` (the kind,
tick, time, source, message, the original exception) and the stop's commands; on Ctrl-C
:class:`~pnskit.control.outcome.RunInterrupted` (a ``KeyboardInterrupt``) is raised after the stop
with the log attached. A run that ends without a fault but with the arm moving (a reference whose
last twist is not zero, or one still running when ``max_delay`` ran out: ``LATE``) brakes the same way
from its last command, into the same stop arrays. A plant step that raises counts as not executed. A fault at
the very first tick, before any command, raises the original exception instead (the run did not start).
In the main thread, under Python's default SIGINT handler, the loop catches Ctrl-C itself and stops at
the next tick boundary (a second Ctrl-C ends the ramp early); elsewhere a ``KeyboardInterrupt`` raised in the plant, the
reference or the step is handled the same way.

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
import signal
import threading
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..arm import Arm, enforced_limit
from ..errors import InputError, InputTypeError
from ..kernel import warmup
from ..state import ArmState
from ..validation import as_count, as_flag, as_real, as_vector, is_clean_vector
from .log import Log, Recorder
from .outcome import FrozenMeasurement, RunFault, RunInterrupted, RunOutcome, StopStatus
from .plant import Plant
from .preview import CartesianPreview, PreviewOptions
from .reference import JointPath, Point, Reference
from .stop import braking_ramp

__all__ = ["Planner"]

TwistSource = Reference | Callable[[float], np.ndarray]


#: The default watch on a plant's measurement: 10 ticks unchanged while the set-points move.
DEFAULT_FROZEN = FrozenMeasurement()
#: The most samples a log kept in memory is allocated for (2.8 h at 1 kHz, ≈ 3 GB on an 8-joint arm);
#: a longer run is refused before it starts unless it keeps fewer (``record_every``) or spools (``log_path``).
MAX_LOG_ROWS = 10_000_000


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


class _Sigint:
    """Ctrl-C as a flag the loop reads at each tick boundary, instead of an exception anywhere.

    Installed only in the main thread over Python's default handler (a program's own handler is
    left alone). A second Ctrl-C raises ``KeyboardInterrupt`` where it lands (the ramp ends early).
    """

    __slots__ = ("raised", "_previous")

    def __init__(self) -> None:
        self.raised = False
        self._previous: object = None

    def install(self) -> _Sigint | None:
        if threading.current_thread() is not threading.main_thread():
            return None
        if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
            return None
        self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        if self.raised:
            raise KeyboardInterrupt
        self.raised = True

    def restore(self) -> None:
        signal.signal(signal.SIGINT, self._previous)  # type: ignore[arg-type]


class _Cut:
    """Where the loop stopped on a fault: the fault's parts and the last command the plant accepted."""

    __slots__ = ("outcome", "tick", "tau", "source", "message", "exception", "q_cmd", "qdot")

    def __init__(self, outcome: RunOutcome, tick: int, tau: float, source: str, message: str,
                 exception: BaseException | None, q_cmd: np.ndarray, qdot: np.ndarray) -> None:
        self.outcome, self.tick, self.tau, self.source = outcome, tick, tau, source
        self.message, self.exception, self.q_cmd, self.qdot = message, exception, q_cmd, qdot


class _FreezeWatch:
    """Counts frozen ticks in a row (:class:`~pnskit.control.outcome.FrozenMeasurement`)."""

    __slots__ = ("options", "count")

    def __init__(self, options: FrozenMeasurement) -> None:
        self.options = options
        self.count = 0

    def frozen(self, q: np.ndarray, q_before: np.ndarray, q_cmd: np.ndarray, q_cmd_before: np.ndarray) -> bool:
        """Whether, with this tick's measurement ``q`` after set-point ``q_cmd``, the measurement has
        been frozen for ``ticks`` ticks in a row."""
        o = self.options
        if float(np.abs(q - q_before).max()) <= o.tolerance and float(np.abs(q_cmd - q_cmd_before).max()) > o.motion:
            self.count += 1
            return self.count >= o.ticks
        self.count = 0
        return False


def _check_measured(arm: Arm, q) -> None:
    """Raise InputError naming the joints (or the shape) of a measured q that is not a finite float vector."""
    arm.check_q(q)
    raise InputError(f"q must be a float64 array of shape ({arm.nq},), got {np.asarray(q).dtype} {np.shape(q)}")


def _check_reference_arm(reference: Reference | None, arm: Arm) -> None:
    """A reference made for an arm (a :class:`~.reference.JointPath`, a planned trajectory) must be made for this
    one: its joints by name (InputError naming both; a path of another arm failed deep in numpy)."""
    own = getattr(reference, "arm", None)
    names = tuple(own.joint_names) if isinstance(own, Arm) and own is not arm else tuple(
        getattr(reference, "joint_names", ()) or ())  # a planned Trajectory keeps its arm's joint names
    if names and names != tuple(arm.joint_names):
        raise InputError(f"the reference {type(reference).__name__} was made for another arm (joints "
                         f"{list(names)}), not this one ({list(arm.joint_names)})")
    q = getattr(reference, "q", None)  # a trajectory without names: its joint samples' width
    if isinstance(q, np.ndarray) and q.ndim == 2 and q.shape[1] != arm.nq:
        raise InputError(f"the reference {type(reference).__name__} has {q.shape[1]} joints per sample, the arm "
                         f"has {arm.nq} ({list(arm.joint_names)})")


#: A run whose q0 is farther than this [rad | m] (max over the joints) from its joint path's first sample warns.
FAR_START = 0.05


def _warn_far_start(reference: Reference | None, q: np.ndarray, arm: Arm) -> None:
    """A joint path (a :class:`~.reference.JointPath`, a planned trajectory) started far from its first sample is
    probably started from the wrong q (a plan's goal): it then ran, ``LATE``, without a word."""
    first = getattr(reference, "q_start", None)
    if first is None:
        samples = getattr(reference, "q", None)
        first = samples[0] if isinstance(samples, np.ndarray) and samples.ndim == 2 and len(samples) else None
    if not isinstance(first, np.ndarray) or first.shape != q.shape:
        return
    gap = np.abs(q - first)
    worst = int(np.argmax(gap))
    if gap[worst] > FAR_START:
        warnings.warn(f"q0 is {gap[worst]:.3g} {'m' if arm.joint_types[worst] == 'prismatic' else 'rad'} from the "
                      f"reference's first joint sample at {arm.joint_names[worst]} (more than {FAR_START:g}): the "
                      f"run starts off its path", RuntimeWarning, stacklevel=3)


def _warn_uncapped_plan(reference: Reference | None, solver: Any) -> None:
    """A plan timed at the limits without the speed cap (``speed_cap=False`` of ``MotionOptions`` or
    ``PathOptions``, their default) run by a solver whose terms cap the speed near the map (the avoiding PNS):
    where the cap binds, the controller cannot slow along the plan and E leaves it. Said once, with the fix."""
    info = getattr(reference, "info", None)
    if not isinstance(info, dict) or info.get("speed_cap", True):
        return
    terms = (*getattr(solver, "constraints", ()), *getattr(solver, "preferences", ()))
    if any(getattr(t, "speed_cap", False) and hasattr(t, "joint_speed_caps") for t in terms):
        warnings.warn("this plan was timed without the avoiding controller's speed cap: where the cap binds near "
                      "the map the controller cannot follow it (E leaves the path); plan with speed_cap=True "
                      "(MotionOptions or PathOptions) to time it within the cap", RuntimeWarning, stacklevel=3)


def _check_reported(state, nq: int) -> None:
    """The plant's measured q̇ and effort: (nq,) and finite (a NaN velocity is as unusable as a NaN q),
    else an InputError naming the field and the joints."""
    for name in ("qdot", "effort"):
        v = np.asarray(getattr(state, name), dtype=float)
        if v.shape != (nq,):
            raise InputError(f"its {name} has shape {v.shape}, not ({nq},)")
        if not np.isfinite(v).all():
            raise InputError(f"its {name} has non-finite entries at joints {np.flatnonzero(~np.isfinite(v)).tolist()}")


def _twist_of(reference: Reference | None, twist: TwistSource, tau: float, t: float,
              st: ArmState) -> tuple[np.ndarray, Point | None]:
    """The commanded twist of E and the desired position (step 1), checked finite (InputError)."""
    if reference is None:
        return as_vector(twist(t), 6, f"twist at t={t:.4f} s"), None
    xdot, p_d = reference.command_at(tau, st.translation, st.rotation)
    if not is_clean_vector(xdot, (6,)):
        xdot = as_vector(xdot, 6, f"its twist at τ = {tau:.4f} s")
    return xdot, p_d


def _tick_of(reference: Reference | None, twist: TwistSource, tau: float, t: float, st: ArmState, fused: bool
             ) -> tuple[np.ndarray, Point | None, tuple[np.ndarray, np.ndarray] | None]:
    """:func:`_twist_of`, and with ``fused`` (a :class:`~.reference.JointPath` whose tick is one
    compiled call) the joint path to track as well (``None`` otherwise: the step asks for it)."""
    if not fused:
        return (*_twist_of(reference, twist, tau, t, st), None)
    assert isinstance(reference, JointPath)
    xdot, p_d, joint = reference.sample_state(tau, st)  # E's kinematics at q in the same call
    if not is_clean_vector(xdot, (6,)):
        xdot = as_vector(xdot, 6, f"its twist at τ = {tau:.4f} s")
    return xdot, p_d, joint


def _command_of(res, arm: Arm) -> tuple[np.ndarray, float]:
    """A step result's ``(q̇, s)``, checked: a finite (nq,) q̇ and a finite task scale (InputError)."""
    qdot = res.qdot
    if not is_clean_vector(qdot, (arm.nq,)):
        qdot = as_vector(qdot, arm.nq, "its qdot", arm.joint_names)
    s = float(getattr(res, "task_scale", 1.0))
    if not math.isfinite(s):
        raise InputError(f"its task_scale is {s}")
    return qdot, s


def _measured_row(state, nq: int) -> np.ndarray:
    """A plant state's q as a (nq,) row for the stop's record (NaN where it is not one: the
    measurement during the stop is recorded, not trusted)."""
    try:
        return np.array(state.q, dtype=float).reshape(nq)
    except Exception:
        return np.full(nq, math.nan)


def _describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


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
        plant: what executes the set-points (:class:`~pnskit.control.plant.Plant`);
            ``None``: the ideal kinematic arm, ``q ← q + q̇ dt``.
        max_delay: how long [s] a reference may run late before the run stops
            (default: the reference's duration, at least 1 s).
        record_every: keep every n-th sample in the log (1: all).
        pause_gc: pause Python's cyclic garbage collector while the loop runs (module doc).
        frozen: when a plant's measurement counts as frozen, a plant fault
            (:class:`~pnskit.control.outcome.FrozenMeasurement`; ``None``: not watched).
        preview: the Cartesian preview of the path speed for references that know no joint
            path (:mod:`pnskit.control.preview`; ``None``, the default: off). It bounds the step's
            task scale so that E slows down before a stretch it cannot follow at full speed.
    """

    def __init__(self, arm: Arm, solver, rate: float = 1000.0, monitor="default", clip_to_limits: bool = False,
                 plant: Plant | None = None, max_delay: float | None = None, record_every: int = 1,
                 pause_gc: bool = True, frozen: FrozenMeasurement | None = DEFAULT_FROZEN,
                 preview: PreviewOptions | None = None) -> None:
        if not isinstance(arm, Arm):
            raise InputTypeError(f"arm must be a pnskit Arm (pnskit.load_arm, load_robot), got {type(arm).__name__}")
        rate = as_real(rate, "rate [Hz]", 0.0, low_open=True)
        clip_to_limits = as_flag(clip_to_limits, "clip_to_limits")
        pause_gc = as_flag(pause_gc, "pause_gc")
        if isinstance(solver, type):  # PNS, not PNS(arm): its unbound step failed at run with a missing 'xdot'
            raise InputTypeError(f"solver must be a solver object, got the class {solver.__name__}: pass "
                                 f"{solver.__name__}(arm, ...)")
        if not hasattr(solver, "step"):
            raise InputTypeError(f"solver must have a step(q, xdot) method, got {type(solver).__name__}")
        own = getattr(solver, "arm", None)
        if isinstance(own, Arm) and own is not arm:  # it failed at run() on an ArmState or a frame it did not know
            same = tuple(own.joint_names) == tuple(arm.joint_names)
            raise InputError(
                f"the solver {type(solver).__name__} was made for another Arm than the planner's"
                + (" (another Arm object with the same joints: load the arm once and pass it to both)" if same else
                   f" (joints {list(own.joint_names)}, the planner's {list(arm.joint_names)})"))
        if plant is not None and not isinstance(plant, Plant):
            raise InputTypeError(
                f"plant must have reset(q0) and step(q_cmd, qdot_cmd, dt) methods, got {type(plant).__name__}"
            )
        if max_delay is not None:
            max_delay = as_real(max_delay, "max_delay [s]", 0.0)
        record_every = as_count(record_every, "record_every", 1, MAX_LOG_ROWS)  # True, "x", NaN, 1e30: refused
        if frozen is not None and not isinstance(frozen, FrozenMeasurement):
            raise InputTypeError(f"frozen must be a FrozenMeasurement or None, got {type(frozen).__name__}")
        if preview is not None and not isinstance(preview, PreviewOptions):
            raise InputTypeError(f"preview must be a PreviewOptions or None, got {type(preview).__name__}")
        self.arm = arm
        self.solver = solver
        self.rate = float(rate)
        self.dt = 1.0 / self.rate
        if isinstance(monitor, str) and monitor == "default":
            monitor = _default_monitor(arm)
        elif monitor is not None and not callable(getattr(monitor, "nearest_batch", None)):
            raise InputTypeError(f"monitor must be 'default', None or a distance with nearest_batch (e.g. "
                                 f"pnskit.SingularityDistance), got {type(monitor).__name__} {monitor!r:.40}")
        self.monitor = monitor
        self.clip_to_limits = clip_to_limits
        self.plant = plant
        self.max_delay = max_delay
        self.record_every = int(record_every)
        self.pause_gc = bool(pause_gc)
        self.frozen = frozen
        self.preview = preview
        # the limits the envelope enforces (a speed the URDF does not state is none): the preview's too
        self._limits = (enforced_limit(arm.velocity_limit), enforced_limit(arm.acceleration_limit))

    def check_start(self, q0) -> np.ndarray:
        """``q0`` validated and inside the joint limits (InputError naming the joints otherwise)."""
        return self.arm.check_within_limits(q0, "q0")  # to the arm's rounding tolerance

    def run(self, q0, twist: TwistSource, duration: float | None = None, progress: bool = False,
            log_path=None) -> Log:
        """Run from ``q0`` (at rest) until the reference is done (default: its duration).

        Args:
            q0: initial configuration (nq,), inside the joint limits.
            twist: a :class:`~pnskit.control.reference.Reference` (closed loop when
                its gain > 0; its time follows the task scale, module doc) or a
                callable ``t -> (6,)`` twist of E [m/s; rad/s], world-aligned,
                linear first (wall-clock time: a bare twist cannot wait).
            duration: seconds; required for a bare callable.
            progress: show a progress bar (rich).
            log_path: a directory to spool the log to in chunks while running (the run then
                keeps only one chunk in memory); the log returned is mapped from there, and
                :meth:`Log.load` reads it back (also after a fault or an interrupt).

        Returns:
            The log. ``log.outcome`` says how the run ended
            (:class:`~pnskit.control.outcome.RunOutcome`): ``COMPLETED``, ``LATE`` (the reference
            had not ended ``max_delay`` after its duration), or a fault of the plant, the
            reference or the step — then ``log.completed`` is false, ``log.fault`` says what,
            when and how the stop went, the rows are the ticks before the fault and ``log.stop_*``
            the braking ramp commanded after it (``log.raise_for_fault()`` raises it instead).

        Raises:
            InputError: ``q0`` not finite, of the wrong shape, or outside the joint limits;
                no usable duration; a plant whose ``reset`` gives an unusable q; a log in memory of more
                than :data:`MAX_LOG_ROWS` samples.
            Exception: what the plant, the reference or the step raised at the first tick (before
                any command: the run did not start, there is nothing to stop or keep), as it was;
                ``InputError`` for a non-finite or mis-shaped twist or q̇ there.
            RunInterrupted: Ctrl-C (a ``KeyboardInterrupt``), raised after the arm was stopped,
                with the log in its ``log`` attribute.
        """
        progress = as_flag(progress, "progress")  # "yes" showed a bar, "no" too
        if log_path is not None and not isinstance(log_path, (str, Path)):
            raise InputTypeError(f"log_path must be a str or a Path (a directory to spool to), got "
                                 f"{type(log_path).__name__}")
        q = self.check_start(q0)
        duration = self._run_duration(twist, duration)
        warmup()  # every kernel loaded before the first tick, not during the run
        reference = twist if isinstance(twist, Reference) else None
        _check_reference_arm(reference, self.arm)
        _warn_far_start(reference, q, self.arm)
        _warn_uncapped_plan(reference, self.solver)
        if reference is not None:  # its preview is tabulated now, not in a tick (JointPath: ~3 ms)
            reference.preview_scale(0.0, *self._limits)
        n_nominal = int(round(duration * self.rate)) + 1
        max_delay = 0.0
        if reference is not None:
            max_delay = max(float(duration), 1.0) if self.max_delay is None else self.max_delay
        n_max = n_nominal + int(round(max_delay * self.rate))
        n_rec = (n_max - 1) // self.record_every + 1
        if log_path is None and n_rec > MAX_LOG_ROWS:
            raise InputError(f"the run would keep {n_rec} samples in memory ({duration:g} s + {max_delay:g} s of "
                             f"delay at {self.rate:g} Hz), more than {MAX_LOG_ROWS}: lower the rate, keep fewer "
                             "(record_every=) or spool the log (log_path=)")
        nq = self.arm.nq
        # E is the solver's task frame: the reference commands its twist.
        fid = self.arm.frame_id(getattr(self.solver, "frame", None) or self.arm.end_frame)
        if self.plant is not None:
            q = self._reset_plant(q)
        self._reset_solver(q)
        # q of the ideal plant unclipped is q + q̇ dt, tick after tick (_loop): kept as that rule
        rec = Recorder(n_rec, nq, min(6, nq), plant=self.plant is not None, store_qddot=self.record_every != 1,
                       path=log_path, dt=self.dt, every=self.record_every,
                       integrate_q=self.plant is None and not self.clip_to_limits)
        bar, task = self._progress_bar(n_nominal) if progress else (None, None)
        collecting = gc.isenabled()
        if self.pause_gc:
            gc.disable()
        sigint = _Sigint().install()
        self._last: tuple[int, np.ndarray, np.ndarray] | None
        fault = None
        stop: dict[str, np.ndarray] = {}
        try:
            self._last = (-1, q.copy(), np.zeros(nq))  # (tick, set-point, q̇) of the last command executed
            try:
                tau, cut = self._loop(q, fid, twist, reference, duration, n_nominal, n_max, rec, bar, task, sigint)
            except KeyboardInterrupt as exc:  # landed in the loop's own bookkeeping (no handler of ours)
                tau, cut = math.nan, self._interrupted_between(exc, rec)
            if cut is not None and cut.tick == 0 and cut.exception is not None and \
                    cut.outcome is not RunOutcome.INTERRUPTED:
                raise cut.exception  # nothing was commanded yet: the run did not start
            if cut is not None:
                fault, stop = self._stop(cut, reference is not None)
            else:
                stop = self._stop_at_end()
        finally:
            if sigint is not None:
                sigint.restore()
            if collecting:
                gc.enable()
            if bar is not None:
                bar.stop()
            self._last = None  # what the run held goes with it
        if fault is None:
            completed = (tau >= duration - 1e-9 * duration) if reference is not None else True
            outcome = RunOutcome.COMPLETED if completed else RunOutcome.LATE
        else:
            completed, outcome = False, fault.outcome

        # the monitor's distance: batched over the finished run (in chunks), not one per tick
        log = rec.finish(self.monitor, stop=stop, method=self._solver_name(), joint_names=self.arm.joint_names,
                         duration=float(duration), completed=bool(completed), rate=self.rate / self.record_every,
                         outcome=outcome, fault=fault)
        if fault is not None and fault.outcome is RunOutcome.INTERRUPTED:
            raise RunInterrupted(fault, log) from fault.exception
        return log

    def _interrupted_between(self, exc: KeyboardInterrupt, rec: Recorder) -> _Cut:
        """The cut for a KeyboardInterrupt outside the plant, the reference and the step: after the
        last command executed (``self._last``); a row recorded for a command never sent goes."""
        assert self._last is not None
        k, q_cmd, qdot = self._last
        if rec.rows > k // self.record_every + 1:
            rec.rollback()
        elif k % self.record_every == 0:
            rec.complete_plant_row(q_cmd)
        return _Cut(RunOutcome.INTERRUPTED, k + 1, math.nan, "KeyboardInterrupt",
                    f"interrupted (KeyboardInterrupt) at t = {(k + 1) * self.dt:.4f} s (tick {k + 1})", exc,
                    q_cmd, qdot)

    def _reset_plant(self, q: np.ndarray) -> np.ndarray:
        """The plant placed at ``q``; the q it measures (InputError naming the plant if unusable)."""
        state = self.plant.reset(q.copy())  # type: ignore[union-attr]
        try:
            return self.arm.check_q(np.array(state.q, dtype=float))
        except (InputError, TypeError, ValueError, AttributeError) as exc:  # AttributeError: no state (None)
            raise InputError(f"the plant ({type(self.plant).__name__}) reset to an unusable q: {exc}") from exc

    def _stop(self, cut: _Cut, has_reference: bool) -> tuple[RunFault, dict[str, np.ndarray]]:
        """Command the braking ramp from the last accepted command (module doc); the fault record
        and the stop's arrays for the log."""
        dt = self.dt
        status, sent, stop = self._command_ramp(cut.q_cmd, cut.qdot, cut.tick)
        exc = cut.exception
        fault = RunFault(outcome=cut.outcome, tick=cut.tick, time=cut.tick * dt,
                         reference_time=cut.tau if has_reference else math.nan, source=cut.source,
                         message=cut.message, exception_type="" if exc is None else type(exc).__name__,
                         stop=status, stop_duration=sent * dt, exception=exc)
        return fault, stop

    def _stop_at_end(self) -> dict[str, np.ndarray]:
        """A run that ended with the arm moving (its reference done, or late by ``max_delay``) brakes too: the
        ramp from its last command (module doc, "Faults"), in the log's stop arrays; nothing at rest."""
        assert self._last is not None
        k, q_cmd, qdot = self._last
        if not np.any(qdot):
            return {}
        return self._command_ramp(q_cmd, qdot, k + 1)[2]

    def _command_ramp(self, q_cmd: np.ndarray, qdot: np.ndarray,
                      tick: int) -> tuple[StopStatus, int, dict[str, np.ndarray]]:
        """The braking ramp from the command (``q_cmd``, ``qdot``) sent to the plant from ``tick`` on
        (:func:`~.stop.braking_ramp`); how it ended, how many ticks were sent and the log's stop arrays."""
        arm, dt, plant = self.arm, self.dt, self.plant
        Q, V = braking_ramp(q_cmd, qdot, dt, arm.acceleration_limit, arm.lower, arm.upper,
                            velocity_limit=arm.velocity_limit)
        if self.clip_to_limits:
            np.clip(Q, arm.lower, arm.upper, out=Q)
        status = StopStatus.STOPPED if len(Q) else StopStatus.AT_REST
        measured = []
        sent = len(Q)
        if plant is not None:
            for j in range(len(Q)):
                try:
                    state = plant.step(Q[j], V[j], dt)
                except KeyboardInterrupt:  # a second Ctrl-C: the ramp ends here
                    status, sent = StopStatus.INTERRUPTED, j
                    break
                except Exception:
                    status, sent = StopStatus.PLANT_UNRESPONSIVE, j
                    break
                measured.append(_measured_row(state, arm.nq))
        stop = {"stop_t": (tick + np.arange(sent)) * dt, "stop_q_command": Q[:sent].copy(),
                "stop_qdot_command": V[:sent].copy()}
        if plant is not None:
            stop["stop_q_measured"] = np.array(measured).reshape(sent, arm.nq)
        return status, sent, stop

    def _solver_name(self) -> str:
        """The solver's name for the log and the progress bar (its class name if it has none)."""
        return str(getattr(self.solver, "name", type(self.solver).__name__))

    @staticmethod
    def _run_duration(twist, duration: float | None) -> float:
        """The run's duration [s]: ``duration``, else the reference's (InputError if neither is usable)."""
        if not callable(twist):  # a Reference is callable too; checked first: its message is the one that helps
            hint = " (for a constant twist: ConstantTwist(start=arm.placement(q0), twist_value=...))" if isinstance(
                twist, (np.ndarray, list, tuple)) else ""
            raise InputTypeError(
                f"twist must be a Reference or a callable t -> 6-vector, got {type(twist).__name__}{hint}")
        if duration is None:
            duration = getattr(twist, "duration", None)
            if duration is None:
                raise InputError("duration is required when twist is a plain callable")
        return as_real(duration, "duration [s]", 0.0, low_open=True)

    def _progress_bar(self, n_nominal: int):
        """A started rich progress bar over the nominal steps and its task id."""
        from rich.progress import Progress

        bar = Progress(transient=True)
        bar.start()
        return bar, bar.add_task(f"planning ({self._solver_name()})", total=n_nominal)

    def _reset_solver(self, q: np.ndarray) -> None:
        """Clear what the solver carries over from the run before (:meth:`PNS.reset <pnskit.pns.solver.PNS.reset>`:
        the distance query's tracked foot points), where it has a ``reset()``: a run's log is a function of its
        own inputs. Where its ``reset`` takes the run's first configuration and period, the first step's query
        is primed there too (outside the loop, so that the first tick costs what the others do)."""
        reset = getattr(self.solver, "reset", None)
        if not callable(reset):
            return
        try:
            takes = {"q", "dt"} <= set(inspect.signature(reset).parameters)
        except (TypeError, ValueError):  # a builtin or a callable without a signature
            takes = False
        if takes:
            reset(q=q, dt=self.dt)
        else:
            reset()

    def _loop(self, q: np.ndarray, fid: int, twist: TwistSource, reference: Reference | None, duration: float,
              n_nominal: int, n_max: int, rec: Recorder, bar, task,
              sigint: _Sigint | None) -> tuple[float, _Cut | None]:
        """The control loop from ``q`` (module doc, steps 1–4) with task frame ``fid``, filling ``rec``;
        returns the final τ and, when a fault cut it short, where (``None`` otherwise)."""
        arm = self.arm
        dt = self.dt
        every = self.record_every
        step = self.solver.step
        stateful = _takes_state(step)
        shares_state = _takes_arm_state(self.solver)
        guided = reference is not None and _takes_preference(step)
        # a joint path whose tick (twist and joint preference) is one compiled call
        fused = guided and isinstance(reference, JointPath) and reference.fused
        cart = None  # the Cartesian preview, for a reference that knows no joint path
        if guided and self.preview is not None and reference.joint_preference(0.0, q) is None:  # type: ignore[union-attr]
            cart = CartesianPreview(arm, reference, fid, self.preview)  # type: ignore[arg-type]
        plant = self.plant
        call = self._step_call(step, stateful, fused, reference if guided else None, cart)
        tick = (self._path_tick(reference, step)
                if fused and stateful and shares_state and isinstance(reference, JointPath) else None)
        # what an exception in each part of a tick is: (outcome, part)
        in_kinematics, in_reference, in_step = ((RunOutcome.STEP_FAULT, "kinematics"),
                                                (RunOutcome.REFERENCE_FAULT, type(twist).__name__),
                                                (RunOutcome.STEP_FAULT, ""))
        watch = _FreezeWatch(self.frozen) if plant is not None and self.frozen is not None else None
        q_shape = (arm.nq,)
        q_cmd = q.copy()
        qdot_prev = np.zeros(arm.nq)
        p_d: Point | None = None
        tau = 0.0
        k = 0
        while True:
            if sigint is not None and sigint.raised:
                return tau, _Cut(RunOutcome.INTERRUPTED, k, tau, "SIGINT",
                                 f"interrupted (Ctrl-C) at t = {k * dt:.4f} s (tick {k})", None, q_cmd, qdot_prev)
            part = in_kinematics
            try:
                if not is_clean_vector(q, q_shape):  # a plant's q is checked on arrival: an overflow of q + q̇ dt
                    _check_measured(arm, q)
                # One kinematics pass per tick: the state's J and E's placement serve the
                # reference, the solver and the log.
                st = ArmState(arm, q, fid)
                if tick is not None:  # the path's sample and the step in one compiled call
                    part = in_step
                    xdot, p_d, res = tick(st, tau, qdot_prev)
                else:
                    part = in_reference
                    xdot, p_d, joint = _tick_of(reference, twist, tau, k * dt, st, fused)
                    part = in_step
                    q_in = st if shares_state else q
                    res = call(q_in, q, xdot, qdot_prev, tau, joint)
                qdot, s = _command_of(res, arm)
            except KeyboardInterrupt as exc:
                return tau, self._fault(RunOutcome.INTERRUPTED, k, tau, exc, q_cmd, qdot_prev, part[1] or "step")
            except Exception as exc:
                return tau, self._fault(part[0], k, tau, exc, q_cmd, qdot_prev, part[1])
            keep = k % every == 0
            if keep:
                self._record(rec, k * dt, tau, q, qdot, qdot_prev, xdot, s, res, st.translation, p_d)
            q_next = q_cmd + dt * qdot
            if self.clip_to_limits:
                np.clip(q_next, arm.lower, arm.upper, out=q_next)
            if plant is None:
                q_cmd = q = q_next
                self._last = (k, q_cmd, qdot)
            else:
                q_measured, cut = self._actuate(q_next, qdot, q_cmd, qdot_prev, rec, keep, k, tau,
                                                tau + s * dt if reference is not None else tau, q, watch)
                if cut is not None:
                    return cut.tau, cut
                q_cmd, q = q_next, q_measured
            qdot_prev = qdot
            done = (tau >= duration - 1e-9 * duration) if reference is not None else (k >= n_nominal - 1)
            k += 1
            if done or k >= n_max:
                return tau, None
            if reference is not None:
                tau += s * dt  # not clamped: the last sample may pass the end by < dt
            if bar is not None and k % 200 == 0:
                bar.update(task, completed=min(k, n_nominal))

    def _actuate(self, q_next: np.ndarray, qdot: np.ndarray, q_cmd: np.ndarray, qdot_prev: np.ndarray,
                 rec: Recorder, keep: bool, k: int, tau: float, tau_next: float, q: np.ndarray,
                 watch: _FreezeWatch | None) -> tuple[np.ndarray, _Cut | None]:
        """Send tick ``k``'s set-point ``q_next`` to the plant (step 4); the q measured next, or the cut.

        A step that raises was not executed: its row goes and the stop continues the last command
        (``q_cmd``, ``qdot_prev``). An unusable (or, by ``watch``, frozen: ``q`` was measured before)
        measurement serves the next tick, so it is that tick's fault (at ``tau_next``), after a command
        the plant did execute. With ``keep`` the plant's state goes to ``rec``.
        """
        assert self.plant is not None
        try:
            state = self.plant.step(q_next, qdot, self.dt)
            self._last = (k, q_next, qdot)  # executed (no call between: a signal cannot land in between)
        except KeyboardInterrupt as exc:
            if keep:
                rec.rollback()
            return q_cmd, self._fault(RunOutcome.INTERRUPTED, k, tau, exc, q_cmd, qdot_prev, "plant")
        except Exception as exc:
            if keep:
                rec.rollback()
            return q_cmd, self._fault(RunOutcome.PLANT_FAULT, k, tau, exc, q_cmd, qdot_prev, "plant")
        try:
            q_measured = np.array(state.q, dtype=float)
            if keep:
                rec.record_plant(q_next, state.qdot, state.effort, state.saturated)
            if not is_clean_vector(q_measured, (self.arm.nq,)):
                _check_measured(self.arm, q_measured)
            _check_reported(state, self.arm.nq)
        except Exception as exc:
            if keep:  # a state it could not record: the set-point, and NaN for what it measured
                rec.complete_plant_row(q_next)
            return q_cmd, self._fault(RunOutcome.PLANT_FAULT, k + 1, tau_next, exc, q_next, qdot, "measurement")
        if watch is not None and watch.frozen(q_measured, q, q_next, q_cmd):
            return q_cmd, self._frozen(k + 1, tau_next, q_next, qdot)
        return q_measured, None

    def _fault(self, outcome: RunOutcome, k: int, tau: float, exc: BaseException, q_cmd: np.ndarray,
               qdot: np.ndarray, part: str = "") -> _Cut:
        """The cut for an exception of the plant, the reference or the step at tick ``k`` (its message
        names the source and the time); ``q_cmd``, ``qdot``: the last command the plant accepted."""
        t = k * self.dt
        when = f"at t = {t:.4f} s (tick {k})"
        if outcome is RunOutcome.INTERRUPTED:
            source = f"KeyboardInterrupt in the {part}"
            message = f"interrupted (KeyboardInterrupt in the {part}) {when}"
        elif outcome is RunOutcome.PLANT_FAULT:
            source = f"plant {type(self.plant).__name__}"
            what = "raised in step" if part == "plant" else "reported an unusable measurement"
            message = f"the plant ({type(self.plant).__name__}) {what} {when}: {_describe(exc)}"
        elif outcome is RunOutcome.REFERENCE_FAULT:
            source = f"reference {part}"
            message = f"the reference ({part}) failed {when}: {_describe(exc)}"
        else:
            source = f"step {self._solver_name()}"
            where = f" ({part})" if part else ""
            message = f"the step of {self._solver_name()}{where} failed {when}: {_describe(exc)}"
        return _Cut(outcome, k, tau, source, message, exc, q_cmd, qdot)

    def _frozen(self, k: int, tau: float, q_cmd: np.ndarray, qdot: np.ndarray) -> _Cut:
        """The cut for a frozen measurement detected at tick ``k`` (:class:`FrozenMeasurement`)."""
        f = self.frozen
        assert f is not None
        name = type(self.plant).__name__
        message = (f"the plant ({name}) measured a frozen q: unchanged (within {f.tolerance:g}) for {f.ticks} ticks "
                   f"while the set-points moved, up to t = {k * self.dt:.4f} s (tick {k})")
        return _Cut(RunOutcome.PLANT_FAULT, k, tau, f"plant {name}", message, None, q_cmd, qdot)

    def _step_call(self, step, stateful: bool, fused: bool, reference: Reference | None,
                   cart: CartesianPreview | None) -> Callable:
        """The tick's call of the solver, ``(q_in, q, ẋ, q̇_prev, τ, joint) -> result``, chosen once per
        run: :meth:`_step` (with the reference's preview at the envelope's limits read as a function of
        τ, :meth:`~.reference.Reference.preview_reader`); for a fused joint path (its tick gives the
        joint path with the twist) the step itself, as :meth:`_step` would call it; ``step(q, ẋ)`` for a
        solver without the envelope's arguments."""
        if not stateful:
            return lambda q_in, q, xdot, qdot_prev, tau, joint: step(q_in, xdot)
        preview = None if reference is None else reference.preview_reader(*self._limits)
        if fused and preview is not None:
            dt = self.dt

            def direct(q_in, q, xdot, qdot_prev, tau, joint):
                return step(q_in, xdot, qdot_prev=qdot_prev, dt=dt, qdot_ref=joint[0], qdot_correction=joint[1],
                            scale_max=preview(tau))

            return direct
        return lambda q_in, q, xdot, qdot_prev, tau, joint: self._step(step, q_in, q, xdot, qdot_prev, reference,
                                                                       tau, cart, joint, preview)

    def _path_tick(self, reference: JointPath, step: Callable) -> Callable | None:
        """The tick ``(state, τ, q̇_prev) -> (ẋ, p_d, result)`` of a fused joint path for a solver with a one-call
        tick (:meth:`PNS.path_step <pnskit.pns.solver.PNS.path_step>`: the path's sample and the step in one
        compiled call), or ``None``. A tick the one call does not serve samples the path and calls ``step``
        as :meth:`_step_call`'s call for a fused path does (the preview read once a tick either way)."""
        path_step = getattr(self.solver, "path_step", None)
        if path_step is None:
            return None
        dt = self.dt
        size = reference.sample_size
        preview = reference.preview_reader(*self._limits)

        def tick(st: ArmState, tau: float, qdot_prev: np.ndarray):
            s_max = preview(tau)
            path = reference.tick_arguments(tau, st)
            if path is not None:
                sample = np.empty(size)
                res = path_step(st, path, sample, qdot_prev, dt, s_max)
                if res is not None:
                    xdot, p_d, _ = reference.unpack_tick(sample)
                    return xdot, p_d, res
            xdot, p_d, joint = reference.sample_state(tau, st)
            if not is_clean_vector(xdot, (6,)):
                xdot = as_vector(xdot, 6, f"its twist at τ = {tau:.4f} s")
            return xdot, p_d, step(st, xdot, qdot_prev=qdot_prev, dt=dt, qdot_ref=joint[0], qdot_correction=joint[1],
                                   scale_max=s_max)

        return tick

    def _step(self, step, q_in, q: np.ndarray, xdot: np.ndarray, qdot_prev: np.ndarray, reference: Reference | None,
              tau: float, cart: CartesianPreview | None = None,
              joint: tuple[np.ndarray, np.ndarray] | None = None, preview: Callable[[float], float] | None = None):
        """A control step; with a reference that knows its joint path, that path to track (scaled with
        the task) and its preview of the path speed (module doc, step 2); with one that knows none,
        the Cartesian preview's bound (``cart``). ``joint``: the path's sample of this tick when the
        reference gave it with the twist (:meth:`JointPath.sample <.reference.JointPath.sample>`).
        ``preview``: the reference's :meth:`~.reference.Reference.preview_reader` at the envelope's limits."""
        if reference is None:
            return step(q_in, xdot, qdot_prev=qdot_prev, dt=self.dt)
        s_max = preview(tau) if preview is not None else reference.preview_scale(tau, *self._limits)
        if joint is None:
            joint = reference.joint_preference(tau, q)
        if joint is None:
            if cart is not None:
                s_max = min(s_max, cart.scale(tau, q))
            return step(q_in, xdot, qdot_prev=qdot_prev, dt=self.dt, scale_max=s_max)
        return step(q_in, xdot, qdot_prev=qdot_prev, dt=self.dt, qdot_ref=joint[0], qdot_correction=joint[1],
                    scale_max=s_max)

    def _record(self, rec: Recorder, t: float, tau: float, q: np.ndarray, qdot: np.ndarray, qdot_prev: np.ndarray,
                xdot: np.ndarray, s: float, res, position: np.ndarray, p_d: Point | None) -> None:
        """One kept sample of the log (step 5); ``p_d`` is the reference's desired position (None: a bare twist)."""
        if p_d is not None:  # on Python floats: numpy's p_d − p, then the same sum
            a0, a1, a2 = p_d.tolist() if isinstance(p_d, np.ndarray) else map(float, p_d)
            b0, b1, b2 = position.tolist()
            e0, e1, e2 = a0 - b0, a1 - b1, a2 - b2
            track = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        else:
            track = math.nan
        qddot = (qdot - qdot_prev) * self.rate if self.record_every != 1 else None
        e_task = res.jacobian.dot(qdot) - s * xdot
        # ‖e‖ as numpy's norm computes it for a vector (√(e·e)), without its dispatch
        rec.record(t, tau, q, qdot, qddot, res.singular_values, xdot, math.sqrt(float(e_task.dot(e_task))), s,
                   position, track, res.active_constraints, res.dropped_constraints)
