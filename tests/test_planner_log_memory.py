"""The planner's log: a bounded footprint per recorded step, and a spooled log equal to the in-memory one."""

from __future__ import annotations

import tracemalloc
from dataclasses import fields

import numpy as np
import pytest

import pnskit
import pnskit.planner.log as log_module
from pnskit.planner import Log, Planner
from pnskit.planner.log import Labels
from pnskit.scenarios import make_scenario, make_solver

Q0 = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
XDOT = np.array([0.0, 0.02, 0.0, 0.0, 0.0, 0.0])


def row_floats(nq: int, n_sv: int, qddot: bool) -> int:
    """float64 values a recorded step keeps, read off Log's per-step fields.

    t, reference_time, task_error, task_scale, tracking_error, distance: 1 each; q, qdot:
    nq each (+ qddot when stored: steps skipped); singular_values: n_sv; xdot: 6; position: 3.
    """
    return 6 + 2 * nq + (nq if qddot else 0) + n_sv + 6 + 3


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
    bound = 8 * row_floats(arm.nq, 6, qddot=every != 1) + LABEL_BYTES
    table_bytes = sum(len(s.encode()) for f in log_module.LABEL_FIELDS for s in getattr(log, f).table)
    assert log.nbytes <= n * bound + table_bytes, (log.nbytes / n, bound)
    # every array holds exactly its rows: nothing of the preallocation is kept behind a view
    for f in fields(Log):
        v = log.__dict__["_qddot"] if f.name == "qddot" else getattr(log, f.name)
        v = v.codes if isinstance(v, Labels) else v
        if isinstance(v, np.ndarray) and v.size:
            assert len(v) == n and (v.base is None or v.base.nbytes == v.nbytes), f.name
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
    # the log itself (its label codes are a byte each here)
    assert per_step <= 8 * row_floats(arm.nq, 6, qddot=False) + LABEL_BYTES, per_step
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
    from pnskit.planner.log import Recorder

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
