"""A planned joint trajectory: samples at the control rate, usable as a planner reference.

:class:`Trajectory` holds what :func:`~pnskit.plan.plan_motion` and
:func:`~pnskit.plan.plan_path` return — ``t``, ``q``, ``q̇``, ``q̈`` sampled at the
control period, the path parameter ``tau`` of each sample, the planned ``fraction`` of the
request and its :class:`PlanStatus` (below 1, also the ``reason`` in words) — and is a
:class:`~pnskit.control.reference.Reference`:

* ``target(t)`` / ``twist(t)``: the planned placement of E (for :func:`~pnskit.plan.plan_path` the
  *requested* path's pose at ``tau(t)``) and its feed-forward twist ``J(q(t)) q̇(t)``, so the
  :class:`~pnskit.control.Planner` tracks it with task feedback (``gain`` [1/s]);
* ``joint_preference(t, q) = (q̇_d(t), k_q (q_d(t) − q))``: the joint feed-forward and a joint
  feedback (``joint_gain`` [1/s]), which the Planner passes to PNS as the joint path to track
  (``qdot_ref``, ``qdot_correction``: followed at the task's scale, with priority over speed and
  over criterion 6's preferences), so the redundancy follows the plan while the task follows
  the path.

Between samples, q is the cubic Hermite interpolant of (q, q̇) (exact at the samples);
positions of E are linear, rotations geodesic between samples.
"""

from __future__ import annotations

import bisect
import enum
import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..arm import Arm
from ..collision import Obstacle
from ..control.reference import Reference
from ..errors import InputError, InputTypeError
from ..validation import as_real

__all__ = ["Trajectory", "PlanStatus", "DEFAULT_TASK_GAIN", "DEFAULT_JOINT_GAIN"]

#: Task feedback K of :meth:`Reference.command_at` when tracking a trajectory [1/s].
DEFAULT_TASK_GAIN = 20.0
#: Joint feedback k_q of :meth:`Trajectory.joint_preference` [1/s].
DEFAULT_JOINT_GAIN = 10.0

_FORMAT = "pnskit-trajectory-1"


class PlanStatus(str, enum.Enum):
    """The outcome of :func:`~pnskit.plan.plan_motion` and :func:`~pnskit.plan.plan_path`
    (``Trajectory.status``; ``Trajectory.reason`` and ``message`` say it in words).

    A ``str`` enum: ``traj.status == PlanStatus.PLANNED``; its value is the stored spelling.
    """

    #: The whole request was planned (``fraction == 1``).
    PLANNED = "planned"
    #: The start is in collision, or on the map / in the clearance margin with no escape within
    #: ``escape_radius`` (``plan_motion``; ``plan_path``'s ``q0``).
    START_INVALID = "start invalid"
    #: The same for the goal (``plan_motion``).
    GOAL_INVALID = "goal invalid"
    #: Start and goal on opposite sides of a singular set every joint path crosses (``plan_motion``).
    SEPARATED_BY_MAP = "separated by the singular map"
    #: The search found no path within ``time_limit`` (``plan_motion``).
    NO_PATH_IN_TIME = "no path found"
    #: A pose of the path is out of the arm's reach, or IK converged from no planned configuration
    #: (``plan_path``).
    UNREACHABLE = "unreachable pose"
    #: Every configuration on the path there is below the conditioning floor (``plan_path``).
    UNAVOIDABLE_SINGULARITY = "unavoidable singularity"
    #: Every conditioned configuration on the path there collides (``plan_path``).
    COLLISION = "collision"
    #: Every candidate there is outside the joint limits (``plan_path``).
    JOINT_LIMIT = "joint limit"
    #: A path was found but no timing of it holds the limits.
    TIMING = "timing"

    def __str__(self) -> str:
        return self.value


def _status_of(fraction: float, reason: str) -> PlanStatus:
    """The status a trajectory without one (a file of an older pnskit) has: from its reason."""
    if fraction >= 1.0:
        return PlanStatus.PLANNED
    for status in PlanStatus:
        if reason == status.value:
            return status
    if reason.startswith("start"):
        return PlanStatus.START_INVALID
    if reason.startswith("goal"):
        return PlanStatus.GOAL_INVALID
    raise InputError(f"no plan status for the reason {reason!r}")


class Trajectory(Reference):
    """A planned trajectory (module doc).

    Args:
        t: (N,) sample times [s], from 0, strictly increasing (the control period apart).
        q, qdot, qddot: (N, n) positions [rad | m], velocities, accelerations.
        tau: (N,) path parameter of each sample (for :func:`plan_path` the path's own time).
        target_position, target_rotation: (N, 3), (N, 3, 3) the placement of E to track.
        fraction: planned share of the request (1: all of it).
        status: the :class:`PlanStatus` (default: :attr:`PlanStatus.PLANNED` at ``fraction == 1``,
            else the one whose value is ``reason``).
        reason: why it stops short, in words (``""`` when ``fraction == 1``), e.g. ``"start in
            collision"`` or ``"unreachable pose"``; ``message`` says more. Test ``status``, not this.
        joint_names, frame: the arm's joints and the task frame.
        obstacles: the obstacles it was planned around.
        info: planner statistics (planning time, planner, seed, …; JSON-serialisable).
        gain, joint_gain: task and joint feedback [1/s] when tracked.
    """

    __eq__ = object.__eq__
    __hash__ = object.__hash__

    def __init__(self, t, q, qdot, qddot, tau, target_position, target_rotation, *, fraction: float = 1.0,
                 status: PlanStatus | str | None = None, reason: str = "", message: str = "",
                 joint_names: tuple[str, ...] = (), frame: str = "E",
                 obstacles: tuple[Obstacle, ...] = (), info: dict | None = None,
                 gain: float = DEFAULT_TASK_GAIN, joint_gain: float = DEFAULT_JOINT_GAIN) -> None:
        self.t = np.ascontiguousarray(t, dtype=float)
        N = len(self.t)
        self.q = _rows(q, N, "q")
        n = self.q.shape[1]
        self.qdot = _rows(qdot, N, "qdot", n)
        self.qddot = _rows(qddot, N, "qddot", n)
        self.tau = np.ascontiguousarray(tau, dtype=float)
        self.target_position = _rows(target_position, N, "target_position", 3)
        self.target_rotation = np.ascontiguousarray(target_rotation, dtype=float)
        if N < 1 or self.tau.shape != (N,) or self.target_rotation.shape != (N, 3, 3):
            raise InputError(f"a trajectory needs N ≥ 1 samples with tau (N,) and target_rotation (N, 3, 3); "
                             f"got t {self.t.shape}, tau {self.tau.shape}, rotation {self.target_rotation.shape}")
        if N > 1 and np.any(np.diff(self.t) <= 0):
            raise InputError("t must be strictly increasing")
        if not (0.0 <= fraction <= 1.0):
            raise InputError(f"fraction must be in [0, 1], got {fraction!r}")
        super().__init__(duration=float(self.t[-1] - self.t[0]) if N > 1 else 0.0, gain=float(gain))
        self.fraction = float(fraction)
        self.reason = str(reason)
        self.message = str(message)
        try:
            self.status = _status_of(self.fraction, self.reason) if status is None else PlanStatus(status)
        except ValueError:
            raise InputError(f"status must be a PlanStatus, got {status!r}") from None
        if self.status is PlanStatus.PLANNED and self.fraction < 1.0:
            raise InputError(f"status {self.status.value!r} does not fit fraction {self.fraction:g}")
        self.joint_names = tuple(joint_names)
        self.frame = frame
        self.obstacles = tuple(obstacles)
        self.info = dict(info or {})
        self.joint_gain = as_real(joint_gain, "Trajectory: joint_gain [1/s]", 0.0)
        self._t_list = self.t.tolist()
        self._twists: np.ndarray | None = None

    def __post_init__(self) -> None:
        """The span of the samples is the duration, 0 for a single sample (a planner refuses to run
        that); only the gain is checked (a finite K ≥ 0, :meth:`Reference._check_timing`)."""
        self.gain = as_real(self.gain, "Trajectory: gain [1/s]", 0.0)

    # ----------------------------------------------------------------- basics
    @property
    def success(self) -> bool:
        """Whether the whole request was planned (``fraction == 1``)."""
        return self.fraction >= 1.0

    @property
    def dt(self) -> float:
        """The sample period [s] (0 for a single sample)."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    def __len__(self) -> int:
        return len(self.t)

    def __repr__(self) -> str:
        tail = "" if self.success else f", status={self.status.name}, reason={self.reason!r}"
        return (f"Trajectory({len(self)} samples, duration={self.duration:.3f} s, "
                f"fraction={self.fraction:.3f}{tail})")

    # -------------------------------------------------------- interpolation
    def _locate(self, t: float) -> tuple[int, float, float]:
        """``(i, h, x)``: interval [t_i, t_i+1] holding t (clamped), its length and t's position in it."""
        if len(self._t_list) == 1 or t <= self._t_list[0]:
            return 0, 1.0, 0.0
        if t >= self._t_list[-1]:
            return len(self._t_list) - 2, 1.0, 1.0
        i = bisect.bisect_right(self._t_list, t) - 1
        h = self._t_list[i + 1] - self._t_list[i]
        return i, h, (t - self._t_list[i]) / h

    def joint_position(self, t: float) -> np.ndarray:
        """q(t): cubic Hermite of (q, q̇) between samples; the end samples outside [0, duration]."""
        if len(self.t) == 1:
            return self.q[0].copy()
        i, h, x = self._locate(t)
        x2, x3 = x * x, x * x * x
        return ((2 * x3 - 3 * x2 + 1) * self.q[i] + (x3 - 2 * x2 + x) * h * self.qdot[i]
                + (-2 * x3 + 3 * x2) * self.q[i + 1] + (x3 - x2) * h * self.qdot[i + 1])

    def joint_velocity(self, t: float) -> np.ndarray:
        """q̇(t) of the same interpolant (zero outside [0, duration])."""
        if len(self.t) == 1 or t < self._t_list[0] or t > self._t_list[-1]:
            return np.zeros(self.q.shape[1])
        i, h, x = self._locate(t)
        x2 = x * x
        return ((6 * x2 - 6 * x) / h * self.q[i] + (3 * x2 - 4 * x + 1) * self.qdot[i]
                + (-6 * x2 + 6 * x) / h * self.q[i + 1] + (3 * x2 - 2 * x) * self.qdot[i + 1])

    def joint_preference(self, t: float, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q̇_d(t), k_q (q_d(t) − q))`` [rad/s]: the planned joint path for the controller to track
        (:meth:`pnskit.control.reference.Reference.joint_preference`; PNS follows it at the task's
        scale, with priority over speed and criterion 6). The trajectory is time-optimal inside the
        limits already (TOPP-RA), so it needs no preview of the path speed."""
        return self.joint_velocity(t), self.joint_gain * (self.joint_position(t) - q)

    def tau_at(self, t: float) -> float:
        """The path parameter at time t (linear between samples)."""
        i, _, x = self._locate(t)
        if len(self.t) == 1:
            return float(self.tau[0])
        return float((1 - x) * self.tau[i] + x * self.tau[i + 1])

    # ------------------------------------------------------ Reference protocol
    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Placement of E to track at time t: position linear, rotation geodesic between samples."""
        i, _, x = self._locate(t)
        if len(self.t) == 1 or x <= 0.0:
            return self.target_position[i].copy(), self.target_rotation[i].copy()
        if x >= 1.0:
            return self.target_position[i + 1].copy(), self.target_rotation[i + 1].copy()
        p = (1 - x) * self.target_position[i] + x * self.target_position[i + 1]
        R0 = self.target_rotation[i]
        R = R0 @ pin.exp3(x * pin.log3(R0.T @ self.target_rotation[i + 1]))
        return p, R

    def twist(self, t: float) -> np.ndarray:
        """Feed-forward twist of E, ``J(q) q̇`` at the samples, linear between them (zero outside)."""
        if self._twists is None:
            raise InputError("this trajectory has no twists yet: call bind(arm) first (plan_* results are bound)")
        if len(self.t) == 1 or t < self._t_list[0] or t > self._t_list[-1]:
            return np.zeros(6)
        i, _, x = self._locate(t)
        return (1 - x) * self._twists[i] + x * self._twists[i + 1]

    def bind(self, arm: Arm, jacobians: np.ndarray | None = None) -> Trajectory:
        """Compute the feed-forward twists ``J(q_k) q̇_k`` of the samples for ``arm`` (returns self);
        ``jacobians``: the task frame's J (N, 6, n) at the samples where the caller has them (the planners)."""
        if self.joint_names and tuple(arm.joint_names) != self.joint_names:
            raise InputError(f"the trajectory is for joints {self.joint_names}, the arm has {arm.joint_names}")
        from ..kernel import jacobians_batch

        if jacobians is not None and np.shape(jacobians) != (len(self.q), 6, self.q.shape[1]):
            raise InputError(f"jacobians must be (N, 6, n) = {(len(self.q), 6, self.q.shape[1])}, got "
                             f"{np.shape(jacobians)}")
        J = jacobians if jacobians is not None else jacobians_batch(self.q, arm.chain_kernel(
            arm.frame_id(self.frame)).chain, False)[0]
        self._twists = np.einsum("kij,kj->ki", J, self.qdot)
        return self

    # -------------------------------------------------------------- storage
    def save(self, path) -> Path:
        """Write an ``.npz`` (arrays plus a JSON header with fraction, status, reason, obstacles, info); InputError
        where it cannot be written."""
        if not isinstance(path, (str, Path)):
            raise InputTypeError(f"a trajectory's path must be a str or a Path, got {type(path).__name__}")
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # a parent that is a file, a read-only place
            raise InputError(f"cannot write the trajectory to {path}: {exc.strerror or exc}") from None
        meta = {"format": _FORMAT, "fraction": self.fraction, "status": self.status.value, "reason": self.reason,
                "message": self.message,
                "joint_names": list(self.joint_names), "frame": self.frame, "gain": self.gain,
                "joint_gain": self.joint_gain, "obstacles": [o.to_dict() for o in self.obstacles],
                "info": self.info}
        np.savez_compressed(path, t=self.t, q=self.q, qdot=self.qdot, qddot=self.qddot, tau=self.tau,
                            target_position=self.target_position, target_rotation=self.target_rotation,
                            meta=np.array(json.dumps(meta, default=_jsonable)))
        return path

    @classmethod
    def load(cls, path, arm: Arm | None = None) -> Trajectory:
        """Read a file written by :meth:`save` (bound to ``arm`` when given)."""
        if not isinstance(path, (str, Path)):
            raise InputTypeError(f"a trajectory's path must be a str or a Path, got {type(path).__name__}")
        path = Path(path)
        if not path.is_file():
            raise InputError(f"trajectory file not found: {path}")
        try:
            f = np.load(path, allow_pickle=False)  # a text or pickle file is a ValueError here
            if not isinstance(f, np.lib.npyio.NpzFile):
                raise ValueError("one .npy array")
            with f:
                arrays = {k: f[k] for k in f.files}
        except (ValueError, EOFError, zipfile.BadZipFile):  # numpy's words speak of pickles: not the point here
            raise InputError(f"{path} is not a pnskit trajectory (not an .npz of plain arrays, as "
                             "Trajectory.save writes)") from None
        except OSError as exc:
            raise InputError(f"cannot read trajectory {path}: {exc}") from None
        missing = sorted({"t", "q", "qdot", "qddot", "tau", "target_position", "target_rotation"} - set(arrays))
        if missing and "meta" in arrays:
            raise InputError(f"{path} is not a pnskit trajectory (no {', '.join(missing)})")
        try:
            meta = json.loads(str(arrays.pop("meta")))
        except (KeyError, ValueError) as exc:
            raise InputError(f"{path} is not a pnskit trajectory (no header)") from exc
        if not isinstance(meta, dict) or meta.get("format") != _FORMAT:
            found = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
            raise InputError(f"{path} is not a pnskit trajectory (format {found!r})")
        try:
            traj = cls(arrays["t"], arrays["q"], arrays["qdot"], arrays["qddot"], arrays["tau"],
                       arrays["target_position"], arrays["target_rotation"], fraction=meta["fraction"],
                       status=meta.get("status"), reason=meta["reason"], message=meta.get("message", ""),
                       joint_names=tuple(meta["joint_names"]), frame=meta["frame"],
                       obstacles=tuple(Obstacle.from_dict(o) for o in meta["obstacles"]), info=meta.get("info", {}),
                       gain=meta.get("gain", DEFAULT_TASK_GAIN), joint_gain=meta.get("joint_gain", DEFAULT_JOINT_GAIN))
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from None
        except KeyError as exc:
            raise InputError(f"{path} is not a complete pnskit trajectory: its header lacks {exc}") from None
        except (TypeError, AttributeError, ValueError, IndexError) as exc:
            raise InputError(f"{path} is not a pnskit trajectory: a header field is malformed ({exc})") from None
        bad = [name for name in ("t", "tau", "target_rotation") if not np.isfinite(getattr(traj, name)).all()]
        if bad:  # the constructor checks q, q̇, q̈ and the target position; an edited file may break the rest
            raise InputError(f"{path} is not a usable pnskit trajectory: {', '.join(bad)} has non-finite entries")
        return traj.bind(arm) if arm is not None else traj

    # ----------------------------------------------------------- execution
    def execute(self, plant) -> dict[str, np.ndarray]:
        """Send the samples as set-points ``(q_k, q̇_k)`` to a plant (e.g. ``pnskit.sim.MujocoPlant``).

        Returns the measured ``t``, ``q``, ``qdot``, ``effort`` (N, n) and ``saturated`` per sample,
        and ``error``: the largest |q_measured − q_planned| per sample [rad | m]."""
        if not (callable(getattr(plant, "reset", None)) and callable(getattr(plant, "step", None))):
            raise InputTypeError(f"plant must have reset(q0) and step(q_cmd, qdot_cmd, dt) methods (e.g. "
                                 f"pnskit.sim.MujocoPlant(arm)), got {type(plant).__name__}")
        if len(self.t) < 2:
            raise InputError("a trajectory with one sample has nothing to execute")
        dt = self.dt
        n = self.q.shape[1]
        out = {k: np.empty((len(self.t), n)) for k in ("q", "qdot", "effort")}
        saturated = np.zeros((len(self.t), n), dtype=bool)
        state = plant.reset(self.q[0].copy())
        for k in range(len(self.t)):
            if k:
                state = plant.step(self.q[k].copy(), self.qdot[k].copy(), dt)
            out["q"][k], out["qdot"][k], out["effort"][k] = state.q, state.qdot, state.effort
            saturated[k] = state.saturated
        err = np.abs(out["q"] - self.q).max(axis=1)
        return {"t": self.t.copy(), **out, "saturated": saturated, "error": err}


def _rows(a, N: int, name: str, n: int | None = None) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=float)
    if arr.ndim != 2 or arr.shape[0] != N or (n is not None and arr.shape[1] != n):
        raise InputError(f"{name} must have shape ({N}, {n if n is not None else 'n'}), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"{name} has non-finite entries")
    return arr


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    raise TypeError(f"not JSON-serialisable: {type(x).__name__}")
