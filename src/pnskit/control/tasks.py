"""Seeded tasks near the singular map, for tests and benchmarks (and for trying a controller).

Two kinds, built so that what each allows is known:

* :func:`approach_tasks` — E follows the motion of a straight joint line *through* a singular
  point (q_s ∓ ``half_length`` along the map's normal): a path that leads a controller into the
  map by construction. With little redundancy there is often no way around: a safe controller
  stops in front of the map (the task time-scaled to s ≈ 0). What such a task allows: safety
  (d ≥ 0.9 d_circ, σ_min/σ_max above the floor, the envelope), not completion.
* :func:`feasible_paths` — E follows the motion of a straight joint path that stays conditioned
  (σ_min/σ_max ≥ ``ratio_min`` at every sample, 1 mrad apart), chosen so that the pseudo-inverse,
  tracking the same E motion from the same start, is driven below ``pinv_below``: a path that
  a conditioned joint path realises (feasible by construction), on which the minimum-norm
  solution fails. What it allows: E on the path, conditioned, inside the envelope — all at once.

Both return :class:`Task` objects (start, :class:`~.reference.JointPath` reference and the
oracle values that qualified it). The search is seeded and deterministic; feasible paths are rare
(≈ 1 in 100–300 random candidates near the map), so :func:`feasible_paths` screens candidates
with a coarse pseudo-inverse run first.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..arm import Arm, enforced_limit
from ..errors import InputError, ModelError
from ..kernel import ChainKernel, small_svd
from .reference import JointPath

__all__ = ["Task", "approach_tasks", "feasible_paths", "paced_duration", "sigma_ratio", "pinv_min_ratio"]


@dataclass(frozen=True)
class Task:
    """One seeded task: E follows the motion of the straight joint path ``q_start → q_end``.

    Attributes:
        kind: ``"approach"`` or ``"feasible"``.
        q_start, q_end: the joint path's ends [rad, m]; the run starts at rest at ``q_start``.
        duration, gain: of the :class:`~.reference.JointPath` reference [s, 1/s].
        family: the map family the task was built near.
        oracle: the values that qualified it (e.g. ``path_min_ratio``, ``pinv_min_ratio``).
    """

    kind: str
    q_start: np.ndarray
    q_end: np.ndarray
    duration: float
    gain: float
    family: str = ""
    oracle: dict = field(default_factory=dict)

    def reference(self, arm: Arm) -> JointPath:
        """The task's reference for ``arm``."""
        return JointPath(duration=self.duration, gain=self.gain, arm=arm, q_start=self.q_start, q_end=self.q_end)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "q_start": self.q_start.tolist(), "q_end": self.q_end.tolist(),
                "duration": self.duration, "gain": self.gain, "family": self.family, "oracle": dict(self.oracle)}

    @classmethod
    def from_dict(cls, d: dict) -> Task:
        return cls(d["kind"], np.asarray(d["q_start"], dtype=float), np.asarray(d["q_end"], dtype=float),
                   float(d["duration"]), float(d["gain"]), d.get("family", ""), dict(d.get("oracle", {})))


def sigma_ratio(arm: Arm, q: np.ndarray, frame: str | None = None) -> float:
    """σ_min/σ_max of the frame Jacobian at q (numpy's SVD of Pinocchio's J)."""
    s = np.linalg.svd(arm.jacobian(q, frame), compute_uv=False)
    return float(s[-1] / s[0])


def _path_min_ratio(arm: Arm, q0: np.ndarray, q1: np.ndarray, step: float, frame: str | None) -> float:
    """min σ_min/σ_max along the straight joint path, sampled at most ``step`` apart (per joint)."""
    n = max(2, int(np.ceil(float(np.max(np.abs(q1 - q0))) / step)) + 1)
    Q = q0 + np.linspace(0.0, 1.0, n)[:, None] * (q1 - q0)
    fid = arm.frame_id(arm.end_frame if frame is None else frame)
    try:
        S = ChainKernel.from_model(arm.model, fid).singular_values(np.ascontiguousarray(Q))
    except ModelError:
        return min(sigma_ratio(arm, q, frame) for q in Q)
    return float(np.min(S[:, -1] / S[:, 0]))


def pinv_min_ratio(arm: Arm, ref: JointPath, q0: np.ndarray, dt: float = 2e-3, every: int = 1,
                   frame: str | None = None) -> float:
    """The smallest σ_min/σ_max the pseudo-inverse reaches tracking ``ref`` from ``q0`` (bare steps,
    closed loop with the reference's gain, explicit Euler at period dt, no envelope): the undamped
    ``q̇ = J⁺ ẋ`` from the SVD of J (the compiled chain kinematics; Pinocchio for other models)."""
    kin = _kinematics(arm, frame)
    q = np.array(q0, dtype=float)
    worst = np.inf
    for k in range(int(round(ref.duration / dt)) + 1):
        J, p, R = kin(q)
        xd, _ = ref.command_at(k * dt, p, R)
        U, s, V = small_svd(J)
        if k % every == 0:
            worst = min(worst, float(s[-1] / s[0]))
        if s[-1] <= 1e-14 * s[0]:
            return 0.0
        q = q + dt * (V[:, : len(s)] @ ((U.T @ xd) / s))
    return worst


def _kinematics(arm: Arm, frame: str | None) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``q -> (J, position, rotation)`` of the frame: compiled for a serial chain, else Pinocchio."""
    fid = arm.frame_id(arm.end_frame if frame is None else frame)
    try:
        ck = ChainKernel.from_model(arm.model, fid)
    except ModelError:
        def pinocchio(q: np.ndarray):
            J = arm.frame_jacobian(q, fid)
            M = arm.data.oMf[fid]
            return J, M.translation.copy(), M.rotation.copy()

        return pinocchio
    return ck.kinematics


def paced_duration(arm: Arm, q0: np.ndarray, q1: np.ndarray, share: float = 0.8, minimum: float = 1.0) -> float:
    """The duration [s] (a multiple of 0.5 s, ≥ ``minimum``) at which the straight joint path's
    quintic timing (:class:`~.reference.JointPath`: peak speed 1.875 L/T, peak acceleration
    5.774 L/T², L the joint's travel) stays within ``share`` of every joint's speed and acceleration
    limit: the task itself is executable; what a controller adds near the map is its own. A limit the
    URDF does not state (speed 0) is no limit (:func:`~pnskit.arm.enforced_limit`, as the envelope reads it)."""
    if not 0.0 < share <= 1.0:
        raise InputError(f"share must be in (0, 1], got {share!r}")
    travel = np.abs(np.asarray(q1, dtype=float) - np.asarray(q0, dtype=float))
    t_speed = float(np.max(1.875 * travel / (share * enforced_limit(arm.velocity_limit))))
    t_accel = float(np.sqrt(np.max(10.0 / np.sqrt(3.0) * travel / (share * enforced_limit(arm.acceleration_limit)))))
    return max(float(minimum), float(np.ceil(2.0 * max(t_speed, t_accel)) / 2.0))


def _inside(arm: Arm, qs: Sequence[np.ndarray], margin: float) -> bool:
    return all(bool(np.all(q >= arm.lower + margin) and np.all(q <= arm.upper - margin)) for q in qs)


def approach_tasks(arm: Arm, distance: Callable, n: int, seed: int, half_length: float = 0.4,
                   d_start: float = 0.3, duration: float | None = None, gain: float = 50.0, margin: float = 0.02,
                   max_tries: int = 2000) -> list[Task]:
    """``n`` tasks through the map (module doc): a uniform configuration moved onto its nearest
    singular point q_s; the joint line q_s ∓ ``half_length`` along the map's normal there, starting
    ≥ ``d_start`` from the map and ``margin`` inside the joint limits.

    ``distance``: ``q -> (name, d, d_S)`` (a :class:`~pnskit.avoidance.SingularityDistance`);
    ``duration`` ``None``: :func:`paced_duration` of each line."""
    if n < 1:
        raise InputError(f"n must be a positive number of tasks, got {n!r}")
    rng = np.random.default_rng(seed)
    span = arm.upper - arm.lower
    shrink = np.minimum(half_length + margin, span / 4)
    out: list[Task] = []
    for _ in range(max_tries):
        if len(out) == n:
            break
        q_r = rng.uniform(arm.lower + shrink, arm.upper - shrink)
        name, d, dS = distance(q_r)
        if not (np.isfinite(d) and 0.02 < d < 1.0):
            continue
        q_s = q_r + d * dS
        q0, q1 = q_s - half_length * dS, q_s + half_length * dS
        if not _inside(arm, (q0, q1), margin) or distance(q0)[1] < d_start:
            continue
        T = paced_duration(arm, q0, q1) if duration is None else duration
        out.append(Task("approach", q0, q1, T, gain, name, {"start_distance": float(distance(q0)[1])}))
    return out


def feasible_paths(arm: Arm, distance: Callable, n: int, seed: int, ratio_min: float = 5e-3,
                   pinv_below: float = 1e-3, duration: float | None = None, gain: float = 20.0, margin: float = 0.02,
                   max_tries: int = 20000, frame: str | None = None, progress: Callable[[int, int], None] | None = None
                   ) -> list[Task]:
    """``n`` conditioned joint paths whose E motion drives the pseudo-inverse below ``pinv_below``
    (module doc). Candidates: a start 0.05–0.3 rad from the map (``distance``: ``q -> (name, d, d_S)``),
    a random direction, length 0.4–1.2 rad; kept when σ_min/σ_max ≥ ``ratio_min`` along the joint
    path (1 mrad samples) and the pseudo-inverse at 2 ms reaches < ``pinv_below`` (screened at 4 ms
    first); ``duration`` ``None``: :func:`paced_duration` of each path. ``progress(tries, found)`` is
    called after each candidate."""
    if n < 1:
        raise InputError(f"n must be a positive number of tasks, got {n!r}")
    rng = np.random.default_rng(seed)
    span = arm.upper - arm.lower
    out: list[Task] = []
    for tries in range(1, max_tries + 1):
        if len(out) == n:
            break
        q_r = rng.uniform(arm.lower + 0.1 * span, arm.upper - 0.1 * span)
        name, d, dS = distance(q_r)
        delta, v, length = rng.uniform(0.05, 0.3), rng.normal(size=arm.nq), rng.uniform(0.4, 1.2)
        if progress is not None:
            progress(tries, len(out))
        if not (np.isfinite(d) and 0.02 < d < 1.5):
            continue
        qa = q_r + (d - delta) * dS
        qb = qa + length * v / np.linalg.norm(v)
        if not _inside(arm, (qa, qb), margin):
            continue
        if _path_min_ratio(arm, qa, qb, 0.02, frame) < ratio_min:
            continue
        T = paced_duration(arm, qa, qb) if duration is None else duration
        ref = JointPath(duration=T, gain=gain, arm=arm, q_start=qa, q_end=qb)
        if pinv_min_ratio(arm, ref, qa, dt=4e-3, every=2, frame=frame) >= 3 * pinv_below:
            continue
        path_min = _path_min_ratio(arm, qa, qb, 1e-3, frame)
        pinv = pinv_min_ratio(arm, ref, qa, dt=2e-3, frame=frame)
        if path_min >= ratio_min and pinv < pinv_below:
            out.append(Task("feasible", qa, qb, T, gain, name,
                            {"path_min_ratio": path_min, "pinv_min_ratio": pinv, "tries": tries}))
    return out
