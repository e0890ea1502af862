"""The record of a planner run: arrays over time, saved to and loaded from ``.npz``."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

__all__ = ["Log"]


@dataclass
class Log:
    """Arrays of a run at the planner's rate (N samples, nq joints).

    Attributes:
        t: (N,) time [s].
        q, qdot, qddot: (N, nq) joint positions [rad|m], velocities, accelerations
            (``qddot[k] = (qdot[k] − qdot[k−1]) · rate``; ``qddot[0] = 0``).
        singular_values: (N, 6) unmodified singular values of J at E.
        nearest_manifold: (N,) name of the nearest manifold of the map ("" without a map).
        distance: (N,) d of eq. (9) to it [rad] (NaN when the arm has no analytic map).
        task_error: (N,) ‖J q̇ − ẋ‖ reported by the solver.
        tracking_error: (N,) ‖p_d − p‖ of E against the reference [m] (NaN for bare twists).
        position: (N, 3) position of E [m].
        active_constraints: (N,) comma-joined labels of the rows enforced at each step.
        dropped_constraints: (N,) labels of rows that did not fit in the m − n budget.
        xdot: (N, 6) commanded twist (before the task scale).
        method: the solver's name; joint_names: the joint order.
        task_scale: (N,) s ∈ [0, 1] at which the solver followed the task (1: fully).
        reference_time: (N,) τ, the reference's own time [s]; it advances by s·dt,
            so ``t − τ`` is how late the run is.
        duration: the reference's duration [s]; completed: whether τ reached it.
        rate: samples per second of the log [Hz].
        q_command, qdot_measured, effort, saturated: (N, nq) with a plant: the
            set-point sent, the measured velocity, the actuator forces [N·m | N] and
            whether each actuator was at its effort limit (empty without a plant).

    ``task_error`` is ``‖J q̇ − s ẋ‖``: how far the step is from following the path
    at the reported scale (the scale itself is the time the run loses, not an error).
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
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

    #: Fields every log file has; the later ones default when an older file lacks them.
    REQUIRED = ("t", "q", "qdot", "qddot", "singular_values", "nearest_manifold", "distance", "task_error",
                "tracking_error", "position", "active_constraints", "dropped_constraints", "xdot")

    def __len__(self) -> int:
        return len(self.t)

    @property
    def sigma_ratio(self) -> np.ndarray:
        """σ_min/σ_max along the run."""
        return self.singular_values[:, -1] / self.singular_values[:, 0]

    def save(self, path: str | Path) -> Path:
        """Write the log to a compressed ``.npz`` file; returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f.name: getattr(self, f.name) for f in fields(self)}
        arrays["method"] = np.array(self.method)
        arrays["joint_names"] = np.array(self.joint_names)
        arrays["format"] = np.array("pnskit-log/2")
        np.savez_compressed(path, **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path: str | Path) -> "Log":
        """Read a log written by :meth:`save`."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"log file not found: {path}")
        try:
            z = np.load(path, allow_pickle=False)
        except Exception as exc:  # not an .npz at all (text, pickle, truncated zip, ...)
            raise ValueError(f"{path} is not a pnskit log (.npz written by Log.save): {exc}") from None
        if not hasattr(z, "files"):
            raise ValueError(f"{path} is not a pnskit log: it holds a single array, not a Log.save archive")
        with z:
            missing = set(cls.REQUIRED) - set(z.files)
            if missing:
                raise ValueError(f"{path} is not a pnskit log: missing {sorted(missing)}")
            kw = {f.name: z[f.name] for f in fields(cls) if f.name in z.files}
        for name in ("method",):
            if name in kw:
                kw[name] = str(kw[name])
        for name in ("duration", "rate"):
            if name in kw:
                kw[name] = float(kw[name])
        if "completed" in kw:
            kw["completed"] = bool(kw["completed"])
        kw["joint_names"] = tuple(str(j) for j in kw.get("joint_names", ()))
        return cls(**kw)

    def summary(self, arm=None) -> dict[str, float]:
        """The comparison metrics of the scenario tables.

        Keys: max |q̇_i|/limit, max |q̈_i|, RMS and max task error, max tracking error,
        min σ_min/σ_max, min d, and joint-limit violations (samples outside the limits,
        when ``arm`` is given); the envelope (``max_qddot_over_limit``,
        ``envelope_violations``: samples over a speed, acceleration or position limit,
        with ``arm``); the task scale (``time_scaled`` [s] spent with s < 1,
        ``min_task_scale``) and the ``delay`` [s] by which the run ends after the
        reference's duration (``inf`` if it never completed).
        """
        out = {
            "max_qdot_over_limit": float("nan"),
            "max_qddot": float(np.abs(self.qddot).max()),
            "rms_task_error": float(np.sqrt(np.mean(self.task_error**2))),
            "max_task_error": float(self.task_error.max()),
            "max_tracking_error": float(np.nanmax(self.tracking_error)) if np.isfinite(self.tracking_error).any() else float("nan"),
            "min_sigma_ratio": float(self.sigma_ratio.min()),
            "min_distance": float(np.nanmin(self.distance)) if np.isfinite(self.distance).any() else float("nan"),
            "limit_violations": float("nan"),
        }
        scale = self.task_scale if len(self.task_scale) == len(self.t) else np.ones(len(self.t))
        dt = 1.0 / self.rate if np.isfinite(self.rate) and self.rate > 0 else (
            float(np.median(np.diff(self.t))) if len(self.t) > 1 else 0.0)
        out["time_scaled"] = float(np.sum(scale < 1.0 - 1e-9) * dt)
        out["min_task_scale"] = float(scale.min()) if len(scale) else 1.0
        if np.isfinite(self.duration):
            out["delay"] = max(0.0, float(self.t[-1] - self.duration)) if self.completed else float("inf")
        else:
            out["delay"] = 0.0
        if arm is not None:
            out["max_qdot_over_limit"] = float((np.abs(self.qdot) / arm.velocity_limit).max())
            tol = 1e-9
            out["limit_violations"] = int(((self.q < arm.lower - tol) | (self.q > arm.upper + tol)).any(axis=1).sum())
            acc = np.abs(self.qddot) / arm.acceleration_limit
            out["max_qddot_over_limit"] = float(acc.max())
            speed = np.abs(self.qdot) / arm.velocity_limit
            over = (speed > 1.0 + tol).any(axis=1) | (acc > 1.0 + 1e-6).any(axis=1)
            over |= ((self.q < arm.lower - tol) | (self.q > arm.upper + tol)).any(axis=1)
            out["envelope_violations"] = int(over.sum())
        return out
