"""Seeded planning tasks with known answers, for the tests, the benchmark and the demos.

* :func:`walking_tasks` — straight lines of E at constant twist along which the pseudo-inverse
  walks into the singular map (σ_min/σ_max < 10⁻³) although a conditioned joint path for the
  whole line exists (σ_min/σ_max ≥ 5·10⁻³ at every sample: the *witness*, returned with the task).
  Built backwards from the map: a point q_s of a manifold of Table 1 (inside the limits, free of
  collision), a random twist V (4–10 cm/s, ≤ 0.3 rad/s) and the line of E through FK(q_s) at
  T/2; the pseudo-inverse is integrated *backward* from q_s to t = 0, which gives the start q0
  (the line is re-anchored at FK(q0)); then, from q0, the pseudo-inverse forward (the walk) and a
  gradient projection that pushes the self-motion up the σ ratio and away from the joint limits
  (the witness). A task is kept when the walk's ratio drops below ``walk_below`` and the
  witness's stays ≥ ``ratio_min`` inside the limits with margin, collision-free, on the line.
* :func:`crossing_pairs` — start/goal configurations whose straight joint line passes
  through the map (through a point of a Table 1 manifold), both ends valid.
* :func:`outward_lines` — straight lines of E from a valid configuration outward, away from
  the tower axis, far past the reach: they leave the conditioned workspace.

All are deterministic in ``seed``. :func:`load_walking_tasks` reads the set generated once by
``tools/make_planning_tasks.py`` (``pnskit/data/walking_tasks.json``): the generation takes
minutes, a test only re-checks the stored tasks.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..arm import Arm
from ..avoidance.guard import DEFAULT_RATIO_MIN, ConditioningGuard
from ..control.reference import ConstantTwist, StraightLine
from ..errors import InputError
from .ik import BatchIK, rotation_log
from .validity import ValidityChecker

__all__ = ["WalkingTask", "walking_tasks", "witness_path", "crossing_pairs", "outward_lines", "pseudo_inverse_walk",
           "load_walking_tasks", "save_walking_tasks", "WALKING_TASKS_FILE"]

#: The stored walking tasks of the bundled arm (``tools/make_planning_tasks.py``).
WALKING_TASKS_FILE = Path(__file__).resolve().parents[1] / "data" / "walking_tasks.json"
#: Resolved-rate settings of the walk: rate [Hz] and task feedback gain [1/s].
WALK_RATE, WALK_GAIN = 500.0, 50.0


@dataclass(frozen=True)
class WalkingTask:
    """A straight line of E (module doc): ``reference(arm)`` builds it from ``q0``.

    Attributes:
        q0: (n,) start; twist: (6,) ``[v; ω]`` [m/s; rad/s]; duration [s].
        manifold: the Table 1 manifold the walk was aimed at.
        walk_min_ratio: min σ_min/σ_max of the pseudo-inverse's run.
        witness_min_ratio: min σ_min/σ_max of the conditioned witness path.
        seed: the generator's seed; index: the task's number in it.
    """

    q0: np.ndarray
    twist: np.ndarray
    duration: float
    manifold: str
    walk_min_ratio: float
    witness_min_ratio: float
    seed: int
    index: int

    def reference(self, arm: Arm, gain: float = 0.0) -> ConstantTwist:
        """The line as a :class:`~pnskit.control.reference.ConstantTwist` from FK(q0)."""
        return ConstantTwist(duration=self.duration, gain=gain, start=arm.placement(self.q0),
                             twist_value=np.array(self.twist, dtype=float))

    def to_dict(self) -> dict:
        return {"q0": list(map(float, self.q0)), "twist": list(map(float, self.twist)), "duration": self.duration,
                "manifold": self.manifold, "walk_min_ratio": self.walk_min_ratio,
                "witness_min_ratio": self.witness_min_ratio, "seed": self.seed, "index": self.index}

    @classmethod
    def from_dict(cls, d: dict) -> WalkingTask:
        return cls(np.array(d["q0"], float), np.array(d["twist"], float), float(d["duration"]), str(d["manifold"]),
                   float(d["walk_min_ratio"]), float(d["witness_min_ratio"]), int(d["seed"]), int(d["index"]))


def _resolved_rate(arm: Arm, ref, q0: np.ndarray, t0: float, t1: float, dt: float, gain: float,
                   damping: float = 0.0, push=None) -> np.ndarray:
    """``q`` at every step of ``q̇ = J⁺ (ẋ(t) + K e) + push(q, J)`` from ``t0`` to ``t1`` (backward if t1 < t0)."""
    ik = BatchIK(arm)
    kin = ik.kernel.kinematics
    n = int(round(abs(t1 - t0) / dt))
    sgn = 1.0 if t1 >= t0 else -1.0
    q = q0.copy()
    out = np.empty((n + 1, arm.nq))
    out[0] = q
    for k in range(n):
        t = t0 + sgn * k * dt
        J, p, R = kin(q)
        pd, Rd = ref.target(t)
        e = np.concatenate([pd - p, pin.log3(Rd @ R.T)])
        xd = ref.twist(t) + (gain * e if sgn > 0 else 0.0)
        if damping:
            qd = J.T @ np.linalg.solve(J @ J.T + damping ** 2 * np.eye(6), xd)
        else:
            qd = np.linalg.lstsq(J, xd, rcond=None)[0]
        if push is not None:
            qd = qd + push(q, J)
        q = q + sgn * dt * qd
        if not np.isfinite(q).all():
            return out[:k + 1]
        out[k + 1] = q
    return out


def pseudo_inverse_walk(arm: Arm, ref, q0, rate: float = WALK_RATE, gain: float = WALK_GAIN) -> np.ndarray:
    """The pseudo-inverse's run along ``ref`` from ``q0`` (resolved rate with task feedback): q per step."""
    return _resolved_rate(arm, ref, np.asarray(q0, float), 0.0, ref.duration, 1.0 / rate, gain)


def _witness_push(arm: Arm, guard: ConditioningGuard, r_target: float = 0.05, speed: float = 0.5,
                  limit_zone: float = 0.25):
    """Null-space velocity up the σ ratio (below r_target) and away from joint limits (within limit_zone)."""
    mid = 0.5 * (arm.lower + arm.upper)

    def push(q: np.ndarray, J: np.ndarray) -> np.ndarray:
        N = np.eye(arm.nq) - np.linalg.pinv(J) @ J
        v = np.zeros(arm.nq)
        r, g = guard.ratio_gradient(q)
        if r < r_target:
            v += speed * (1.0 - r / r_target) * g / max(float(np.linalg.norm(g)), 1e-12)
        room = np.minimum(q - arm.lower, arm.upper - q)
        near = room < limit_zone
        v[near] += speed * (1.0 - room[near] / limit_zone) * np.sign(mid[near] - q[near])
        return N @ v

    return push


def _on_line(arm: Arm, ref, Q: np.ndarray, dt: float) -> float:
    """Largest position error [m] of E along the samples ``Q`` (one per dt) against ``ref``."""
    _, P, _ = BatchIK(arm).kinematics(Q)
    Pd = np.array([ref.target(k * dt)[0] for k in range(len(Q))])
    return float(np.linalg.norm(P - Pd, axis=1).max())


def walking_tasks(arm: Arm, n: int, seed: int = 0, duration: float = 3.0, ratio_min: float = DEFAULT_RATIO_MIN,
                  walk_below: float = 1e-3, max_trials: int = 2000, progress: bool = False) -> list[WalkingTask]:
    """Up to ``n`` walking tasks (module doc); stops after ``max_trials`` candidates."""
    from ..singularity.published import published_manifolds

    rng = np.random.default_rng(seed)
    checker = ValidityChecker(arm, ratio_min=ratio_min)
    guard = ConditioningGuard(arm)
    manifolds = published_manifolds(arm)
    dt = 1.0 / WALK_RATE
    out: list[WalkingTask] = []
    for trial in range(max_trials):
        if len(out) >= n:
            break
        m = manifolds[int(rng.integers(len(manifolds)))]
        qs = m.sample(1, rng)[0]
        v = rng.normal(size=3)
        v *= rng.uniform(0.04, 0.10) / np.linalg.norm(v)
        w = rng.normal(size=3)
        w *= rng.uniform(0.0, 0.3) / np.linalg.norm(w)
        if np.any(qs < arm.lower + 0.1) or np.any(qs > arm.upper - 0.1) or (
                checker.collision is not None and checker.collision.in_collision(qs)):
            continue
        task = _try_walk(arm, checker, guard, qs, np.r_[v, w], duration, dt, rng, ratio_min, walk_below)
        if task is not None:
            q0, walk, wit = task
            out.append(WalkingTask(q0, np.r_[v, w], duration, m.name, walk, wit, seed, trial))
            if progress:
                print(f"task {len(out)}/{n} (trial {trial}, {m.name}): walk {walk:.1e}, witness {wit:.1e}")
    return out


def _try_walk(arm, checker, guard, qs, twist, duration, dt, rng, ratio_min, walk_below):
    Ms = arm.placement(qs)
    p0 = Ms.translation - twist[:3] * duration / 2
    R0 = pin.exp3(-twist[3:] * duration / 2) @ Ms.rotation
    line = ConstantTwist(duration=duration, start=pin.SE3(R0, p0), twist_value=twist)
    back = _resolved_rate(arm, line, qs + rng.normal(0.0, 1e-3, arm.nq), duration / 2, 0.0, dt, 0.0,
                          damping=1e-3)
    q0 = back[-1]
    margin = 0.02
    if len(back) < 2 or np.any(q0 < arm.lower + margin) or np.any(q0 > arm.upper - margin):
        return None
    if any(checker.reasons(q0)):
        return None
    line = ConstantTwist(duration=duration, start=arm.placement(q0), twist_value=twist)
    walk = pseudo_inverse_walk(arm, line, q0)
    walk_ratio = float(checker.ratio(walk[np.isfinite(walk).all(axis=1)]).min())
    if walk_ratio >= walk_below:
        return None
    wit = _resolved_rate(arm, line, q0, 0.0, duration, dt, WALK_GAIN, push=_witness_push(arm, guard))
    if len(wit) < int(round(duration / dt)) + 1:
        return None
    if np.any(wit < arm.lower + margin) or np.any(wit > arm.upper - margin):
        return None
    wit_ratio = float(checker.ratio(wit).min())
    if wit_ratio < ratio_min or any(checker.reasons(wit[::5], floor=1.0)):
        return None
    if _on_line(arm, line, wit, dt) > 1e-4:
        return None
    return q0, walk_ratio, wit_ratio


def witness_path(arm: Arm, task: WalkingTask) -> np.ndarray:
    """The task's conditioned witness path (module doc), recomputed: q at every step of 1/WALK_RATE."""
    push = _witness_push(arm, ConditioningGuard(arm))
    return _resolved_rate(arm, task.reference(arm), np.asarray(task.q0, float), 0.0, task.duration,
                          1.0 / WALK_RATE, WALK_GAIN, push=push)


def save_walking_tasks(tasks: list[WalkingTask], path: Path = WALKING_TASKS_FILE, note: str = "") -> Path:
    path.write_text(json.dumps({"note": note, "tasks": [t.to_dict() for t in tasks]}, indent=1) + "\n")
    return path


def load_walking_tasks(path: Path = WALKING_TASKS_FILE) -> list[WalkingTask]:
    """The stored walking tasks (module doc)."""
    if not Path(path).is_file():
        raise InputError(f"no stored walking tasks at {path}; run tools/make_planning_tasks.py")
    return [WalkingTask.from_dict(d) for d in json.loads(Path(path).read_text())["tasks"]]


def crossing_pairs(arm: Arm, n: int, seed: int = 0, half_length: tuple[float, float] = (0.3, 0.8),
                   ratio_min: float = DEFAULT_RATIO_MIN, max_trials: int = 5000) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` valid (start, goal) pairs whose straight joint line passes through a point of the map (module doc)."""
    from ..singularity.published import published_manifolds

    rng = np.random.default_rng(seed)
    checker = ValidityChecker(arm, ratio_min=ratio_min)
    manifolds = published_manifolds(arm)
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for _ in range(max_trials):
        if len(out) >= n:
            break
        qs = manifolds[int(rng.integers(len(manifolds)))].sample(1, rng)[0]
        D = rng.normal(size=arm.nq)
        D /= np.linalg.norm(D)
        h = rng.uniform(*half_length)
        qa, qb = qs - h * D, qs + h * D
        if any(checker.reasons(np.array([qa, qb]))):
            continue
        line = qa + np.linspace(0.0, 1.0, 401)[:, None] * (qb - qa)
        if checker.ratio(line).min() < ratio_min:
            out.append((qa, qb))
    return out


def outward_lines(arm: Arm, n: int, seed: int = 0, length: float = 0.8, duration: float = 3.0,
                  ratio_min: float = DEFAULT_RATIO_MIN,
                  max_trials: int = 5000) -> list[tuple[np.ndarray, StraightLine]]:
    """``n`` (q0, line) pairs: E from FK(q0) straight outward (horizontally away from the tower axis,
    tilted up or down by ≤ 30°) by ``length`` [m], orientation fixed — past the reach (module doc)."""
    rng = np.random.default_rng(seed)
    checker = ValidityChecker(arm, ratio_min=ratio_min)
    out: list[tuple[np.ndarray, StraightLine]] = []
    for _ in range(max_trials):
        if len(out) >= n:
            break
        q0 = arm.random_configuration(rng)
        if any(checker.reasons(q0, floor=2.0)):
            continue
        M = arm.placement(q0)
        radial = np.array([M.translation[0], M.translation[1], 0.0])
        if np.linalg.norm(radial) < 0.2:
            continue
        u = radial / np.linalg.norm(radial)
        tilt = rng.uniform(-math.pi / 6, math.pi / 6)
        u = math.cos(tilt) * u + math.sin(tilt) * np.array([0.0, 0.0, 1.0])
        out.append((q0, StraightLine(duration=duration, start=M, end=M.translation + length * u, profile="constant")))
    return out


def pose_error(arm: Arm, Q: np.ndarray, P: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and orientation [rad] errors of E at the rows of ``Q`` against poses ``(P, R)``."""
    _, Pq, Rq = BatchIK(arm).kinematics(np.ascontiguousarray(Q))
    return np.linalg.norm(P - Pq, axis=1), np.linalg.norm(rotation_log(R @ np.transpose(Rq, (0, 2, 1))), axis=1)
