"""The record of a planner run: arrays over time, saved to and loaded from ``.npz``.

Memory: a run keeps a fixed number of float64 values per recorded step and nothing
else that grows with its duration (:class:`Recorder`); strings per step
(the active rows, the nearest manifold) are :class:`Labels`, one small integer code
per step into a table of the distinct values. A column that is an exact function of
others is kept as that function (:class:`Derived`), not as an array, and rebuilt, bit
for bit, on each access: ``qddot`` of a log that kept every step is
``(qdot[k] − qdot[k−1]) · rate``; ``t`` is ``(k · every) · dt``; ``reference_time`` of a
run that kept every step is ``τ[k] = τ[k−1] + s[k−1] · dt``; and ``q`` of a run on the
ideal plant (no ``plant``, no clipping, every step kept) is the planner's own
integration ``q[k] = q[k−1] + dt · q̇[k−1]`` from ``q[0]``. ``t`` and ``τ`` are checked
against their rule at every step (a run that breaks it keeps the array); ``q``'s rule is
the planner's (it says when it holds). That leaves 219 B per step on the bundled arm
(8 joints) instead of 299. ``record_every`` decimates; ``Planner.run(..., log_path=DIR)``
spools the arrays to disk in chunks (:data:`SPOOL_CHUNK_ROWS` steps each; every column
stored) and returns the log memory-mapped from there (:meth:`Log.load` reads it back).
Saved logs (:meth:`Log.save`) hold every column as an array, so the file format is the same.

A run cut short by a fault keeps every tick before it, with ``outcome``, ``fault``
(:mod:`pnskit.control.outcome`) and the stop that was commanded after it (``stop_*``).
"""

from __future__ import annotations

import json
import math
import os
import shutil
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..arm import enforced_limit
from ..errors import InputError, InputTypeError, LogNotFoundError
from .outcome import RunFault, RunOutcome

__all__ = ["Derived", "Integral", "Labels", "Log", "Recorder", "Summary", "SUMMARY_ALIASES", "SPOOL_CHUNK_ROWS",
           "Ticks"]

#: Steps per chunk of a spooled log (the rows a spooling run keeps in memory).
SPOOL_CHUNK_ROWS = 16384

#: Rows of the monitor's batched distance evaluation at the end of a run (its temporary
#: arrays take ~1.4 KB per row: ~3 MB); a spool chunk is a whole number of these blocks.
MONITOR_CHUNK_ROWS = 2048

SPOOL_FORMAT = "pnskit-log-spool/1"
LABEL_FIELDS = ("nearest_manifold", "active_constraints", "dropped_constraints")
#: Fields saved as text (the outcome's value, the fault as JSON), not as arrays.
_META_FIELDS = ("outcome", "fault")


def _code_dtype(n: int) -> type:
    return np.uint8 if n <= 1 << 8 else np.uint16 if n <= 1 << 16 else np.int32


class Labels(Sequence[str]):
    """One string per step, stored as a code per step into a table of the distinct strings.

    Behaves as a read-only sequence of ``str`` (indexing, iteration, ``len``,
    ``list``, ``np.asarray`` → an object array); ``labels == "L2"`` is a boolean array.
    """

    __slots__ = ("codes", "table")

    def __init__(self, codes, table: Sequence[str]) -> None:
        self.table: tuple[str, ...] = tuple(str(t) for t in table)
        codes = np.asarray(codes)
        if codes.ndim != 1 or (codes.size and (codes.min() < 0 or codes.max() >= len(self.table))):
            raise InputError("Labels: codes must be a 1-D array of indices into the table")
        self.codes = codes.astype(_code_dtype(len(self.table)), copy=False)

    @classmethod
    def from_strings(cls, values) -> Labels:
        """Labels of any sequence of strings (a ``str`` array, an object array, a list)."""
        if isinstance(values, Labels):
            return values
        arr = np.asarray(values, dtype=object).astype(str) if not isinstance(values, np.ndarray) or \
            values.dtype.kind not in "US" else np.asarray(values)
        table, codes = np.unique(arr.ravel(), return_inverse=True)
        return cls(codes.reshape(-1), table.tolist())

    def __len__(self) -> int:
        return len(self.codes)

    def __getitem__(self, index):
        if isinstance(index, (int, np.integer)):
            return self.table[self.codes[index]]
        return Labels(self.codes[index], self.table)

    def __iter__(self) -> Iterator[str]:
        table = self.table
        return (table[c] for c in self.codes.tolist())

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        out = np.array(self.table, dtype=object)[self.codes] if self.table else np.full(len(self), "", dtype=object)
        return out if dtype is None else out.astype(dtype)

    def __eq__(self, other):
        if isinstance(other, str):
            return self.codes == self.table.index(other) if other in self.table else np.zeros(len(self), bool)
        return np.asarray(self) == np.asarray(other, dtype=object)

    __hash__ = None  # type: ignore[assignment]

    def tolist(self) -> list[str]:
        return list(self)

    def astype(self, dtype) -> np.ndarray:
        return np.asarray(self).astype(dtype)

    @property
    def nbytes(self) -> int:
        """Bytes of the codes plus the table's characters."""
        return int(self.codes.nbytes) + sum(len(t.encode()) for t in self.table)

    def __repr__(self) -> str:
        head = ", ".join(repr(v) for v in list(self[:4]))
        return f"Labels([{head}{', …' if len(self) > 4 else ''}], n={len(self)}, distinct={len(self.table)})"



#: The names :meth:`Log.summary`'s keys had before they carried units: still read (not listed).
SUMMARY_ALIASES = {"max_qddot": "max_qddot_rad_s2", "max_tracking_error": "max_tracking_error_m",
                   "min_distance": "min_distance_rad", "time_scaled": "time_scaled_s", "delay": "delay_s"}


class Summary(dict):
    """:meth:`Log.summary`'s metrics: a ``dict`` whose keys carry their units (``delay_s``); the
    older names of :data:`SUMMARY_ALIASES` are still read (``summary["delay"]``), not listed."""

    def __missing__(self, key):
        new = SUMMARY_ALIASES.get(key)
        if new is not None and new in self:
            return self[new]
        raise KeyError(key)

    def get(self, key, default=None):
        try:
            return self[key]
        except KeyError:
            return default

    def __contains__(self, key) -> bool:
        return dict.__contains__(self, key) or dict.__contains__(self, SUMMARY_ALIASES.get(key, ""))


def _integral(x0, rates: np.ndarray, dt: float) -> np.ndarray:
    """``x[0] = x0``, ``x[k] = x[k−1] + rates[k−1] · dt``: sequential sums, the planner's own
    operations in its order (``numpy.add.accumulate`` adds row after row), so bit-identical to it."""
    rates = np.asarray(rates, dtype=float)
    out = np.empty(rates.shape)
    if len(rates):
        out[0] = x0
        np.multiply(rates[:-1], dt, out=out[1:])
        np.add.accumulate(out, axis=0, out=out)
    return out


def _integral_blocks(x0, rates: np.ndarray, dt: float, size: int) -> Iterator[tuple[int, np.ndarray]]:
    """:func:`_integral` in consecutive blocks of ``size`` rows, ``(first row, block)``: the same
    values, one block in memory at a time."""
    n = len(rates)
    last = None
    for a in range(0, n, size):
        b = min(n, a + size)
        out = np.empty((b - a, *rates.shape[1:]))
        out[0] = x0 if last is None else last + rates[a - 1] * dt
        np.multiply(rates[a:b - 1], dt, out=out[1:])
        np.add.accumulate(out, axis=0, out=out)
        last = out[-1].copy()
        yield a, out


class Derived:
    """A column of a :class:`Log` kept as the exact rule that rebuilds it from other columns."""

    __slots__ = ()

    def of(self, log: Log) -> np.ndarray:
        """The column of ``log``."""
        raise NotImplementedError

    @property
    def nbytes(self) -> int:
        return 0


class Ticks(Derived):
    """``t[k] = (k · every) · dt``: the time of a log's k-th row, as the planner computes it."""

    __slots__ = ("dt", "every")

    def __init__(self, dt: float, every: int = 1) -> None:
        self.dt, self.every = float(dt), int(every)

    def of(self, log: Log) -> np.ndarray:
        return (np.arange(len(log)) * self.every) * self.dt

    def __repr__(self) -> str:
        return f"Ticks(dt={self.dt!r}, every={self.every})"


class Integral(Derived):
    """``x[0] = x0``, ``x[k] = x[k−1] + dt · r[k−1]`` with ``r`` the log's column ``source``
    (``q`` from ``qdot`` on the ideal plant; ``reference_time`` from ``task_scale``)."""

    __slots__ = ("x0", "source", "dt")

    def __init__(self, x0, source: str, dt: float) -> None:
        self.x0, self.source, self.dt = np.array(x0, dtype=float), source, float(dt)

    def of(self, log: Log) -> np.ndarray:
        return _integral(self.x0, getattr(log, self.source), self.dt)

    def blocks(self, log: Log, size: int) -> Iterator[tuple[int, np.ndarray]]:
        """The column in consecutive blocks of ``size`` rows (:func:`_integral_blocks`)."""
        return _integral_blocks(self.x0, getattr(log, self.source), self.dt, size)

    @property
    def nbytes(self) -> int:
        return int(self.x0.nbytes)

    def __repr__(self) -> str:
        return f"Integral(x0={self.x0!r}, source={self.source!r}, dt={self.dt!r})"


@dataclass
class Log:
    """Arrays of a run at the planner's rate (N samples, nq joints).

    Attributes:
        t: (N,) time [s] (a :class:`Ticks` rule builds it on access: what a run stores).
        q, qdot, qddot: (N, nq) joint positions [rad|m], velocities, accelerations
            (``qddot[k] = (qdot[k] − qdot[k−1]) · rate``, from rest: ``qdot[−1] = 0``);
            ``qddot=None`` derives it so from ``qdot`` and ``rate`` on access (what a
            run that keeps every step stores); ``q`` may be an :class:`Integral` of ``qdot``
            (a run on the ideal plant), built on access.
        singular_values: (N, 6) unmodified singular values of J at E.
        nearest_manifold: (N,) name of the nearest manifold of the map ("" without a map).
        distance: (N,) d of eq. (9) to it [rad] (NaN when the arm has no analytic map).
        task_error: (N,) ‖J q̇ − ẋ‖ reported by the solver.
        tracking_error: (N,) ‖p_d − p‖ of E against the reference [m] (NaN for bare twists).
        position: (N, 3) position of E [m].
        active_constraints: (N,) comma-joined labels of the rows enforced at each step
            (string fields are :class:`Labels`; an array of str is accepted).
        dropped_constraints: (N,) labels of rows that did not fit in the m − n budget.
        xdot: (N, 6) commanded twist (before the task scale).
        method: the solver's name; joint_names: the joint order.
        task_scale: (N,) s ∈ [0, 1] at which the solver followed the task (1: fully).
        reference_time: (N,) τ, the reference's own time [s]; it advances by s·dt,
            so ``t − τ`` is how late the run is (an :class:`Integral` of ``task_scale``
            when every step was kept).
        duration: the reference's duration [s]; completed: whether τ reached it.
        outcome: how the run ended (:class:`~pnskit.control.outcome.RunOutcome`; ``completed`` is
            ``outcome is COMPLETED``).
        fault: what cut the run short (:class:`~pnskit.control.outcome.RunFault`), ``None`` if
            nothing did; the rows are the ticks before ``fault.tick``.
        stop_t, stop_q_command, stop_qdot_command: (n,), (n, nq), (n, nq) after a fault, or after a
            run that ended with the arm moving (``LATE``, or a reference whose last twist is not zero): the
            braking ramp commanded (:mod:`pnskit.control.stop`): each stop tick's time [s], set-point
            and velocity, continuing the last command the plant accepted (empty when the arm was at
            rest). stop_q_measured: (n, nq) what a plant measured meanwhile (not
            fed back; empty without a plant).
        rate: samples per second of the log [Hz].
        q_command, qdot_measured, effort, saturated: (N, nq) with a plant: the
            set-point sent, the measured velocity, the actuator forces [N·m | N] and
            whether each actuator was at its effort limit (empty without a plant).

    ``task_error`` is ``‖J q̇ − s ẋ‖``: how far the step is from following the path
    at the reported scale (the scale itself is the time the run loses, not an error).

    A derived column (``t``, ``q``, ``reference_time``, ``qddot``) is a new array at each
    access: bind it once (``q = log.q``) before indexing it in a loop.
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray | None
    singular_values: np.ndarray
    nearest_manifold: np.ndarray
    distance: np.ndarray
    task_error: np.ndarray
    tracking_error: np.ndarray
    position: np.ndarray
    active_constraints: np.ndarray
    dropped_constraints: np.ndarray
    xdot: np.ndarray
    method: str = ""
    joint_names: tuple[str, ...] = field(default_factory=tuple)
    task_scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reference_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    duration: float = float("nan")
    completed: bool = True
    rate: float = float("nan")
    q_command: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    qdot_measured: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    effort: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    saturated: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    outcome: RunOutcome | None = None
    fault: RunFault | None = None
    stop_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stop_q_command: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    stop_qdot_command: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    stop_q_measured: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    #: Fields every log file has; the later ones default when an older file lacks them.
    REQUIRED = ("t", "q", "qdot", "qddot", "singular_values", "nearest_manifold", "distance", "task_error",
                "tracking_error", "position", "active_constraints", "dropped_constraints", "xdot")

    def __post_init__(self) -> None:
        for name in LABEL_FIELDS:
            setattr(self, name, Labels.from_strings(getattr(self, name)))
        if isinstance(self.fault, dict):
            self.fault = RunFault.from_dict(self.fault)
        if self.outcome is None:  # a log of before the outcome existed
            self.outcome = RunOutcome.COMPLETED if self.completed else RunOutcome.LATE
        else:
            self.outcome = RunOutcome(self.outcome)

    def raise_for_fault(self) -> None:
        """Raise :class:`~pnskit.control.outcome.RunFaultError` (with this log attached, chained to
        the original exception) if a fault cut the run short; nothing otherwise."""
        if self.fault is not None:
            self.fault.raise_error(self)

    def __len__(self) -> int:
        return len(self.qdot)

    def stored(self, name: str):
        """A field as the log holds it: an array, or the :class:`Derived` rule (``None`` for a
        derived ``qddot``) of a column built on access."""
        return self.__dict__["_" + name] if name in DERIVABLE_FIELDS else getattr(self, name)

    @property
    def nbytes(self) -> int:
        """Bytes the log holds for its arrays (a derived column counts only its rule's start)."""
        total = 0
        for f in fields(self):
            v = self.stored(f.name)
            if isinstance(v, (np.ndarray, Labels, Derived)):
                total += int(v.nbytes)
        return total

    @property
    def sigma_ratio(self) -> np.ndarray:
        """σ_min/σ_max along the run."""
        return self.singular_values[:, -1] / self.singular_values[:, 0]

    def save(self, path: str | Path) -> Path:
        """Write the log to a compressed ``.npz`` file; returns the path (InputError where it cannot be written)."""
        if not isinstance(path, (str, Path)):
            raise InputTypeError(f"a log's path must be a str or a Path, got {type(path).__name__}")
        path = Path(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # a parent that is a file, a read-only place
            raise InputError(f"cannot write the log to {path}: {exc.strerror or exc}") from None
        arrays = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in LABEL_FIELDS + _META_FIELDS}
        arrays["outcome"] = np.array(self.outcome.value if self.outcome is not None else "")
        arrays["fault"] = np.array("" if self.fault is None else json.dumps(self.fault.to_dict(), allow_nan=True))
        for name in LABEL_FIELDS:  # the table and one code per step
            labels = getattr(self, name)
            arrays[name] = np.array(labels.table, dtype=str)
            arrays[name + "__codes"] = labels.codes
        arrays["method"] = np.array(self.method)
        arrays["joint_names"] = np.array(self.joint_names)
        arrays["format"] = np.array(f"pnskit-log/{NPZ_FORMAT_VERSION}")
        np.savez_compressed(path, **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path: str | Path, mmap: bool = False) -> Log:
        """Read a log written by :meth:`save` (``.npz``) or spooled by a run (a directory).

        ``mmap``: for a spooled log, map its arrays read-only from disk instead of
        reading them into memory.
        """
        if not isinstance(path, (str, Path)):
            raise InputTypeError(f"a log's path must be a str or a Path, got {type(path).__name__}")
        path = Path(path)
        try:
            return cls._load(path, mmap)
        except InputError:
            raise
        except (ValueError, TypeError, KeyError, AttributeError, IndexError, OverflowError, OSError) as exc:
            # an edited or half-written archive or spool: what is wrong with it, not where numpy tripped
            if isinstance(exc, FileNotFoundError) and not path.exists():
                raise LogNotFoundError(f"{path}: no such log") from None
            raise InputError(f"{path} is not a readable pnskit log: {type(exc).__name__}: {exc}") from None

    @classmethod
    def _load(cls, path: Path, mmap: bool) -> Log:
        if path.is_dir():
            return _load_spool(cls, path, mmap)
        if not path.is_file():
            raise LogNotFoundError(f"{path}: no such log file (expected an .npz written by Log.save or a spooled "
                                   "run's directory)")
        try:
            z = np.load(path, allow_pickle=False)
        except Exception as exc:  # not an .npz at all (text, pickle, truncated zip, ...)
            raise InputError(f"{path} is not a pnskit log (.npz written by Log.save): numpy cannot read it as an "
                             f"archive of arrays ({type(exc).__name__})") from None
        if not hasattr(z, "files"):
            raise InputError(f"{path} is not a pnskit log: it holds a single array, not a Log.save archive")
        with z:
            missing = set(cls.REQUIRED) - set(z.files)
            if missing:
                raise InputError(f"{path} is not a pnskit log: missing {sorted(missing)}")
            if "format" in z.files:
                _check_format(str(z["format"]), path)
            if "joint_names" in z.files and z["joint_names"].ndim != 1:
                raise InputError(f"{path} is not a pnskit log: its joint_names are not a list of names")
            kw = {f.name: z[f.name] for f in fields(cls) if f.name in z.files}
            for name in LABEL_FIELDS:
                if name + "__codes" in z.files:
                    kw[name] = Labels(z[name + "__codes"], z[name].tolist())
        steps = {name: len(kw[name]) for name in cls.REQUIRED if np.ndim(kw[name]) >= 1}
        if len(set(steps.values())) > 1:  # a truncated or edited archive: refused here, not in a later summary
            raise InputError(f"{path} is not a consistent pnskit log: its per-step arrays have different lengths "
                             f"({', '.join(f'{k} {v}' for k, v in steps.items())})")
        return cls(**_scalars_of_npz(kw))

    def summary(self, arm=None) -> Summary:
        """The comparison metrics of the scenario tables (a :class:`Summary`: keys carry their units).

        Keys: ``max_qdot_over_limit`` (max |q̇_i|/limit, with ``arm``), ``max_qddot_rad_s2`` (max |q̈_i|
        [rad/s², m/s² for a prismatic joint]), ``rms_task_error`` and ``max_task_error`` (‖J q̇ − ẋ‖
        of the twist [m/s and rad/s]), ``max_tracking_error_m`` [m], ``min_sigma_ratio`` (σ_min/σ_max),
        ``min_distance_rad`` (eq. 9) [rad], and ``limit_violations`` (samples outside the limits,
        with ``arm``); the envelope (``max_qddot_over_limit``, ``envelope_violations``: samples over
        a speed, acceleration or position limit, with ``arm``); the task scale (``time_scaled_s``
        [s] spent with s < 1, ``min_task_scale``) and ``delay_s`` [s] by which the run ends after the
        reference's duration (``inf`` if it never completed). Ratios and counts have no unit.
        """
        qddot = np.asarray(self.qddot)
        out = Summary({
            "max_qdot_over_limit": float("nan"),
            "max_qddot_rad_s2": float(np.abs(qddot).max()),
            "rms_task_error": float(np.sqrt(np.mean(self.task_error**2))),
            "max_task_error": float(self.task_error.max()),
            "max_tracking_error_m": (
                float(np.nanmax(self.tracking_error)) if np.isfinite(self.tracking_error).any() else float("nan")
            ),
            "min_sigma_ratio": float(self.sigma_ratio.min()),
            "min_distance_rad": float(np.nanmin(self.distance)) if np.isfinite(self.distance).any() else float("nan"),
            "limit_violations": float("nan"),
        })
        scale = self.task_scale if len(self.task_scale) == len(self.t) else np.ones(len(self.t))
        dt = 1.0 / self.rate if np.isfinite(self.rate) and self.rate > 0 else (
            float(np.median(np.diff(self.t))) if len(self.t) > 1 else 0.0)
        out["time_scaled_s"] = float(np.sum(scale < 1.0 - 1e-9) * dt)
        out["min_task_scale"] = float(scale.min()) if len(scale) else 1.0
        if np.isfinite(self.duration):
            out["delay_s"] = max(0.0, float(self.t[-1] - self.duration)) if self.completed else float("inf")
        else:
            out["delay_s"] = 0.0
        if arm is not None:  # over the limits the envelope enforces (a speed the URDF does not state: none)
            v, a = enforced_limit(arm.velocity_limit), enforced_limit(arm.acceleration_limit)
            out["max_qdot_over_limit"] = float((np.abs(self.qdot) / v).max())
            tol = 1e-9
            out["limit_violations"] = int(((self.q < arm.lower - tol) | (self.q > arm.upper + tol)).any(axis=1).sum())
            acc = np.abs(qddot) / a
            out["max_qddot_over_limit"] = float(acc.max())
            speed = np.abs(self.qdot) / v
            over = (speed > 1.0 + tol).any(axis=1) | (acc > 1.0 + 1e-6).any(axis=1)
            over |= ((self.q < arm.lower - tol) | (self.q > arm.upper + tol)).any(axis=1)
            out["envelope_violations"] = int(over.sum())
        return out


#: The newest ``.npz`` format :meth:`Log.save` writes (``"pnskit-log/<n>"``); older ones read too.
NPZ_FORMAT_VERSION = 3


def _check_format(found: str, path: Path) -> None:
    """An ``.npz`` log's format: ``pnskit-log/<n>`` with n ≤ ``NPZ_FORMAT_VERSION``, else an InputError."""
    name, _, version = found.partition("/")
    if name != "pnskit-log" or not version.isdigit() or int(version) > NPZ_FORMAT_VERSION:
        raise InputError(f"{path}: log format {found!r} is not one this pnskit reads "
                         f"(pnskit-log/1 … pnskit-log/{NPZ_FORMAT_VERSION})")


def _scalars_of_npz(kw: dict[str, Any]) -> dict[str, Any]:
    """The scalar fields of a log read from an ``.npz`` (0-d arrays there) as Python values."""
    for name in ("method",):
        if name in kw:
            kw[name] = str(kw[name])
    for name in ("duration", "rate"):
        if name in kw:
            kw[name] = float(kw[name])
    if "completed" in kw:
        kw["completed"] = bool(kw["completed"])
    for name in _META_FIELDS:
        if name in kw:
            kw[name] = str(kw[name]) or None
    if kw.get("fault"):
        kw["fault"] = RunFault.from_dict(json.loads(kw["fault"]))
    kw["joint_names"] = tuple(str(j) for j in kw.get("joint_names", ()))
    return kw


def _derived_qddot(qdot: np.ndarray, rate: float) -> np.ndarray:
    """``(qdot[k] − qdot[k−1]) · rate`` with ``qdot[−1] = 0``: the planner's own expression, exactly."""
    out = np.empty_like(qdot)
    if len(qdot):
        out[0] = (qdot[0] - 0.0) * rate
        np.subtract(qdot[1:], qdot[:-1], out=out[1:])
        out[1:] *= rate
    return out


def _get_qddot(self: Log) -> np.ndarray:
    stored = self.__dict__["_qddot"]
    return _derived_qddot(np.asarray(self.qdot), self.rate) if stored is None else stored


def _set_qddot(self: Log, value) -> None:
    self.__dict__["_qddot"] = value


def _column_property(name: str, doc: str) -> property:
    """A property over the dataclass field ``name``: the array it holds, or its :class:`Derived` rule's."""
    key = "_" + name

    def get(self: Log) -> np.ndarray:
        v = self.__dict__[key]
        return v.of(self) if isinstance(v, Derived) else v

    def set_(self: Log, value) -> None:
        self.__dict__[key] = value

    return property(get, set_, doc=doc)


#: Fields that may be kept as a rule instead of an array (:meth:`Log.stored` gives what is kept).
DERIVABLE_FIELDS = ("t", "q", "reference_time", "qddot")

# Properties over the dataclass fields: ``Log(qddot=None)`` keeps no array and derives it, and
# ``t``, ``q``, ``reference_time`` may be given as a Derived rule. (mypy sees the fields' array
# types; the properties stand in for them)
Log.qddot = property(  # type: ignore[assignment]
    _get_qddot, _set_qddot, doc="(N, nq) joint accelerations (derived when not stored)."
)
Log.t = _column_property("t", "(N,) time [s].")  # type: ignore[assignment]
Log.q = _column_property("q", "(N, nq) joint positions [rad | m].")  # type: ignore[assignment]
Log.reference_time = _column_property(  # type: ignore[assignment]
    "reference_time", "(N,) the reference's own time τ [s].")


# ----------------------------------------------------------------------------- recording

#: Float columns of a run: name → width (``"nq"``: the arm's joints).
_COLUMNS: tuple[tuple[str, int | str], ...] = (
    ("t", 1), ("reference_time", 1), ("q", "nq"), ("qdot", "nq"), ("singular_values", "sv"), ("xdot", 6),
    ("task_error", 1), ("task_scale", 1), ("position", 3), ("tracking_error", 1),
)
_PLANT_COLUMNS: tuple[tuple[str, int | str], ...] = (("q_command", "nq"), ("qdot_measured", "nq"), ("effort", "nq"))


class Recorder:
    """Fills a :class:`Log` during a run; what it holds grows only with the rows it keeps.

    In memory (``path=None``) the columns are preallocated for ``rows`` steps
    (``np.empty``: pages the run never reaches are never touched), shrunk in place to the
    rows recorded at the end and handed to the log without a copy. With ``path`` (a directory)
    it keeps ``chunk_rows`` steps, writes each full chunk there, and :meth:`finish` assembles
    one ``.npy`` per column and returns the log memory-mapped from them.

    Args:
        rows: most steps the run can record.
        nq: joints; sv: singular values per step.
        plant: also record the plant's columns (``q_command``, ``qdot_measured``,
            ``effort``, ``saturated``).
        store_qddot: keep q̈ per step (needed when steps are skipped); otherwise it is
            derived from q̇ on access, exactly.
        dt, every: the planner's tick [s] and how many ticks a row is apart (``record_every``).
            With ``dt``, in memory, ``t`` is kept as its rule ``(k · every) · dt`` and, when
            ``every`` is 1, ``reference_time`` as ``τ[k] = τ[k−1] + s[k−1] · dt`` (:class:`Derived`);
            each is checked at every step and kept as an array from the first step that breaks it.
        integrate_q: ``q[k] = q[k−1] + dt · q̇[k−1]`` holds (the ideal plant, no clipping) — then,
            with ``dt``, in memory and ``every`` 1, only ``q[0]`` is kept.
    """

    def __init__(self, rows: int, nq: int, sv: int, *, plant: bool = False, store_qddot: bool = False,
                 path: str | Path | None = None, chunk_rows: int | None = None, dt: float | None = None,
                 every: int = 1, integrate_q: bool = False) -> None:
        widths = {"nq": nq, "sv": sv}
        derive = path is None and dt is not None
        derived = {"t"} if derive else set()
        if derive and every == 1:
            derived |= {"reference_time", "q"} if integrate_q else {"reference_time"}
        self.dt, self.every = (float(dt) if dt is not None else math.nan), int(every)
        cols = list(_COLUMNS) + ([("qddot", "nq")] if store_qddot else []) + (list(_PLANT_COLUMNS) if plant else [])
        cols = [(name, w) for name, w in cols if name not in derived]
        self.widths: dict[str, int] = {name: widths[w] if isinstance(w, str) else w for name, w in cols}
        vectors = {name for name, w in cols if isinstance(w, str) or w > 1}  # (n, 1) on a one-joint arm
        self.plant = plant
        self.path = None if path is None else _prepare_spool(Path(path))
        if self.path is None:
            self.capacity = int(rows)
        else:  # whole monitor blocks, so that the distances are evaluated exactly as in memory
            block = MONITOR_CHUNK_ROWS
            self.capacity = max(1, round(int(chunk_rows or SPOOL_CHUNK_ROWS) / block)) * block
        n = self.capacity
        self.columns: dict[str, np.ndarray] = {
            name: np.empty((n, w)) if name in vectors else np.empty(n) for name, w in self.widths.items()}
        if plant:
            self.columns["saturated"] = np.zeros((n, nq), dtype=bool)
        self.codes: dict[str, np.ndarray] = {
            name: np.zeros(n, dtype=np.uint8) for name in ("active_constraints", "dropped_constraints")}
        self.tables: dict[str, dict[tuple, int]] = {name: {(): 0} for name in self.codes}
        self.rows = 0  # rows recorded in all
        self.plant_rows = 0  # rows whose plant columns are written
        self._i = 0  # row in the current buffer
        self._chunks = 0
        c = self.columns
        self._t, self._tau, self._q, self._qd = c.get("t"), c.get("reference_time"), c.get("q"), c["qdot"]
        self._nq = nq
        self._q0: np.ndarray | None = None  # q[0] of an integrated q
        self._tau_next = self._tau_before = 0.0  # τ the rule gives the next row, and gave the last one
        self._sv, self._xd, self._te, self._s = c["singular_values"], c["xdot"], c["task_error"], c["task_scale"]
        self._pos, self._track = c["position"], c["tracking_error"]
        self._qdd = c.get("qddot")
        self._act, self._drop = self.codes["active_constraints"], self.codes["dropped_constraints"]
        self._act_table, self._drop_table = self.tables["active_constraints"], self.tables["dropped_constraints"]

    def record(self, t: float, tau: float, q, qdot, qddot, singular_values, xdot, task_error: float,
               task_scale: float, position, tracking_error: float, active: tuple, dropped: tuple) -> None:
        """Keep one step (``qddot`` is ignored unless stored)."""
        i = self._i
        if i == self.capacity:
            if self.path is None:
                raise IndexError("Recorder is full: more steps than the rows it was made for")
            self._flush()
            i = 0
        if self._t is not None:
            self._t[i] = t
        elif t != (self.rows * self.every) * self.dt or (t == 0.0 and math.copysign(1.0, t) < 0.0):
            self._materialize("t")[i] = t
        if self._tau is not None:
            self._tau[i] = tau
        else:
            pred = self._tau_next
            if tau != pred or (tau == 0.0 and math.copysign(1.0, tau) != math.copysign(1.0, pred)):
                self._materialize("reference_time")[i] = tau
            else:
                self._tau_before, self._tau_next = pred, tau + task_scale * self.dt
        if self._q is not None:
            self._q[i] = q
        elif i == 0:
            self._q0 = np.array(q, dtype=float)
        self._qd[i] = qdot
        if self._qdd is not None:
            self._qdd[i] = qddot
        self._sv[i] = singular_values
        self._xd[i] = xdot
        self._te[i] = task_error
        self._s[i] = task_scale
        self._pos[i] = position
        self._track[i] = tracking_error
        if active:
            code = self._act_table.get(active)
            if code is None:
                code = self._new_code("active_constraints", active)
            self._act[i] = code
        else:
            self._act[i] = 0
        if dropped:
            code = self._drop_table.get(dropped)
            if code is None:
                code = self._new_code("dropped_constraints", dropped)
            self._drop[i] = code
        else:
            self._drop[i] = 0
        self._i = i + 1
        self.rows += 1

    def _materialize(self, name: str) -> np.ndarray:
        """The column ``name`` (``t`` or ``reference_time``) as an array from now on, its rows so far
        filled by the rule they followed."""
        i = self._i
        col = self.columns[name] = np.empty(self.capacity)
        if name == "t":
            col[:i] = (np.arange(i) * self.every) * self.dt
            self._t = col
        else:
            col[:i] = _integral(0.0, self._s[:i], self.dt)
            self._tau = col
        self.widths[name] = 1
        return col

    def _new_code(self, name: str, labels: tuple) -> int:
        """The next code of a string field; its codes widen (uint8 → uint16 → int32) when it needs more."""
        table = self.tables[name]
        code = table[labels] = len(table)
        codes = self.codes[name]
        if code > np.iinfo(codes.dtype).max:
            codes = self.codes[name] = codes.astype(_code_dtype(code + 1))
            self._act, self._drop = self.codes["active_constraints"], self.codes["dropped_constraints"]
        return code

    def rollback(self) -> None:
        """Drop the step recorded last (its command never reached the plant). A row is never
        flushed before the next one is recorded, so the last one is always in the buffer."""
        if self._i:
            self._i -= 1
            self.rows -= 1
            self.plant_rows = min(self.plant_rows, self.rows)
            self._tau_next = self._tau_before

    def complete_plant_row(self, q_command) -> None:
        """The plant's columns of the last row, if they were never (or only partly) written: the
        set-point ``q_command`` and NaN for what the plant measured (it never said)."""
        if self.plant and self.rows and self.plant_rows < self.rows:
            nan = np.full(self.widths["q_command"], np.nan)
            self.record_plant(q_command, nan, nan, np.zeros(len(nan), dtype=bool))

    def record_plant(self, q_command, qdot_measured, effort, saturated) -> None:
        """The plant's columns of the step recorded last."""
        i = self._i - 1
        c = self.columns
        c["q_command"][i] = q_command
        c["qdot_measured"][i] = qdot_measured
        c["effort"][i] = effort
        c["saturated"][i] = saturated
        self.plant_rows = self.rows

    # ------------------------------------------------------------------ spooling
    def _buffers(self) -> dict[str, np.ndarray]:
        return {**self.columns, **{n + "__codes": c for n, c in self.codes.items()}}

    def _flush(self) -> None:
        assert self.path is not None
        n = self._i
        arrays = {k: v[:n] for k, v in self._buffers().items()}
        np.savez(self.path / f"chunk-{self._chunks:06d}.npz", **arrays)  # type: ignore[arg-type]
        self._chunks += 1
        self._i = 0

    def _assemble(self, monitor, near_table: dict[str, int]) -> None:
        """The monitor over each chunk, then one ``.npy`` per column from the chunks, streamed
        (one chunk in memory at a time)."""
        assert self.path is not None
        chunks = [self.path / f"chunk-{k:06d}.npz" for k in range(self._chunks)]
        for k, chunk in enumerate(chunks):
            with np.load(chunk) as z:
                q = z["q"]
            dist, codes = _monitor(monitor, len(q), _row_blocks(q), near_table)
            np.savez(self.path / f"monitor-{k:06d}.npz", distance=dist, nearest_manifold__codes=codes)
        buffers = {**self._buffers(), "distance": np.zeros(0), "nearest_manifold__codes": np.zeros(0, np.int32)}
        # codes of a field are written with the widest dtype its chunks used
        for name in self.codes:
            buffers[name + "__codes"] = np.zeros(0, _code_dtype(len(self.tables[name])))
        for name, buf in buffers.items():
            shape = (self.rows, *buf.shape[1:])
            parts = [self.path / f"monitor-{k:06d}.npz" for k in range(len(chunks))] if name in (
                "distance", "nearest_manifold__codes") else chunks
            with open(self.path / f"{name}.npy", "wb") as fh:
                np.lib.format.write_array_header_1_0(
                    fh, {"descr": np.lib.format.dtype_to_descr(buf.dtype), "fortran_order": False, "shape": shape})
                for part in parts:
                    with np.load(part) as z:
                        fh.write(np.ascontiguousarray(z[name], dtype=buf.dtype).tobytes())
        for k, chunk in enumerate(chunks):
            chunk.unlink()
            (self.path / f"monitor-{k:06d}.npz").unlink()

    # ------------------------------------------------------------------ the log
    def finish(self, monitor=None, stop: dict[str, np.ndarray] | None = None, **meta) -> Log:
        """The log of the run: the monitor's nearest manifold and distance (batched, in
        chunks) added; ``stop``: the stop's arrays after a fault (``stop_t``, ...); ``meta`` are
        the Log's scalar fields (method, joint_names, outcome, fault, ...)."""
        stop = stop or {}
        label_tables = {name: [",".join(k) for k in sorted(t, key=t.__getitem__)] for name, t in self.tables.items()}
        if self.path is not None:
            if self._i:
                self._flush()
            near: dict[str, int] = {"": 0}
            self._assemble(monitor, near)
            label_tables["nearest_manifold"] = sorted(near, key=near.__getitem__)
            for name, arr in stop.items():
                np.save(self.path / f"{name}.npy", arr)
            info = {"format": SPOOL_FORMAT, "rows": self.rows, "labels": label_tables,
                    "meta": {k: _jsonable(v) for k, v in meta.items()}}
            # written whole, then renamed: a reader never sees a half-written meta.json
            tmp = self.path / "meta.json.tmp"
            tmp.write_text(json.dumps(info, indent=1, allow_nan=True))
            tmp.replace(self.path / "meta.json")
            return Log.load(self.path, mmap=True)
        n = self.rows
        cols = self.columns
        self.columns = {}
        for a in (*cols.values(), *self.codes.values()):  # give back the rows never reached (in place)
            if len(a) != n:
                a.resize((n, *a.shape[1:]), refcheck=False)
        derived_q = self._q is None
        self._t = self._tau = self._q = self._qd = self._sv = self._xd = self._te = self._s = None  # type: ignore[assignment]
        self._pos = self._track = self._qdd = None  # type: ignore[assignment]
        kw: dict[str, Any] = {}
        if "t" not in cols:
            kw["t"] = Ticks(self.dt, self.every)
        if "reference_time" not in cols:
            kw["reference_time"] = Integral(0.0, "task_scale", self.dt)
        near = {"": 0}
        if derived_q and self._q0 is not None:  # the monitor reads q block by block as it is rebuilt
            kw["q"] = Integral(self._q0, "qdot", self.dt)
            blocks = _integral_blocks(self._q0, cols["qdot"], self.dt, MONITOR_CHUNK_ROWS)
        else:
            if derived_q:  # no row at all
                cols["q"] = np.empty((0, self._nq))
            blocks = _row_blocks(cols["q"])
        dist, near_codes = _monitor(monitor, n, blocks, near)
        kw.update({name: Labels(self.codes[name], label_tables[name]) for name in self.codes})
        kw["nearest_manifold"] = Labels(near_codes, sorted(near, key=near.__getitem__))
        self.codes = {}
        kw["qddot"] = cols.pop("qddot", None)
        kw.update(cols, distance=dist, **stop, **meta)
        return Log(**kw)


def _jsonable(v):
    """A scalar field of the log as JSON (tuples as lists, the outcome by value, the fault as a dict)."""
    if isinstance(v, tuple):
        return list(v)
    if isinstance(v, RunOutcome):
        return v.value
    if isinstance(v, RunFault):
        return v.to_dict()
    return v


def _row_blocks(Q: np.ndarray) -> Iterator[tuple[int, np.ndarray]]:
    """``Q`` in consecutive blocks of :data:`MONITOR_CHUNK_ROWS` rows, ``(first row, block)``."""
    for a in range(0, len(Q), MONITOR_CHUNK_ROWS):
        yield a, np.asarray(Q[a:a + MONITOR_CHUNK_ROWS])


def _monitor(monitor, n: int, blocks: Iterator[tuple[int, np.ndarray]],
             table: dict[str, int]) -> tuple[np.ndarray, np.ndarray]:
    """Distance and nearest manifold (codes into ``table``, which grows) of the ``n`` rows of q
    given in ``blocks`` (``(first row, rows)``, :data:`MONITOR_CHUNK_ROWS` rows each)."""
    dist = np.full(n, np.nan)
    codes = np.zeros(n, dtype=np.int32 if len(table) > 200 else np.uint8)  # a map has a few families
    if monitor is None or n == 0:
        return dist, codes
    for a, Q in blocks:
        b = a + len(Q)
        names, d, _ = monitor.nearest_batch(Q)
        dist[a:b] = d
        for j, name in enumerate(names):
            code = table.get(name)
            if code is None:
                code = table[name] = len(table)
                if code > 255 and codes.dtype == np.uint8:
                    codes = codes.astype(np.int32)
            codes[a + j] = code
    return dist, codes


def _prepare_spool(path: Path) -> Path:
    """An empty directory for a spooled log (a previous spool there is replaced)."""
    if path.exists():
        if not path.is_dir():
            raise InputError(f"log_path {path} exists and is not a directory")
        entries = list(path.iterdir())
        if entries and not (path / "meta.json").is_file() and not all(e.name.startswith("chunk-") for e in entries):
            raise InputError(f"log_path {path} is a non-empty directory that is not a spooled pnskit log")
        shutil.rmtree(path)
    try:
        path.mkdir(parents=True)
    except OSError as exc:  # a parent that is a file, a read-only place, /proc
        raise InputError(f"log_path {path} cannot be made a directory to spool to: {exc.strerror or exc}") from None
    return path


def _load_spool(cls, path: Path, mmap: bool) -> Log:
    meta_file = path / "meta.json"
    if not meta_file.is_file():
        raise InputError(f"{path} is not a spooled pnskit log (no meta.json)")
    info = json.loads(meta_file.read_text())
    if info.get("format") != SPOOL_FORMAT:
        raise InputError(f"{path} is not a spooled pnskit log (format {info.get('format')!r})")
    mode: Literal["r"] | None = "r" if mmap else None
    kw: dict = {}
    names = {f.name for f in fields(cls)}
    for entry in sorted(os.listdir(path)):
        stem, ext = os.path.splitext(entry)
        if ext == ".npy" and stem in names:
            kw[stem] = np.load(path / entry, mmap_mode=mode)
    for name in LABEL_FIELDS:
        kw[name] = Labels(np.load(path / f"{name}__codes.npy"), info["labels"][name])
    kw.setdefault("qddot", None)
    meta = dict(info["meta"])
    if "joint_names" in meta:
        meta["joint_names"] = tuple(meta["joint_names"])
    return cls(**kw, **meta)
