"""Random-start search for singular configurations (eqs. 2–3), chunked for pools and Dask.

Each start q⁰ is drawn uniformly (revolute joints over the whole circle, since
the map ignores joint limits; prismatic joints within their limits) and then
pushed onto the singular set by solving the smooth, square-free problem

    min over (q_S, u):  ‖J(q)ᵀ u‖² + (uᵀu − 1)²,

q_S the searched joints, u ∈ ℝ⁶ a unit left null vector (initialised with the
left singular vector of σ_min at q⁰). Its zero set is exactly {rank J < 6}
(× the unit sphere), and unlike σ_min(q) the residual is smooth where
singular values cross, so Gauss–Newton/trust-region steps
(``scipy.optimize.least_squares``, method ``trf``) converge quadratically to
it. A result is *singular* if σ_min/σ_max ≤ ``keep_ratio`` (1e-8) by the SVD.

Determinism: start ``i`` uses ``numpy.random.default_rng([seed, i])``, so the
outcome of a start does not depend on how starts are chunked or on the worker
that runs them; :func:`run_search` sorts by start index before returning.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from ..arm import Arm
from ..errors import InputError
from .batch import _check, batch_jacobians
from .manifolds import wrap_angle

__all__ = ["SearchResult", "search_starts", "run_search", "default_search_joints", "KEEP_RATIO"]

#: Keep a converged point when σ_min/σ_max ≤ this.
KEEP_RATIO = 1e-8


@dataclass
class SearchResult:
    """Outcome of a search: every start, in start order.

    Attributes:
        start_ids: (S,) start indices.
        configurations: (S, nq) converged configurations (revolute angles wrapped to [−π, π)).
        ratios: (S,) σ_min/σ_max at the converged configuration.
        joints: names of the searched joints.
        frame: frame of the Jacobian.
    """

    start_ids: np.ndarray
    configurations: np.ndarray
    ratios: np.ndarray
    joints: tuple[str, ...]
    frame: str
    keep_ratio: float = KEEP_RATIO
    meta: dict = field(default_factory=dict)

    @property
    def singular(self) -> np.ndarray:
        """Mask of the starts that converged to a singular configuration."""
        return self.ratios <= self.keep_ratio

    @property
    def singular_configurations(self) -> np.ndarray:
        return self.configurations[self.singular]

    @staticmethod
    def merge(parts: Sequence[SearchResult]) -> SearchResult:
        """Concatenate chunk results and sort by start index (deterministic)."""
        ids = np.concatenate([p.start_ids for p in parts])
        order = np.argsort(ids, kind="stable")
        return SearchResult(
            ids[order],
            np.concatenate([p.configurations for p in parts])[order],
            np.concatenate([p.ratios for p in parts])[order],
            parts[0].joints,
            parts[0].frame,
            parts[0].keep_ratio,
        )


def default_search_joints(arm: Arm) -> tuple[str, ...]:
    """For the RTR⁶ arm the five joints that can change rank (SH UA EL LA WT; TR, TL, WP
    never do); for any other arm all joints."""
    rtr = ("SH", "UA", "EL", "LA", "WT")
    if set(rtr) <= set(arm.joint_names) and arm.joint_names[:2] == ("TR", "TL"):
        return rtr
    return arm.joint_names


def _start_configuration(arm: Arm, rng: np.random.Generator) -> np.ndarray:
    revolute = np.array(arm.joint_types) == "revolute"
    lo = np.where(revolute, -np.pi, arm.lower)
    hi = np.where(revolute, np.pi, arm.upper)
    # unbounded prismatic joints (URDF without limits): ±1 m
    lo = np.clip(np.nan_to_num(lo), -1e3, 1e3)
    hi = np.clip(np.nan_to_num(hi), -1e3, 1e3)
    wide = (hi - lo > 100.0) | (hi <= lo)
    lo, hi = np.where(wide, -1.0, lo), np.where(wide, 1.0, hi)
    return rng.uniform(lo, hi)


def _solve_one(arm: Arm, q0: np.ndarray, idx: np.ndarray, fid: int, frame: str, h: float = 1e-6) -> np.ndarray:
    m = len(idx)
    U, _, _ = np.linalg.svd(arm.frame_jacobian(q0, fid))
    x0 = np.concatenate([q0[idx], U[:, -1]])

    def full(x):
        q = q0.copy()
        q[idx] = x[:m]
        return q

    def residual(x):
        J = arm.frame_jacobian(full(x), fid)
        u = x[m:]
        return np.concatenate([J.T @ u, [u @ u - 1.0]])

    def jac(x):
        q = full(x)
        u = x[m:]
        Q = np.repeat(q[None, :], 2 * m + 1, axis=0)
        for k, j in enumerate(idx):
            Q[1 + 2 * k, j] += h
            Q[2 + 2 * k, j] -= h
        Js = batch_jacobians(arm, Q, frame)
        out = np.zeros((arm.nq + 1, m + 6))
        for k in range(m):
            out[: arm.nq, k] = (Js[1 + 2 * k].T @ u - Js[2 + 2 * k].T @ u) / (2 * h)
        out[: arm.nq, m:] = Js[0].T
        out[arm.nq, m:] = 2 * u
        return out

    sol = least_squares(residual, x0, jac=jac, method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=100)
    return full(sol.x)


def search_starts(
    arm: Arm,
    start_ids: Sequence[int] | np.ndarray,
    seed: int = 0,
    frame: str = "E",
    joints: Sequence[str] | None = None,
    keep_ratio: float = KEEP_RATIO,
) -> SearchResult:
    """Run the starts ``start_ids`` (one chunk) and return their results."""
    _check(arm, np.zeros((1, arm.nq)), frame)
    joints = tuple(joints) if joints is not None else default_search_joints(arm)
    idx = np.array([arm.joint_index(j) for j in joints], dtype=int)
    fid = arm.frame_id(frame)
    revolute = np.array(arm.joint_types) == "revolute"
    ids = np.asarray(list(start_ids), dtype=int)
    Qout = np.empty((len(ids), arm.nq))
    ratios = np.empty(len(ids))
    for r, i in enumerate(ids):
        rng = np.random.default_rng([seed, int(i)])
        q0 = _start_configuration(arm, rng)
        q = _solve_one(arm, q0, idx, fid, frame)
        s = np.linalg.svd(arm.frame_jacobian(q, fid), compute_uv=False)
        Qout[r] = np.where(revolute, wrap_angle(q), q)
        ratios[r] = s[-1] / s[0] if s[0] > 0 else 0.0
    return SearchResult(ids, Qout, ratios, joints, frame, keep_ratio)


# ------------------------------------------------------------------ parallel
_ARMS: dict[str, Arm] = {}


def _arm_for(spec: str) -> Arm:
    """Rebuild an arm from ``name`` / ``path.urdf``, optionally ``…#lock=joint:value,…`` (joints frozen)."""
    if spec not in _ARMS:
        from ..robots import load_robot

        base, _, lock = spec.partition("#lock=")
        arm = load_robot(base)
        if lock:
            from .singular_map import reduce_arm

            pairs = [p.split(":") for p in lock.split(",") if p]
            arm, _ = reduce_arm(arm, [j for j, _ in pairs], [float(v) for _, v in pairs], arm.end_frame)
        _ARMS[spec] = arm
    return _ARMS[spec]


def _chunk_task(spec: str, ids: list[int], seed: int, frame: str, joints: tuple[str, ...] | None) -> SearchResult:
    """One independent task: picklable arguments only (the arm is rebuilt per process)."""
    return search_starts(_arm_for(spec), ids, seed, frame, joints)


def _chunks(starts: int, chunk: int, first: int = 0) -> list[list[int]]:
    return [list(range(first + a, first + min(a + chunk, starts))) for a in range(0, starts, chunk)]


def run_search(
    robot: str = "rtr6",
    starts: int = 2000,
    seed: int = 0,
    frame: str | None = None,
    joints: Sequence[str] | None = None,
    workers: int = 2,
    scheduler: str | None = None,
    chunk: int = 50,
    progress: Callable[[int, int], None] | None = None,
    first: int = 0,
) -> SearchResult:
    """Search ``starts`` random starts on a robot (``load_robot`` name or URDF path).

    Chunks of ``chunk`` starts are independent tasks: run in-process
    (``workers=1``), in a local process pool (``workers>1``, default), or on a
    Dask cluster (``scheduler="tcp://host:port"`` or a ``distributed.Client``).
    The merged result is sorted by start index, so the same seed gives the
    same result whatever the worker count. ``progress(done, total)`` is called
    after each finished chunk. ``first`` offsets the start indices (starts
    ``first … first + starts − 1``), so a search can be continued.
    """
    if starts < 1:
        raise InputError(f"starts must be ≥ 1, got {starts}")
    if workers < 1:
        raise InputError(f"workers must be ≥ 1, got {workers}")
    from ..robots import robot_end_frame

    frame = frame or robot_end_frame(robot.partition("#lock=")[0])
    arm = _arm_for(robot)
    _check(arm, np.zeros((1, arm.nq)), frame)  # fail early: unknown frame
    jt = tuple(joints) if joints is not None else None
    if jt is not None:
        for j in jt:
            arm.joint_index(j)
    chunks = _chunks(starts, chunk, first)
    parts: list[SearchResult] = []
    done = 0

    def tick(res: SearchResult) -> None:
        nonlocal done
        parts.append(res)
        done += len(res.start_ids)
        if progress:
            progress(done, starts)

    if scheduler is not None:
        from distributed import Client
        from distributed import as_completed as dask_completed

        client: Client
        if isinstance(scheduler, Client):
            client = scheduler
        else:
            try:
                client = Client(scheduler)
            except ValueError as exc:  # dask's parse of the address ("missing port number", unknown protocol)
                raise InputError(f"scheduler {scheduler!r} is not a Dask scheduler address "
                                 f"(e.g. tcp://host:8786): {exc}") from None
        try:
            futures = [client.submit(_chunk_task, robot, ids, seed, frame, jt, pure=False) for ids in chunks]
            for fut in dask_completed(futures):
                tick(fut.result())
        finally:
            if not isinstance(scheduler, Client):
                client.close()
    elif workers == 1:
        for ids in chunks:
            tick(_chunk_task(robot, ids, seed, frame, jt))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futs = [pool.submit(_chunk_task, robot, ids, seed, frame, jt) for ids in chunks]
            for fut in as_completed(futs):
                tick(fut.result())
    result = SearchResult.merge(parts)
    result.meta = {"robot": robot, "starts": starts, "seed": seed, "chunk": chunk}
    return result
