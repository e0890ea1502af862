"""A fault mid-run: the planner stops inside the envelope and keeps the log up to the fault.

Faults are injected at seeded ticks by a plant (it raises, reports NaN, freezes its measurement,
raises KeyboardInterrupt or sends SIGINT), a reference and a solver that fail. The evidence is
independent of the planner: the plant records every set-point it accepted, the envelope is checked
on those by finite differences (``oracles.envelope``), and the rows before the fault are compared
with those of the same run without a fault.
"""

from __future__ import annotations

import math
import signal

import numpy as np
import pytest

import pnskit
from oracles import envelope
from pnskit.control import Log, Planner, StraightLine
from pnskit.control.outcome import FrozenMeasurement, RunFaultError, RunInterrupted, RunOutcome, StopStatus
from pnskit.control.plant import KinematicPlant
from pnskit.control.stop import braking_ramp

Q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
RATE = 1000.0
DT = 1.0 / RATE
RNG = np.random.default_rng(2126)
#: Seeded fault ticks, in the line's fast middle (it runs 0.8 s at full speed from 0.1 s).
TICKS = {name: int(RNG.integers(250, 650)) for name in ("raise", "nan", "frozen", "reference", "step", "kbd")}


class FaultyPlant(KinematicPlant):
    """The ideal plant with a fault injected at step call ``at`` (the planner's tick of the command).

    kind: "raise" (RuntimeError("encoder lost") once), "dead" (raises from ``at`` on), "nan" (joint
    UA measured NaN from ``at`` on), "frozen" (the measurement of ``at − 1`` from ``at`` on),
    "kbd" (KeyboardInterrupt once), "sigint" (SIGINT to this process once, the step completes).
    ``accepted``: every (q_cmd, qdot_cmd) it executed.
    """

    def __init__(self, nq: int, kind: str, at: int) -> None:
        super().__init__(nq)
        self.kind, self.at, self.calls = kind, at, 0
        self.accepted: list[tuple[np.ndarray, np.ndarray]] = []
        self._held = None

    def step(self, q_cmd, qdot_cmd, dt):
        j = self.calls
        self.calls += 1
        if (j == self.at and self.kind == "raise") or (j >= self.at and self.kind == "dead"):
            raise RuntimeError("encoder lost")
        if j == self.at and self.kind == "kbd":
            raise KeyboardInterrupt
        state = super().step(q_cmd, qdot_cmd, dt)
        self.accepted.append((state.q.copy(), state.qdot.copy()))
        if (j == self.at and self.kind == "sigint") or (self.kind == "sigint2" and j in (self.at, self.at + 5)):
            signal.raise_signal(signal.SIGINT)  # the second one: the planner's handler raises here
        if j >= self.at and self.kind == "nan":
            q = state.q.copy()
            q[3] = math.nan
            return type(state)(q=q, qdot=state.qdot, effort=state.effort, saturated=state.saturated)
        if self.kind == "frozen":
            if j == self.at - 1:
                self._held = state.q.copy()
            if j >= self.at:
                return type(state)(q=self._held.copy(), qdot=state.qdot, effort=state.effort,
                                   saturated=state.saturated)
        return state


class FailingReference(StraightLine):
    """A straight line whose ``command_at`` raises at its ``at``-th call (one call per tick)."""

    def __init__(self, *args, at: int, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.at, self.calls = at, 0

    def command_at(self, t, position, rotation):
        self.calls += 1
        if self.calls - 1 == self.at:
            raise ZeroDivisionError("bad knot")
        return super().command_at(t, position, rotation)


class FailingSolver:
    """PNS whose step returns a NaN q̇ at call ``at``."""

    def __init__(self, arm, at: int) -> None:
        self.pns, self.at, self.calls = pnskit.PNS(arm), at, 0
        self.name = "FailingSolver"

    def step(self, q, xdot, qdot_prev=None, dt=None, qdot_ref=None, **kw):  # the planner passes what PNS takes
        if qdot_ref is not None:
            kw["qdot_ref"] = qdot_ref
        res = self.pns.step(q, xdot, qdot_prev=qdot_prev, dt=dt, **kw)
        self.calls += 1
        if self.calls - 1 == self.at:
            bad = res.qdot.copy()
            bad[2] = math.nan
            return type("R", (), {"qdot": bad, "task_scale": res.task_scale})()
        return res

    def build_problem(self, *a, **kw):  # marks it as taking an ArmState, as PNS does
        return self.pns.build_problem(*a, **kw)


def line(arm, cls=StraightLine, **kw):
    """1 s along a 0.16 m line at full speed between quintic ramps (E at 0.2 m/s)."""
    return cls(duration=1.0, start=arm.placement(Q0), end=arm.position(Q0) + [0.0, 0.16, 0.0], gain=50.0, **kw)


@pytest.fixture(autouse=True)
def python_sigint():
    """Ctrl-C as Python sets it up. A process started in the background of a shell inherits SIGINT
    ignored; the Planner then (rightly) leaves it alone, and these tests would test nothing."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.fixture(scope="module")
def clean(arm):
    """The run without a fault (its rows are what a faulted run must keep)."""
    return Planner(arm, pnskit.PNS(arm), plant=KinematicPlant(arm.nq)).run(Q0, line(arm))


def commanded(plant: FaultyPlant) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plant's record: times, set-points (q0 first) and velocities it executed."""
    Q = np.vstack([Q0] + [q for q, _ in plant.accepted])
    V = np.vstack([np.zeros(len(Q0))] + [v for _, v in plant.accepted])
    return np.arange(len(Q)) * DT, Q, V


def assert_stopped_in_envelope(arm, log: Log, plant: FaultyPlant) -> None:
    """The set-points the plant executed (before the fault and the stop) keep the speed, acceleration
    and position limits, brake at an acceleration limit, and end at rest; the log's stop is what it got."""
    t, Q, V = commanded(plant)
    speed, acc, inside = envelope(arm, t, Q)
    assert speed <= 1.0 + 1e-9 and acc <= 1.0 + 1e-6 and inside, (speed, acc, inside)
    n = len(log.stop_t)
    assert n > 5 and log.fault.stop is StopStatus.STOPPED
    np.testing.assert_array_equal(Q[-n:], log.stop_q_command)
    np.testing.assert_array_equal(V[-n:], log.stop_qdot_command)
    assert not V[-1].any()  # at rest
    # the braking is at the limit: the joint that needs longest decelerates at its a_i
    brake = np.abs(np.diff(V[-n - 1:], axis=0)) / (arm.acceleration_limit * DT)
    assert 0.9 < brake.max() <= 1.0 + 1e-9
    # on the path: the stop's velocities are parallel to the last command before it
    v0 = V[-n - 1]
    for v in log.stop_qdot_command[:-1]:
        np.testing.assert_allclose(v / np.linalg.norm(v), v0 / np.linalg.norm(v0), atol=1e-12)
    np.testing.assert_allclose(log.stop_t, log.fault.time + DT * np.arange(n), rtol=0, atol=1e-12)


def assert_rows_kept(log: Log, clean: Log, n: int) -> None:
    """The log holds exactly the first ``n`` ticks of the run without a fault, bit for bit."""
    assert len(log) == n == log.fault.tick
    for name in ("t", "q", "qdot", "reference_time", "task_scale", "singular_values", "q_command"):
        np.testing.assert_array_equal(getattr(log, name), getattr(clean, name)[:n], err_msg=name)
    assert not log.completed and log.outcome.is_fault
    assert log.fault.time == pytest.approx(n * DT, abs=1e-12)


def test_a_plant_that_raises_keeps_the_log_and_stops_in_the_envelope(arm, clean):
    at = TICKS["raise"]
    plant = FaultyPlant(arm.nq, "raise", at)
    log = Planner(arm, pnskit.PNS(arm), plant=plant).run(Q0, line(arm))
    assert log.outcome is RunOutcome.PLANT_FAULT
    assert_rows_kept(log, clean, at)  # the refused command's tick is not in the log
    f = log.fault
    assert isinstance(f.exception, RuntimeError) and f.exception_type == "RuntimeError"
    assert "encoder lost" in f.message and "FaultyPlant" in f.message and f"tick {at}" in f.message
    assert f"t = {at * DT:.4f} s" in f.message and f.source == "plant FaultyPlant"
    assert f.reference_time == pytest.approx(clean.reference_time[at], abs=1e-12)
    assert_stopped_in_envelope(arm, log, plant)
    # the stop continues the last accepted command: the plant got ticks 0 … at−1, then the ramp
    assert len(plant.accepted) == at + len(log.stop_t)
    np.testing.assert_array_equal(log.stop_q_measured, log.stop_q_command)
    # and on request, it raises, chained to the plant's exception
    with pytest.raises(RunFaultError, match="encoder lost") as info:
        log.raise_for_fault()
    assert info.value.__cause__ is f.exception and info.value.log is log


def test_nan_from_the_plant_names_the_plant_the_joint_and_the_time(arm, clean):
    at = TICKS["nan"]
    plant = FaultyPlant(arm.nq, "nan", at)
    log = Planner(arm, pnskit.PNS(arm), plant=plant).run(Q0, line(arm))
    assert log.outcome is RunOutcome.PLANT_FAULT
    assert_rows_kept(log, clean, at + 1)  # command `at` was executed; its measurement serves tick at+1
    msg = log.fault.message
    assert "FaultyPlant" in msg and "UA=nan" in msg and f"t = {(at + 1) * DT:.4f} s" in msg, msg
    assert log.fault.exception_type == "InputError"
    assert_stopped_in_envelope(arm, log, plant)


def test_a_frozen_measurement_is_a_plant_fault_after_the_stated_ticks(arm, clean):
    at = TICKS["frozen"]
    plant = FaultyPlant(arm.nq, "frozen", at)
    watch = FrozenMeasurement(ticks=7)
    log = Planner(arm, pnskit.PNS(arm), plant=plant, frozen=watch).run(Q0, line(arm))
    assert log.outcome is RunOutcome.PLANT_FAULT and "frozen" in log.fault.message
    # measurements of ticks at … at+6 equal the one before: the 7th frozen tick ends the run
    assert log.fault.tick == at + watch.ticks
    assert len(log) == at + watch.ticks
    n = at + 1  # the rows before the first frozen measurement is used are the clean run's
    for name in ("q", "qdot", "q_command"):
        np.testing.assert_array_equal(getattr(log, name)[:n], getattr(clean, name)[:n], err_msg=name)
    assert_stopped_in_envelope(arm, log, plant)
    # the watch off, the same plant runs to the end (on a frozen q: the solver does not know)
    plant = FaultyPlant(arm.nq, "frozen", at)
    assert Planner(arm, pnskit.PNS(arm), plant=plant, frozen=None).run(Q0, line(arm)).outcome in (
        RunOutcome.COMPLETED, RunOutcome.LATE)


def test_a_plant_at_rest_is_not_frozen(arm):
    """Set-points that do not move (a twist of zero) with a measurement that does not either."""
    log = Planner(arm, pnskit.PNS(arm), plant=KinematicPlant(arm.nq), frozen=FrozenMeasurement(ticks=1)).run(
        Q0, lambda t: np.zeros(6), duration=0.05)
    assert log.outcome is RunOutcome.COMPLETED and log.completed and log.fault is None


def test_a_reference_that_raises_and_a_step_that_gives_nan(arm, clean):
    at = TICKS["reference"]
    plant = FaultyPlant(arm.nq, "none", -1)
    log = Planner(arm, pnskit.PNS(arm), plant=plant).run(Q0, line(arm, FailingReference, at=at))
    assert log.outcome is RunOutcome.REFERENCE_FAULT
    assert_rows_kept(log, clean, at)
    assert "FailingReference" in log.fault.message and "bad knot" in log.fault.message
    assert isinstance(log.fault.exception, ZeroDivisionError)
    assert_stopped_in_envelope(arm, log, plant)

    at = TICKS["step"]
    plant = FaultyPlant(arm.nq, "none", -1)
    log = Planner(arm, FailingSolver(arm, at), plant=plant).run(Q0, line(arm))
    assert log.outcome is RunOutcome.STEP_FAULT
    assert_rows_kept(log, clean, at)
    assert "FailingSolver" in log.fault.message and "SH=nan" in log.fault.message
    assert_stopped_in_envelope(arm, log, plant)


def test_a_kinematic_run_stops_too(arm):
    """Without a plant the stop is the ideal arm's: the log's q and the stop's set-points."""
    at = TICKS["reference"]
    log = Planner(arm, pnskit.PNS(arm)).run(Q0, line(arm, FailingReference, at=at))
    assert log.outcome is RunOutcome.REFERENCE_FAULT and len(log) == at
    Q = np.vstack([log.q, log.q[-1] + DT * log.qdot[-1], log.stop_q_command])
    speed, acc, inside = envelope(arm, np.arange(len(Q)) * DT, Q)
    assert speed <= 1.0 + 1e-9 and acc <= 1.0 + 1e-6 and inside
    assert not log.stop_qdot_command[-1].any() and log.stop_q_measured.size == 0


def test_a_dead_plant_ends_the_stop_at_once(arm):
    at = TICKS["raise"]
    plant = FaultyPlant(arm.nq, "dead", at)
    log = Planner(arm, pnskit.PNS(arm), plant=plant).run(Q0, line(arm))
    assert log.outcome is RunOutcome.PLANT_FAULT and len(log) == at
    assert log.fault.stop is StopStatus.PLANT_UNRESPONSIVE and len(log.stop_t) == 0


@pytest.mark.parametrize("kind", ["kbd", "sigint"])
def test_keyboard_interrupt_stops_then_raises_with_the_log(arm, clean, kind):
    at = TICKS["kbd"]
    plant = FaultyPlant(arm.nq, kind, at)
    with pytest.raises(KeyboardInterrupt) as info:
        Planner(arm, pnskit.PNS(arm), plant=plant).run(Q0, line(arm))
    exc = info.value
    assert isinstance(exc, RunInterrupted) and exc.log.fault is exc.fault
    log = exc.log
    assert log.outcome is RunOutcome.INTERRUPTED
    # a KeyboardInterrupt in the plant's step: not executed; SIGINT: seen at the next tick boundary
    assert_rows_kept(log, clean, at if kind == "kbd" else at + 1)
    assert exc.fault.source == ("KeyboardInterrupt in the plant" if kind == "kbd" else "SIGINT")
    assert_stopped_in_envelope(arm, log, plant)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handler is given back


def test_a_spooled_log_reads_back_after_a_fault(arm, tmp_path):
    at = TICKS["nan"]
    plant = FaultyPlant(arm.nq, "nan", at)
    log = Planner(arm, pnskit.PNS(arm), plant=plant).run(Q0, line(arm), log_path=tmp_path / "spool")
    assert log.outcome is RunOutcome.PLANT_FAULT and isinstance(log.q, np.memmap)
    assert not [p.name for p in (tmp_path / "spool").iterdir() if p.name.startswith(("chunk", "meta.json."))]
    for back in (Log.load(tmp_path / "spool"), Log.load(log.save(tmp_path / "copy.npz"))):
        assert back.outcome is RunOutcome.PLANT_FAULT and back.fault == log.fault and not back.completed
        assert back.fault.exception is None and back.fault.exception_type == "InputError"
        for name in ("t", "q", "qdot", "q_command", "stop_t", "stop_q_command", "stop_qdot_command",
                     "stop_q_measured"):
            np.testing.assert_array_equal(np.asarray(getattr(back, name)), np.asarray(getattr(log, name)),
                                          err_msg=name)
    # interrupted, the spool is complete as well
    plant = FaultyPlant(arm.nq, "kbd", at)
    with pytest.raises(RunInterrupted):
        Planner(arm, pnskit.PNS(arm), plant=plant).run(Q0, line(arm), log_path=tmp_path / "kbd")
    back = Log.load(tmp_path / "kbd")
    assert back.outcome is RunOutcome.INTERRUPTED and len(back) == at and len(back.stop_t) > 5


def test_braking_ramp_brakes_a_joint_near_its_limit_alone():
    """Independent check of the ramp: per-tick velocity change ≤ a Δt, speeds never rise, within the
    limits, at rest at the end; the joint whose proportional ramp would cross its limit brakes alone."""
    a = np.array([2.0, 4.0, 8.0])
    v0 = np.array([1.0, -1.0, 0.5])
    lower, upper = -np.ones(3), np.ones(3)
    room = 0.5 ** 2 / (2 * 8.0) + 1e-4  # joint 2: just its own braking distance to the limit
    q0 = np.array([0.0, 0.0, 1.0 - room])
    Q, V = braking_ramp(q0, v0, DT, a, lower, upper)
    assert len(Q) == math.ceil(1.0 / (2.0 * DT))  # joint 0 takes longest: |v0|/a = 0.5 s
    dV = np.abs(np.diff(np.vstack([v0, V]), axis=0))
    assert (dV <= a * DT * (1 + 1e-9)).all() and (np.abs(V) <= np.abs(v0) + 1e-15).all()
    assert (Q <= upper).all() and (Q >= lower).all() and not V[-1].any()
    np.testing.assert_allclose(np.diff(np.vstack([q0, Q]), axis=0) / DT, V, atol=1e-12)
    # joints 0 and 1 stay proportional; joint 2 stopped in its own ⌈0.5/(8Δt)⌉ ticks
    np.testing.assert_allclose(V[:, 1], -V[:, 0], atol=1e-15)
    assert np.flatnonzero(V[:, 2]).max() + 1 < math.ceil(0.5 / (8.0 * DT))
    # proportionally it would have crossed the limit
    n = len(Q)
    assert q0[2] + DT * v0[2] * (n - 1) / 2 > upper[2]
    assert braking_ramp(q0, np.zeros(3), DT, a, lower, upper)[0].shape == (0, 3)


def test_an_interrupt_between_the_calls_stops_after_the_last_command_executed(arm, clean, monkeypatch):
    """A KeyboardInterrupt in the loop's own bookkeeping (no SIGINT handler of the planner's: here
    in the recorder, after the plant executed the tick's command) still stops from that command."""
    import pnskit.control.log as log_module

    at = TICKS["kbd"]
    calls = []
    original = log_module.Recorder.record_plant

    def record_plant(self, *args):
        calls.append(1)
        if len(calls) - 1 == at:
            raise KeyboardInterrupt
        original(self, *args)

    monkeypatch.setattr(log_module.Recorder, "record_plant", record_plant)
    plant = FaultyPlant(arm.nq, "none", -1)
    with pytest.raises(RunInterrupted) as info:
        Planner(arm, pnskit.PNS(arm), plant=plant).run(Q0, line(arm))
    log = info.value.log
    assert log.fault.source == "KeyboardInterrupt" and log.fault.tick == at + 1 and len(log) == at + 1
    np.testing.assert_array_equal(log.q, clean.q[:at + 1])
    np.testing.assert_array_equal(log.q_command, clean.q_command[:at + 1])  # the row cut short: completed
    assert np.isnan(log.qdot_measured[-1]).all() and np.isfinite(log.qdot_measured[:-1]).all()
    assert_stopped_in_envelope(arm, log, plant)


def test_a_second_ctrl_c_ends_the_stop_early(arm):
    at = TICKS["kbd"]
    plant = FaultyPlant(arm.nq, "sigint2", at)
    with pytest.raises(RunInterrupted) as info:
        Planner(arm, pnskit.PNS(arm), plant=plant).run(Q0, line(arm))
    log = info.value.log
    assert log.fault.stop is StopStatus.INTERRUPTED and len(log) == at + 1
    # ticks at+1 … at+4 of the ramp were executed; the 5th raised in the plant's step, after executing it
    assert len(log.stop_t) == 4 and len(plant.accepted) == at + 1 + 5
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_decimated_log_keeps_the_rows_before_the_fault(arm, clean):
    at = TICKS["nan"]
    log = Planner(arm, pnskit.PNS(arm), plant=FaultyPlant(arm.nq, "nan", at), record_every=3).run(Q0, line(arm))
    assert log.fault.tick == at + 1 and len(log) == at // 3 + 1
    np.testing.assert_array_equal(log.q, clean.q[:at + 1:3])


def test_mujoco_follows_the_stop(arm):
    """On the dynamic arm the ramp is executed by the servos: the measured q follows the set-points
    and the arm comes to rest (measured q̇ ≈ 0 at the end of the ramp)."""
    pytest.importorskip("mujoco", reason="pnskit.sim needs the optional extra pnskit[sim]")
    from pnskit.sim import MujocoPlant

    class LosesEncoders(MujocoPlant):
        calls = 0

        def step(self, q_cmd, qdot_cmd, dt):
            self.calls += 1
            if self.calls == 301:
                raise RuntimeError("encoder lost")
            return super().step(q_cmd, qdot_cmd, dt)

    plant = LosesEncoders(arm)
    log = Planner(arm, pnskit.PNS(arm), plant=plant).run(Q0, line(arm))
    assert log.outcome is RunOutcome.PLANT_FAULT and len(log) == 300 and log.fault.stop is StopStatus.STOPPED
    assert len(log.stop_t) > 5
    gap = np.abs(log.stop_q_measured - log.stop_q_command).max()
    assert gap < 1e-3, gap
    assert np.abs(plant.data.qvel).max() < 5e-3, plant.data.qvel  # at rest (from 0.28 rad/s), within the servo lag


def test_a_program_that_ignores_ctrl_c_keeps_it_ignored(arm):
    """A program's own SIGINT disposition (here: ignored) is left alone by the run, and given back as it was."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    log = Planner(arm, pnskit.PNS(arm)).run(Q0, line(arm))
    assert log.outcome is RunOutcome.COMPLETED and signal.getsignal(signal.SIGINT) is signal.SIG_IGN


def _assert_stop_inside_envelope(arm, log, plant=None):
    V = np.asarray(log.stop_qdot_command)
    Q = np.asarray(log.stop_q_command)
    v0 = log.qdot[-1]
    assert len(V) and not V[-1].any()  # at rest at the end
    assert (np.abs(V) <= arm.velocity_limit * (1 + 1e-9)).all()
    dV = np.abs(np.diff(np.vstack([v0, V]), axis=0)) / DT
    assert (dV <= arm.acceleration_limit * (1 + 1e-9)).all()
    assert (Q >= arm.lower - 1e-12).all() and (Q <= arm.upper + 1e-12).all()
    if plant is not None:  # the plant executed the ramp after the run's last command
        np.testing.assert_array_equal(np.array([a for a, _ in plant.accepted[-len(V):]]), Q)


def test_a_run_that_ends_late_and_moving_brakes_inside_the_envelope(arm):
    """``max_delay`` runs out while the arm moves (a line too fast to finish): the run ends ``LATE`` with no fault,
    and the braking ramp from its last command is commanded and logged (it used to end at speed)."""
    plant = FaultyPlant(arm.nq, "none", -1)
    M = arm.placement(Q0)
    fast = StraightLine(duration=0.2, start=M, end=M.translation + np.array([0.0, 0.3, -0.1]), gain=10.0)
    log = Planner(arm, pnskit.PNS(arm, avoid_singularities=True), plant=plant, max_delay=0.1).run(Q0, fast)
    assert log.outcome is RunOutcome.LATE and log.fault is None
    assert np.abs(log.qdot[-1]).max() > 0.05  # it was moving
    assert log.stop_t[0] == pytest.approx(log.t[-1] + DT, abs=1e-12)
    _assert_stop_inside_envelope(arm, log, plant)


def test_the_stop_after_a_command_over_the_speed_limits_starts_inside_them():
    """After a baseline's command at many times the speed limit the ramp starts from it scaled into the speed box
    (the direction kept) and brakes at the acceleration limit from there: inside the speed limits on every stop
    tick, the tick count of a stop from the speed limit (it braked for seconds at the old speed before)."""
    a, v = np.array([2.0, 4.0]), np.array([1.0, 0.5])
    v0 = np.array([31.0, -4.0])  # 31× and 8× the limits
    Q, V = braking_ramp(np.zeros(2), v0, DT, a, -np.full(2, 100.0), np.full(2, 100.0), velocity_limit=v)
    assert (np.abs(V) <= v * (1 + 1e-12)).all() and not V[-1].any()
    np.testing.assert_allclose(V[0] / np.linalg.norm(V[0]), v0 / np.linalg.norm(v0))  # the direction kept
    assert len(Q) == math.ceil(31.0 / 31.0 / (2.0 * DT))  # joint 0 from 1 rad/s at 2 rad/s²: 0.5 s
    dV = np.abs(np.diff(V, axis=0))
    assert (dV <= a * DT * (1 + 1e-9)).all()  # after the first tick, the acceleration limits
    inside = np.array([0.5, -0.25])
    np.testing.assert_array_equal(braking_ramp(np.zeros(2), inside, DT, a, -np.ones(2), np.ones(2), velocity_limit=v)[1],
                                  braking_ramp(np.zeros(2), inside, DT, a, -np.ones(2), np.ones(2))[1])


def test_a_baselines_fault_at_many_times_the_speed_limit_stops_inside_it():
    """The probe's case: a PseudoInverse run (no envelope) driven past the speed limits by a fast line, its plant
    failing mid-run: the stop is inside the speed limits from its first tick and brakes at the acceleration
    limits after it (before: 19.6 s of ramp from this 39x command; the probe's case braked 15.6 s at up to 14.9x)."""
    ur5 = pnskit.load_robot("ur5")
    q0 = np.array([3.0836, -0.6182, 1.205, 3.2603, -3.681, -2.1124])  # the probe's seeded start (5700)
    d = np.array([-0.4225, -0.583, -0.694])
    M = ur5.placement(q0)
    fast = StraightLine(duration=1.0, start=M, end=M.translation + 0.5 * d, gain=100.0)
    plant = FaultyPlant(ur5.nq, "raise", 600)
    log = Planner(ur5, pnskit.PseudoInverse(ur5), plant=plant).run(q0, fast)
    assert log.outcome is RunOutcome.PLANT_FAULT
    assert (np.abs(log.qdot[-1]) / ur5.velocity_limit).max() > 2.0  # the case: the last command far over them
    V = np.asarray(log.stop_qdot_command)
    assert len(V) and not V[-1].any()
    assert (np.abs(V) <= ur5.velocity_limit * (1 + 1e-9)).all()
    # no longer than a stop from the speed limits (from the 39x command: 19 646 ticks, 19.6 s, before)
    assert len(V) <= int(np.ceil(np.max(ur5.velocity_limit / (ur5.acceleration_limit * DT))))
    dV = np.abs(np.diff(V, axis=0)) / DT
    over = ~((np.asarray(log.stop_q_command) > ur5.lower) & (np.asarray(log.stop_q_command) < ur5.upper)).all(axis=1)
    assert (dV[~over[1:]] <= ur5.acceleration_limit * (1 + 1e-9)).all()  # clamped ticks aside (a joint out of range)
