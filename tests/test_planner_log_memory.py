"""The planner's log: a bounded footprint per recorded step, and a spooled log equal to the in-memory one."""

from __future__ import annotations

import tracemalloc
from dataclasses import fields

import numpy as np
import pytest

import pnskit
import pnskit.control.log as log_module
from pnskit.control import Log, Planner
from pnskit.control.log import Labels
from pnskit.scenarios import make_scenario, make_solver

Q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
XDOT = np.array([0.0, 0.02, 0.0, 0.0, 0.0, 0.0])


def row_floats(nq: int, n_sv: int, qddot: bool, t: bool = True, tau: bool = True, q: bool = True) -> int:
    """float64 values a recorded step keeps, read off Log's per-step fields.

    task_error, task_scale, tracking_error, distance: 1 each; t, reference_time: 1 each when
    stored (not a rule); q (when stored), qdot: nq each (+ qddot when stored: steps skipped);
    singular_values: n_sv; xdot: 6; position: 3.
    """
    return 4 + int(t) + int(tau) + (nq if q else 0) + nq + (nq if qddot else 0) + n_sv + 6 + 3


#: Bytes of the three string fields per step: a uint16 code each at most (few distinct labels).
LABEL_BYTES = 3 * 2


def _twist(t):
    return XDOT


@pytest.fixture()
def small_blocks(monkeypatch):
    """Monitor blocks and spool chunks of a few hundred steps, so short runs span several."""
    monkeypatch.setattr(log_module, "MONITOR_CHUNK_ROWS", 250)
    monkeypatch.setattr(log_module, "SPOOL_CHUNK_ROWS", 500)


@pytest.mark.parametrize("every", [1, 4])
def test_bytes_per_recorded_step_are_the_fields(arm, every):
    sc = make_scenario("joint_limit", arm)
    log = Planner(arm, make_solver("pns", arm, sc.q0), record_every=every).run(sc.q0, sc.reference)
    n = len(log)
    assert n == (4000 // every) + 1 and any(log.active_constraints)  # rows are enforced: labels are kept
    kept_all = every == 1  # then τ and the ideal plant's q are rules; t always is
    bound = 8 * row_floats(arm.nq, 6, qddot=not kept_all, t=False, tau=not kept_all, q=not kept_all) + LABEL_BYTES
    table_bytes = sum(len(s.encode()) for f in log_module.LABEL_FIELDS for s in getattr(log, f).table)
    assert log.nbytes <= n * bound + table_bytes, (log.nbytes / n, bound)
    # every array holds exactly its rows: nothing of the preallocation is kept behind a view
    assert isinstance(log.stored("t"), log_module.Ticks)
    for name in ("q", "reference_time"):
        assert isinstance(log.stored(name), log_module.Integral if kept_all else np.ndarray), name
    for f in fields(Log):
        v = log.stored(f.name)
        v = v.codes if isinstance(v, Labels) else v
        if isinstance(v, np.ndarray) and v.size:
            rows = len(log.stop_t) if f.name.startswith("stop_") else n  # the stop's own ticks (the arm was moving)
            assert len(v) == rows and (v.base is None or v.base.nbytes == v.nbytes), f.name
    # a derived q̈ is the planner's (q̇[k] − q̇[k−1])·rate from rest
    qd = np.vstack([np.zeros(arm.nq), log.qdot])
    if every == 1:
        assert log.__dict__["_qddot"] is None
        np.testing.assert_array_equal(log.qddot, (qd[1:] - qd[:-1]) * 1000.0)
    else:
        assert log.__dict__["_qddot"].shape == (n, arm.nq)


def _traced_run(arm, duration, log_path=None):
    planner = Planner(arm, pnskit.PNS(arm))
    tracemalloc.start()
    try:
        log = planner.run(Q0, _twist, duration, log_path=log_path)
        current, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return log, current, peak


def test_run_memory_grows_only_with_the_log(arm, tmp_path, small_blocks):
    """Three times the duration: the run's peak grows by at most the log's bytes per extra step,
    in memory; spooled to disk it does not grow (bar the labels' codes)."""
    short, _, peak_short = _traced_run(arm, 1.0)
    long, _, peak_long = _traced_run(arm, 3.0)
    extra = len(long) - len(short)
    assert extra == 2000
    per_step = (peak_long - peak_short) / extra
    # the log itself (its label codes are a byte each here; τ of a bare twist is stored, t and q are rules)
    assert per_step <= 8 * row_floats(arm.nq, 6, qddot=False, t=False, q=False) + LABEL_BYTES, per_step
    s_short, _, speak_short = _traced_run(arm, 1.0, tmp_path / "a")
    s_long, _, speak_long = _traced_run(arm, 3.0, tmp_path / "b")
    assert len(s_long) == len(long) and isinstance(s_long.q, np.memmap)
    assert (speak_long - speak_short) / extra <= 16, (speak_long - speak_short) / extra


def _assert_logs_equal(a: Log, b: Log):
    for f in fields(Log):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(np.asarray(y), x, err_msg=f.name)
        elif isinstance(x, Labels):
            assert list(y) == list(x), f.name
        else:
            assert y == x or (x != x and y != y), f.name


@pytest.mark.parametrize("every", [1, 3])
def test_spooled_log_reloads_equal_to_the_in_memory_one(arm, tmp_path, small_blocks, every):
    sc = make_scenario("joint_limit", arm)

    def run(**kw):
        return Planner(arm, make_solver("pns", arm, sc.q0), record_every=every).run(sc.q0, sc.reference, **kw)

    mem = run()
    spooled = run(log_path=tmp_path / "spool")
    assert len(mem) > 2 * log_module.SPOOL_CHUNK_ROWS // every  # several chunks were written
    assert sorted(p.name for p in (tmp_path / "spool").iterdir() if p.name.startswith("chunk")) == []
    for back in (spooled, Log.load(tmp_path / "spool"), Log.load(tmp_path / "spool", mmap=True)):
        _assert_logs_equal(mem, back)
    assert isinstance(Log.load(tmp_path / "spool", mmap=True).q, np.memmap)
    assert not isinstance(Log.load(tmp_path / "spool").q, np.memmap)
    # and through an .npz
    _assert_logs_equal(mem, Log.load(spooled.save(tmp_path / "copy.npz")))
    # a directory that is not a spooled log is neither read nor overwritten
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "keep.txt").write_text("x")
    with pytest.raises(ValueError, match="not a spooled pnskit log"):
        Log.load(tmp_path / "other")
    with pytest.raises(ValueError, match="non-empty directory"):
        run(log_path=tmp_path / "other")
    assert (tmp_path / "other" / "keep.txt").read_text() == "x"


def test_labels_behave_as_a_sequence_of_str():
    lab = Labels.from_strings(np.array(["", "a,b", "L2", "L2"]))
    assert len(lab) == 4 and list(lab) == ["", "a,b", "L2", "L2"] and lab[2] == "L2"
    assert lab.codes.dtype == np.uint8 and lab.nbytes == 4 + len("a,b") + len("L2")
    np.testing.assert_array_equal(lab == "L2", [False, False, True, True])
    np.testing.assert_array_equal(lab == "nope", [False] * 4)
    assert list(lab[1:3]) == ["a,b", "L2"] and np.asarray(lab).dtype == object
    assert [a for row in lab for a in row.split(",") if a] == ["a", "b", "L2", "L2"]
    with pytest.raises(ValueError, match="codes"):
        Labels([0, 3], ["x"])


@pytest.mark.parametrize("spool", [False, True])
def test_recorder_widens_codes_past_256_distinct_labels(tmp_path, small_blocks, spool):
    from pnskit.control.log import Recorder

    n = 700
    rec = Recorder(n, 2, 2, path=tmp_path / "s" if spool else None)
    z2, z3, z6 = np.zeros(2), np.zeros(3), np.zeros(6)
    for k in range(n):
        rec.record(k * 1e-3, 0.0, z2 + k, z2, None, z2 + 1, z6, 0.0, 1.0, z3, 0.0, (f"row{k % 300}",), ())
    log = rec.finish(None, method="m", joint_names=("a", "b"), rate=1000.0)
    assert [a for a in log.active_constraints] == [f"row{k % 300}" for k in range(n)]
    assert log.active_constraints.codes.dtype == np.uint16 and set(log.dropped_constraints) == {""}
    assert list(log.nearest_manifold) == [""] * n and np.isnan(log.distance).all()
    np.testing.assert_array_equal(log.q[:, 0], np.arange(n))


class _IdealPlant:
    """The ideal arm as a plant: it measures exactly the set-point (so the planner stores q)."""

    def reset(self, q0, qdot0=None):
        return self._state(np.array(q0, dtype=float), np.zeros(len(q0)))

    def step(self, q_cmd, qdot_cmd, dt):
        return self._state(np.array(q_cmd, dtype=float), np.array(qdot_cmd, dtype=float))

    @staticmethod
    def _state(q, qdot):
        from pnskit.control.plant import PlantState

        return PlantState(q=q, qdot=qdot, effort=np.zeros(len(q)), saturated=np.zeros(len(q), dtype=bool))


def test_columns_kept_as_rules_are_the_recorded_ones_bit_for_bit(arm, tmp_path):
    """t, τ and q of a run in memory (rules) against the same run spooled (every column stored) and
    on a plant that measures the set-point (q stored): the same bytes, on a run whose task scale
    varies (the envelope slows a 1 m/s line down) so that τ is not t."""
    from pnskit.control import StraightLine

    line = StraightLine(duration=0.3, start=arm.placement(Q0), end=arm.position(Q0) + [0.0, 0.3, 0.0], gain=10.0)

    def run(**kw):
        return Planner(arm, pnskit.PNS(arm, avoid_singularities=True), **kw)

    mem = run().run(Q0, line)
    assert isinstance(mem.stored("q"), log_module.Integral) and isinstance(mem.stored("reference_time"),
                                                                           log_module.Integral)
    assert mem.task_scale.min() < 0.5 and len(np.unique(mem.task_scale)) > 100
    spooled = run().run(Q0, line, log_path=tmp_path / "spool")
    on_plant = run(plant=_IdealPlant()).run(Q0, line)
    assert isinstance(on_plant.stored("q"), np.ndarray) and isinstance(spooled.stored("reference_time"), np.ndarray)
    for name in ("t", "q", "reference_time", "qdot", "task_scale"):
        a = getattr(mem, name)
        assert a.dtype == np.float64 and a.shape[0] == len(mem), name
        assert np.asarray(getattr(spooled, name)).tobytes() == a.tobytes(), name
        assert getattr(on_plant, name).tobytes() == a.tobytes(), name
    _assert_logs_equal(mem, spooled)
    # an .npz holds the arrays, and reads back equal
    back = Log.load(mem.save(tmp_path / "mem.npz"))
    assert isinstance(back.stored("q"), np.ndarray)
    _assert_logs_equal(mem, back)
    # the bytes kept per step: qdot, sv, xdot, position, 5 scalars and 3 codes (not t, τ, q)
    stop_bytes = mem.stop_t.nbytes + mem.stop_q_command.nbytes + mem.stop_qdot_command.nbytes  # it ended moving
    assert mem.nbytes <= len(mem) * (8 * (arm.nq + 6 + 6 + 3 + 5) + 3) + 8 * arm.nq + 200 + stop_bytes


def test_recorder_keeps_an_array_from_the_step_that_breaks_a_rule():
    """t off its tick, τ off τ + s·dt (and a −0.0 where the rule gives +0.0): from that step on the
    column is an array, holding exactly what was recorded; before it, what the rule gave."""
    from pnskit.control.log import Recorder

    dt, n = 1e-3, 12
    t = np.arange(n) * dt
    t[7] += 1e-12
    s = np.linspace(1.0, 0.5, n)
    tau = np.zeros(n)
    for k in range(1, n):
        tau[k] = tau[k - 1] + s[k - 1] * dt
    tau[5] = np.nextafter(tau[5], 1.0)
    z2, z3, z6 = np.zeros(2), np.zeros(3), np.zeros(6)

    def recorded(t, tau, rollback_at=None):
        rec = Recorder(n, 2, 2, dt=dt, integrate_q=True)
        for k in range(n):
            rec.record(t[k], tau[k], z2 + k * dt, z2 + 1.0, None, z2 + 1, z6, 0.0, s[k], z3, 0.0, (), ())
            if k == rollback_at:  # a row dropped and recorded again: the rule's state goes back with it
                rec.rollback()
                rec.record(t[k], tau[k], z2 + k * dt, z2 + 1.0, None, z2 + 1, z6, 0.0, s[k], z3, 0.0, (), ())
        return rec.finish(None, method="m", joint_names=("a", "b"), rate=1 / dt)

    log = recorded(t, tau)
    assert isinstance(log.stored("t"), np.ndarray) and isinstance(log.stored("reference_time"), np.ndarray)
    assert log.t.tobytes() == t.tobytes() and log.reference_time.tobytes() == tau.tobytes()
    tau[5] = tau[4] + s[4] * dt  # back on the rule
    ok = recorded(np.arange(n) * dt, tau, rollback_at=6)
    assert isinstance(ok.stored("t"), log_module.Ticks) and isinstance(ok.stored("reference_time"),
                                                                        log_module.Integral)
    assert ok.t.tobytes() == (np.arange(n) * dt).tobytes() and ok.reference_time.tobytes() == tau.tobytes()
    qd = np.ones((n, 2))
    q = np.zeros((n, 2))
    for k in range(1, n):
        q[k] = q[k - 1] + dt * qd[k - 1]
    assert ok.q.tobytes() == q.tobytes() and len(ok) == n
    neg = tau.copy()
    neg[0] = -0.0  # equal to the rule's 0.0, but not the same bytes
    back = recorded(np.arange(n) * dt, neg)
    assert isinstance(back.stored("reference_time"), np.ndarray) and back.reference_time.tobytes() == neg.tobytes()
