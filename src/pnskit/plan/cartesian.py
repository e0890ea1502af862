"""Cartesian planning with look-ahead over the redundancy: E on the path, the arm off the map.

:func:`plan_path` keeps E on a :class:`~pnskit.plan.path.CartesianPath` (position ≤ 0.1 mm,
orientation ≤ 1 mrad at every control sample) and chooses the redundancy over the *whole*
path (Descartes-style), so that the arm stays conditioned (σ_min/σ_max ≥ r_min),
collision-free and inside the joint limits where a local method walks into the map:

1. **Stations** τ₀ = 0 < τ₁ < … < τ_M along the path, E moving ≤ ``step_length`` and turning
   ≤ ``step_angle`` between two (:meth:`CartesianPath.stations`).
2. **Layers of self-motion samples** (a beam, dynamic programming). Layer 0 is ``q0`` (or, with
   ``q0=None``, IK solutions from random starts; where none is inside the joint limits, the same
   starts again with the IK inside them, :meth:`~.ik.BatchIK.solve_within`). Each node of layer k
   has children at τ_{k+1}: IK from the node toward the next pose with the null-space pull toward the node displaced by
   ``offset`` [rad] along each of the unit directions of its Jacobian's null space (8 for two
   redundant DOF; 2 for one; none without redundancy) and by nothing. A child is kept if IK
   converged, it is inside the limits, σ_min/σ_max ≥ RATIO_MARGIN · r_min, the joint step is
   ≤ ``max_joint_step``, it is collision-free, and so is the IK point halfway between parent
   and child on the path (which must also lie near the chord: no branch switch). Its cost is the
   parent's plus the edge's time at full speed, ``max_i |Δq_i|/v_i``, weighted up by
   ``1 + log₁₀(r_comf/r)`` where the ratio r is below r_comf = 0.05 (a preference for
   conditioned paths). Children closer than ``merge`` [rad] (∞-norm) are merged (the cheaper
   stays); the layer keeps ``beam`` nodes: the cheapest third, then farthest-point samples of
   the rest (coverage of the self-motion manifold: this is what lets the search look ahead —
   a branch that runs into the map later is dropped there, others continue). Where no child
   survives, the interval is halved (up to :data:`SUBDIVISIONS` times) before the search gives up:
   near the boundary of the valid set the joints move much per unit of path.
3. **Back-tracking** from the cheapest node of the last layer gives the station configurations.
4. **Local refinement**: sweeps that move each interior station toward the mean of its
   neighbours on its self-motion manifold (IK with that pull), kept where still valid
   (smaller, smoother joint motion).
5. **Fine samples**: IK at sub-stations, ≤ ``resolution`` [rad] apart in q, seeded on the
   chord; all checked (limits, conditioning with the margin, collision, continuity). A cubic
   spline q(τ) through them is checked for the pose error at the midpoints and refined there
   (a station the IK takes out of the joint limits is solved again inside them:
   :meth:`~.ik.BatchIK.solve_within`, a proxsuite QP a Newton step).
6. **Timing**: TOPP-RA along τ (:func:`~pnskit.plan.timing.time_path`: retried on a finer grid, then
   the conservative trapezoid of the same spline — a found path is not discarded); every control
   sample is verified: pose error, σ ratio ≥ r_min, collisions (at ≤ resolution/4 spacing).

Before the search, a path with a pose farther from the chain's base than the arm's reach
(:func:`reach_bound`: the sum of its link lengths) is refused at once: ``fraction = 0``,
status :attr:`~pnskit.plan.PlanStatus.UNREACHABLE` (``"unreachable pose"``); the message
says where it leaves the reach (plan the part before it on its own).

If no node survives at station k+1, the plan stops at τ_k: ``fraction = τ_k / duration`` and
``status`` (:class:`~pnskit.plan.PlanStatus`; ``reason`` in words) is the furthest stage the
children of that station reached: ``"collision"``
(conditioned, inside the limits, colliding), ``"unavoidable singularity"`` (on the path but
all below the floor — e.g. the workspace boundary, where the L families lie), ``"joint
limit"``, or ``"unreachable pose"`` (IK did not converge from any node). The ``message``
adds whether random-restart IK finds valid configurations there at all (then the pose is
reachable but not from the planned ones).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, fields, replace

import numpy as np
import pinocchio as pin

from ..arm import Arm
from ..collision import Obstacle, as_obstacles
from ..errors import InputError
from ._options import MAX_SEED, check_shared_fields, checked_integer, checked_number, merged_options
from .escape import DEFAULT_ESCAPE_RADIUS, Escape, self_motion_escapes
from .ik import BatchIK, rotation_log
from .path import CartesianPath
from .speed_cap import controller_speed_cap
from .timing import Timed, TimingError, time_path
from .trajectory import PlanStatus, Trajectory
from .validity import COLLISION, LIMIT, MOTION_RESOLUTION, RATIO_MARGIN, SINGULARITY, ValidityChecker, ValidityOptions

__all__ = ["plan_path", "UNREACHABLE", "SINGULAR", "COLLIDES", "JOINT_LIMIT", "PathOptions", "reach_bound"]

UNREACHABLE, SINGULAR, COLLIDES, JOINT_LIMIT = "unreachable pose", "unavoidable singularity", "collision", "joint limit"
#: The status of each reason of a plan that stops short.
_STATUS = {UNREACHABLE: PlanStatus.UNREACHABLE, SINGULAR: PlanStatus.UNAVOIDABLE_SINGULARITY,
           COLLIDES: PlanStatus.COLLISION, JOINT_LIMIT: PlanStatus.JOINT_LIMIT, "timing": PlanStatus.TIMING}
#: The reason for a start that the validity check refuses, by the check's verdict.
_START_REASON = {SINGULARITY: SINGULAR, COLLISION: COLLIDES, LIMIT: JOINT_LIMIT}
#: plan_path's keywords of 0.1, now fields of PathOptions (and of its ValidityOptions).
_FLAT = frozenset({"ratio_min", "clearance", "seed", "rate", "velocity_scale", "acceleration_scale", "escape_radius"})
#: σ ratio above which the cost has no conditioning penalty (module doc, step 2).
RATIO_COMFORT = 0.05
#: IK convergence for stations and fine samples [m, rad] (far below the path tolerances).
IK_TOL = 1e-10
#: Newton steps of the IK inside the joint limits (:meth:`~.ik.BatchIK.solve_within`: one proxsuite QP a step
#: and row), the last resort of a layer or a refinement station the unconstrained IK took out of the limits.
LIMITED_IK_ITERS = 30
#: Halvings of a station interval tried where a layer has no valid child (``_advance``).
SUBDIVISIONS = 3


@dataclass(frozen=True)
class PathOptions:
    """Options of :func:`plan_path` (module doc); the defaults are the tested ones.

    Checked on construction: a bad field raises :class:`~pnskit.errors.InputError` naming it.

    Attributes:
        step_length: [m] the longest move of E between two stations (step 1; > 0).
        step_angle: [rad] the largest turn of E between two stations (step 1; > 0).
        beam: nodes kept per layer (step 2; integer ≥ 1).
        offset: [rad] the null-space displacement of the IK pulls (step 2; > 0).
        merge: [rad] the ∞-norm distance under which two children merge (step 2; > 0).
        max_joint_step: [rad] the largest joint step between two stations (step 2; > 0).
        smoothing_sweeps: the sweeps of the local refinement (step 4; integer ≥ 0).
        resolution: [rad] the spacing of the fine samples in q (step 5; > 0).
        position_tolerance: [m] E's position error at every control sample (> 0).
        orientation_tolerance: [rad] E's orientation error at every control sample (> 0).
        restarts: the random-restart IK starts (``q0=None``, diagnosis; integer ≥ 1).
        seed: for the random restarts (``q0=None`` and the failure diagnosis), an integer ≥ 0.
        rate: [Hz] the control rate of the samples (> 0).
        velocity_scale, acceleration_scale: fractions in (0, 1] of the arm's limits.
        escape_radius: [rad | m] the longest self-motion (E at the path's start pose) that leaves a ``q0``
            on the map or inside the clearance margin, σ_min/σ_max rising monotonically along it
            (:func:`~pnskit.plan.escape.self_motion_escapes`; ≥ 0; 0: refuse such a ``q0``).
        validity: the validity criteria (:class:`~pnskit.plan.validity.ValidityOptions`), shared with
            :func:`~pnskit.plan.plan_motion`.
        speed_cap: time the path (and a start's self-motion escape) inside the avoiding controller's speed cap
            too, as :class:`~pnskit.plan.MotionOptions`' ``speed_cap`` (:mod:`~pnskit.plan.speed_cap`): slower
            near the map, followed there by ``PNS(arm, avoid_singularities=True)`` without leaving the path.
            Default ``False``: the speed and acceleration limits alone.
    """

    step_length: float = 0.01
    step_angle: float = 0.05
    beam: int = 24
    offset: float = 0.06
    merge: float = 2e-3
    max_joint_step: float = 0.5
    smoothing_sweeps: int = 10
    resolution: float = MOTION_RESOLUTION
    position_tolerance: float = 1e-4
    orientation_tolerance: float = 1e-3
    restarts: int = 48
    seed: int = 0
    rate: float = 1000.0
    velocity_scale: float = 1.0
    acceleration_scale: float = 1.0
    escape_radius: float = DEFAULT_ESCAPE_RADIUS
    validity: ValidityOptions = field(default_factory=ValidityOptions)
    speed_cap: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.speed_cap, bool):
            raise InputError(f"speed_cap must be True or False, got {self.speed_cap!r}")

        def positive(x: float) -> bool:
            return x > 0

        def station_step(x: float) -> bool:  # 1e-300 asked numpy for more stations than it can hold
            return 1e-6 <= x <= 10.0

        checks = {"step_length": ("a length in [1e-6, 10] [m]", station_step),
                  "step_angle": ("an angle in [1e-6, π] [rad]", lambda x: 1e-6 <= x <= math.pi),
                  "offset": ("a positive distance [rad]", positive), "merge": ("a positive distance [rad]", positive),
                  "max_joint_step": ("a positive distance [rad]", positive),
                  "position_tolerance": ("a positive length [m]", positive),
                  "orientation_tolerance": ("a positive angle [rad]", positive)}
        for name, (what, ok) in checks.items():
            object.__setattr__(self, name, checked_number(name, getattr(self, name), what, ok))
        # counts a run does not outgrow (10**12 smoothing sweeps hung); the seed as MotionOptions' seed
        for name, minimum, maximum in (("beam", 1, 10_000), ("smoothing_sweeps", 0, 10_000), ("restarts", 1, 10_000),
                                       ("seed", 0, MAX_SEED)):
            object.__setattr__(self, name, checked_integer(name, getattr(self, name), minimum, maximum))
        check_shared_fields(self, ValidityOptions)

    def check(self) -> None:
        """Nothing left to check: the fields are checked on construction (kept for callers of 0.1)."""

    def as_dict(self) -> dict:
        """The fields as plain JSON values (a Trajectory's ``info``)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "validity"}
        out["validity"] = self.validity.as_dict()
        return out


@dataclass
class _Layer:
    Q: np.ndarray  # (B, n) configurations
    cost: np.ndarray  # (B,)
    parent: np.ndarray  # (B,) index into the previous layer


class _Failure:
    """What the children of a failed station reached (module doc, last paragraph)."""

    def __init__(self) -> None:
        self.counts = {UNREACHABLE: 0, JOINT_LIMIT: 0, SINGULAR: 0, COLLIDES: 0}

    def add(self, reason: str, k: int = 1) -> None:
        self.counts[reason] += k

    @property
    def reason(self) -> str:
        for r in (COLLIDES, SINGULAR, JOINT_LIMIT):
            if self.counts[r]:
                return r
        return UNREACHABLE


class _Search:
    """Steps 2–5 of the module doc for one request."""

    def __init__(self, arm: Arm, path: CartesianPath, checker: ValidityChecker, opts: PathOptions,
                 rng: np.random.Generator) -> None:
        self.arm, self.path, self.checker, self.opts, self.rng = arm, path, checker, opts, rng
        self.ik = BatchIK(arm, checker.frame)
        self.v = np.where(np.isfinite(arm.velocity_limit) & (arm.velocity_limit > 0), arm.velocity_limit, 1.0)
        self.floor = RATIO_MARGIN * checker.ratio_min
        self.r = arm.nq - 6
        #: the avoiding controller's speed cap the timing keeps (``PathOptions.speed_cap``), or None
        self.speed_cap = controller_speed_cap(arm, 1.0 / opts.rate) if opts.speed_cap else None

    # --------------------------------------------------------------- helpers
    def _directions(self) -> np.ndarray:
        """Unit directions in the null-space coordinates (step 2), the zero offset first."""
        r = self.r
        if r <= 0:
            return np.zeros((1, 0))
        if r == 1:
            return np.array([[0.0], [1.0], [-1.0]])
        if r == 2:
            a = np.arange(8) * np.pi / 4
            return np.vstack([[0.0, 0.0], np.column_stack([np.cos(a), np.sin(a)])])
        eye = np.eye(r)
        return np.vstack([np.zeros(r), eye, -eye])

    def _valid_rows(self, Q: np.ndarray, J: np.ndarray, floor: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(inside limits, conditioned, ratio) per row, from the IK's final Jacobians."""
        inside = ((Q >= self.checker.lower) & (Q <= self.checker.upper)).all(axis=1)
        s = np.linalg.svd(J, compute_uv=False)
        ratio = s[:, -1] / np.maximum(s[:, 0], 1e-300)
        ok = ratio >= floor if self.checker.singular == "ratio" else self.checker.conditioned(Q, RATIO_MARGIN)
        return np.asarray(inside), np.asarray(ok), ratio

    def inside(self, Q: np.ndarray) -> np.ndarray:
        """(N,) bool: each row inside the joint limits (the checker's tolerance)."""
        return ((Q >= self.checker.lower) & (Q <= self.checker.upper)).all(axis=1)

    def _collides(self, q: np.ndarray) -> bool:
        cm = self.checker.collision
        return cm is not None and cm.in_collision(np.ascontiguousarray(q), self.checker.clearance)

    def _edge_cost(self, dq: np.ndarray, ratio: np.ndarray) -> np.ndarray:
        t = (np.abs(dq) / self.v).max(axis=1)
        return t * (1.0 + np.log10(np.maximum(RATIO_COMFORT / np.maximum(ratio, 1e-300), 1.0)))

    # ------------------------------------------------------------- layers
    def first_layer(self, q0: np.ndarray | None, P0: np.ndarray, R0: np.ndarray) -> tuple[_Layer | None, _Failure]:
        """Layer 0: ``q0``, or valid IK solutions from random starts (step 2)."""
        fail = _Failure()
        if q0 is not None:
            return _Layer(q0[None, :].copy(), np.zeros(1), np.full(1, -1)), fail
        seeds = self.arm.random_configuration(self.rng, self.opts.restarts)
        res = self.ik.solve(seeds, P0, R0, iterations=60, tol=IK_TOL)
        keep = self._accept(res.q, res.J, res.converged, fail)
        if not keep.size and fail.counts[JOINT_LIMIT]:  # the same starts, every iterate inside the limits
            res = self.ik.solve_within(seeds, P0, R0, self.arm.lower, self.arm.upper, iterations=LIMITED_IK_ITERS,
                                       tol=IK_TOL)
            keep = self._accept(res.q, res.J, res.converged, _Failure())  # the failure stays the first one
        if not keep.size:
            return None, fail
        Q = _merged(res.q[keep], np.zeros(keep.size), self.opts.merge)[0]
        return _Layer(Q, np.zeros(len(Q)), np.full(len(Q), -1)), fail

    def _accept(self, Q: np.ndarray, J: np.ndarray, converged: np.ndarray, fail: _Failure) -> np.ndarray:
        """Indices of rows that converged, are inside the limits, conditioned and collision-free."""
        inside, cond, _ = self._valid_rows(Q, J, self.floor)
        fail.add(UNREACHABLE, int((~converged).sum()))
        fail.add(JOINT_LIMIT, int((converged & ~inside).sum()))
        fail.add(SINGULAR, int((converged & inside & ~cond).sum()))
        out = []
        for i in np.flatnonzero(converged & inside & cond):
            if self._collides(Q[i]):
                fail.add(COLLIDES)
            else:
                out.append(i)
        return np.array(out, dtype=int)

    def expand(self, layer: _Layer, tau0: float, tau1: float, pose1, pose_mid) -> tuple[_Layer | None, _Failure]:
        """Layer k+1 from layer k (step 2)."""
        o = self.opts
        fail = _Failure()
        B, n = layer.Q.shape
        D = self._directions()
        J0 = self.ik.kinematics(layer.Q)[0]
        if self.r > 0:
            N = self.ik.null_space(J0)  # (B, n, r)
            offsets = np.einsum("bnr,dr->bdn", N, D) * o.offset  # (B, d, n)
        else:
            offsets = np.zeros((B, 1, n))
        parent = np.repeat(np.arange(B), offsets.shape[1])
        seeds = np.repeat(layer.Q, offsets.shape[1], axis=0)
        pref = seeds + offsets.reshape(-1, n)
        res = self.ik.solve(seeds, pose1[0], pose1[1], q_pref=pref, iterations=12, tol=IK_TOL)
        dq = res.q - seeds
        inside, cond, ratio = self._valid_rows(res.q, res.J, self.floor)
        small = np.abs(dq).max(axis=1) <= o.max_joint_step
        conv = res.converged & small
        fail.add(UNREACHABLE, int((~conv).sum()))
        fail.add(JOINT_LIMIT, int((conv & ~inside).sum()))
        fail.add(SINGULAR, int((conv & inside & ~cond).sum()))
        ok = np.flatnonzero(conv & inside & cond)
        if not ok.size:
            return None, fail
        cost = layer.cost[parent[ok]] + self._edge_cost(dq[ok], ratio[ok])
        Q, cost, keep = _merged(res.q[ok], cost, o.merge)
        par = parent[ok][keep]
        order = self._selection_order(Q, cost)
        chosen: list[int] = []
        pos, chunk = 0, max(2 * o.beam, 16)
        while len(chosen) < o.beam and pos < len(order):
            cand = np.array(order[pos:pos + chunk])
            pos += chunk
            mids, ok_mid = self._midpoints(layer.Q[par[cand]], Q[cand], pose_mid, fail)
            for j, i in enumerate(cand):
                if len(chosen) >= o.beam:
                    break
                if not ok_mid[j]:
                    continue
                if self._collides(Q[i]) or self._collides(mids[j]):
                    fail.add(COLLIDES)
                    continue
                chosen.append(int(i))
        if not chosen:
            return None, fail
        idx = np.array(chosen)
        return _Layer(Q[idx], cost[idx], par[idx]), fail

    def _selection_order(self, Q: np.ndarray, cost: np.ndarray) -> list[int]:
        """Candidates in the order they are offered to the beam: the cheapest third, then
        farthest-point order of the rest (step 2), then everything else by cost."""
        by_cost = list(np.argsort(cost, kind="stable"))
        n_cheap = max(1, self.opts.beam // 3)
        head = by_cost[:n_cheap]
        rest = by_cost[n_cheap:]
        if not rest:
            return head
        W = Q / self.v
        dmin = np.min(np.linalg.norm(W[rest][:, None, :] - W[head][None, :, :], axis=2), axis=1)
        picked = []
        remaining = np.ones(len(rest), dtype=bool)
        for _ in range(min(len(rest), 2 * self.opts.beam)):
            j = int(np.argmax(np.where(remaining, dmin, -1.0)))
            if not remaining[j]:
                break
            picked.append(rest[j])
            remaining[j] = False
            dmin = np.minimum(dmin, np.linalg.norm(W[rest] - W[rest[j]], axis=1))
        tail = [rest[j] for j in np.flatnonzero(remaining)]
        return head + picked + tail

    def _midpoints(self, QA: np.ndarray, QB: np.ndarray, pose_mid, fail: _Failure) -> tuple[np.ndarray, np.ndarray]:
        """IK points halfway along the path between parents ``QA`` and children ``QB`` and whether each is
        inside the limits, conditioned and near the chord (no branch switch); collisions are the caller's."""
        mid = 0.5 * (QA + QB)
        res = self.ik.solve(mid, pose_mid[0], pose_mid[1], q_pref=mid, iterations=12, tol=IK_TOL)
        near = np.abs(res.q - mid).max(axis=1) <= 0.5 * np.abs(QB - QA).max(axis=1) + 1e-3
        conv = res.converged & near
        inside, cond, _ = self._valid_rows(res.q, res.J, self.floor)
        fail.add(UNREACHABLE, int((~conv).sum()))
        fail.add(JOINT_LIMIT, int((conv & ~inside).sum()))
        fail.add(SINGULAR, int((conv & inside & ~cond).sum()))
        return res.q, conv & inside & cond

    # ------------------------------------------------------------ refinement
    def smooth(self, Q: np.ndarray, poses: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """Step 4: pull interior stations toward their neighbours' mean on their self-motion manifolds."""
        Q = Q.copy()
        M = len(Q)
        if M < 3 or self.r <= 0:
            return Q
        P, R = poses
        for _ in range(self.opts.smoothing_sweeps):
            target = Q.copy()
            target[1:-1] = 0.5 * (Q[:-2] + Q[2:])
            idx = np.arange(1, M - 1)  # the start is given; the free end keeps the search's choice
            res = self.ik.solve(Q[idx], P[idx], R[idx], q_pref=target[idx], iterations=6, tol=IK_TOL)
            inside, cond, _ = self._valid_rows(res.q, res.J, self.floor)
            step = np.abs(res.q - Q[idx]).max(axis=1) <= self.opts.offset
            for j, i in enumerate(idx):
                if res.converged[j] and inside[j] and cond[j] and step[j] and not self._collides(res.q[j]):
                    Q[i] = res.q[j]
        return Q

    def fine(self, taus: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, str]:
        """Step 5: fine samples between the stations. Returns ``(tau, Q_fine, k_fail, reason)``:
        ``k_fail`` the first station interval that failed (−1: none)."""
        res_q = self.opts.resolution
        T, S = [taus[:1]], [Q[:1]]
        for k in range(len(taus) - 1):
            m = max(2, int(math.ceil(np.linalg.norm(Q[k + 1] - Q[k]) / res_q)))
            x = np.linspace(0.0, 1.0, m + 1)[1:-1]
            tau_k = taus[k] + x * (taus[k + 1] - taus[k])
            seed = Q[k] + x[:, None] * (Q[k + 1] - Q[k])
            P, R = self.path.poses(tau_k)
            res = self.ik.solve(seed, P, R, q_pref=seed, iterations=12, tol=IK_TOL)
            sub = np.vstack([Q[k:k + 1], res.q, Q[k + 1:k + 2]])
            steps = np.linalg.norm(np.diff(sub, axis=0), axis=1)
            expected = np.linalg.norm(Q[k + 1] - Q[k]) / m
            if not res.converged.all() or steps.max() > 3.0 * expected + 1e-6:
                return np.concatenate(T), np.vstack(S), k, UNREACHABLE
            inside, cond, _ = self._valid_rows(res.q, res.J, self.floor)
            if not inside.all():
                return np.concatenate(T), np.vstack(S), k, JOINT_LIMIT
            if not cond.all():
                return np.concatenate(T), np.vstack(S), k, SINGULAR
            if any(self._collides(q) for q in res.q):
                return np.concatenate(T), np.vstack(S), k, COLLIDES
            T += [tau_k, taus[k + 1:k + 2]]
            S += [res.q, Q[k + 1:k + 2]]
        return np.concatenate(T), np.vstack(S), -1, ""

    def pose_errors(self, Q: np.ndarray, tau: np.ndarray, poses=None) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] and orientation [rad] error of E at ``Q`` against the path at ``tau``
        (``poses``: the path's poses there, if already known)."""
        _, P, R = self.ik.kinematics(np.ascontiguousarray(Q))
        Pd, Rd = self.path.poses(tau) if poses is None else poses
        ep = np.linalg.norm(Pd - P, axis=1)
        er = np.linalg.norm(rotation_log(Rd @ np.transpose(R, (0, 2, 1))), axis=1)
        return ep, er

    def densify(self, tau: np.ndarray, Q: np.ndarray, rounds: int = 4) -> tuple[np.ndarray, np.ndarray]:
        """Step 5: add IK samples where the spline's midpoints leave the path by > ¼ of the tolerances."""
        from scipy.interpolate import CubicSpline

        o = self.opts
        for _ in range(rounds):
            if len(tau) < 3:
                break
            mid = 0.5 * (tau[:-1] + tau[1:])
            Qm = CubicSpline(tau, Q, bc_type="not-a-knot")(mid)
            ep, er = self.pose_errors(Qm, mid)
            bad = np.flatnonzero((ep > 0.25 * o.position_tolerance) | (er > 0.25 * o.orientation_tolerance))
            if not bad.size:
                break
            P, R = self.path.poses(mid[bad])
            res = self.ik.solve(Qm[bad], P, R, q_pref=Qm[bad], iterations=12, tol=IK_TOL)
            ok = res.converged & self.inside(res.q)  # an IK point past a joint limit is no sample of the path
            good = bad[ok]
            if not good.size:
                break
            tau = np.concatenate([tau, mid[good]])
            Q = np.vstack([Q, res.q[ok]])
            order = np.argsort(tau, kind="stable")
            tau, Q = tau[order], Q[order]
        return tau, Q

    def global_check(self, tau: float) -> str:
        """Random-restart IK at the path pose ``tau``: whether valid configurations exist there at all."""
        P, R = self.path.poses(np.array([tau]))
        seeds = self.arm.random_configuration(self.rng, self.opts.restarts)
        res = self.ik.solve(seeds, P[0], R[0], iterations=60, tol=IK_TOL)
        fail = _Failure()
        found = self._accept(res.q, res.J, res.converged, fail)
        if not found.size and fail.counts[JOINT_LIMIT]:
            res = self.ik.solve_within(seeds, P[0], R[0], self.arm.lower, self.arm.upper,
                                       iterations=LIMITED_IK_ITERS, tol=IK_TOL)
            found = self._accept(res.q, res.J, res.converged, _Failure())
        if found.size:
            return (f"random-restart IK finds {found.size} valid configurations at τ = {tau:.4g}, "
                    "but none continues the planned ones")
        return f"random-restart IK ({self.opts.restarts} starts) finds no valid configuration at τ = {tau:.4g} either"


def _merged(Q: np.ndarray, cost: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows of ``Q`` merged on a grid of cell ``tol`` (the cheapest per cell); returns (Q, cost, kept indices)."""
    order = np.argsort(cost, kind="stable")
    seen: set[tuple[int, ...]] = set()
    keep = []
    for i in order:
        key = tuple(np.floor(Q[i] / tol).astype(np.int64).tolist())
        if key not in seen:
            seen.add(key)
            keep.append(i)
    idx = np.array(keep, dtype=int)
    return Q[idx], cost[idx], idx


def _check_start(arm: Arm, q0, path: CartesianPath, checker: ValidityChecker, opts: PathOptions):
    """``q0`` validated: inside the limits and with E on the path's start (InputError otherwise)."""
    if q0 is None:
        return None
    q = arm.check_within_limits(q0, "q0")
    M = arm.placement(q, checker.frame)
    P, R = path.poses(np.array([0.0]))
    ep = float(np.linalg.norm(P[0] - M.translation))
    er = float(np.linalg.norm(pin.log3(R[0] @ M.rotation.T)))
    if ep > opts.position_tolerance or er > opts.orientation_tolerance:
        raise InputError(f"q0 puts {checker.frame} {ep * 1e3:.3f} mm and {er * 1e3:.3f} mrad from the path's start "
                         f"(tolerances {opts.position_tolerance * 1e3:g} mm, "
                         f"{opts.orientation_tolerance * 1e3:g} mrad)")
    return q


def reach_bound(arm: Arm, frame: str) -> tuple[np.ndarray, float]:
    """``(o, R)``: the origin o of the chain's first joint (world, [m]) and a radius R [m] that no
    placement of ``frame`` leaves, ‖p_frame(q) − o‖ ≤ R for every q inside the limits.

    Each joint's origin is its parent's plus its placement offset ``t_i`` (rotated) plus, for a
    prismatic joint, ``q_i`` along its axis, so by the triangle inequality
    ``R = Σ_{i>1} ‖t_i‖ + Σ_prismatic max(|lower_i|, |upper_i|) + ‖t_frame‖`` over the joints
    supporting the frame (a revolute joint moves no origin)."""
    model = arm.model
    fr = model.frames[arm.frame_id(frame)]
    support = [j for j in model.supports[fr.parentJoint] if j > 0]
    origin = np.array(model.jointPlacements[support[0]].translation) if support else np.zeros(3)
    R = float(np.linalg.norm(fr.placement.translation))
    for j in support:
        if j != support[0]:
            R += float(np.linalg.norm(model.jointPlacements[j].translation))
        idx = model.joints[j].idx_q
        if model.joints[j].shortname().startswith(("JointModelP", "JointModelPrismatic")):
            R += float(max(abs(model.lowerPositionLimit[idx]), abs(model.upperPositionLimit[idx])))
    return origin, R


def plan_path(arm: Arm, q0, path, obstacles: Obstacle | Iterable[Obstacle] = (), options: PathOptions | None = None,
              *, validity: ValidityChecker | None = None, progress: bool = False, **deprecated) -> Trajectory:
    """E along ``path`` with the redundancy planned over the whole path (module doc).

    Args:
        arm: the arm (a serial chain; 6 task dimensions, so ``arm.nq − 6`` redundant DOF).
        q0: the start configuration (E at the path's start within the tolerances), or ``None``
            to let the planner choose it too.
        path: a pnskit Reference or a list of poses (:class:`~pnskit.plan.path.CartesianPath`).
        obstacles: :class:`~pnskit.collision.Obstacle` objects in world coordinates (or one).
        options: :class:`PathOptions` (seed, rate, speed scales, escape radius, stations, beam, tolerances,
            and the validity criteria as :class:`~pnskit.plan.validity.ValidityOptions`); default
            ``PathOptions()``.
        validity: a prebuilt :class:`ValidityChecker` (then ``obstacles`` and ``options.validity`` are its:
            other obstacles or non-default criteria beside it raise :class:`~pnskit.errors.InputError`).
        progress: show a progress bar over the stations (rich).
        **deprecated: the flat keywords of the previous release (``seed=``, ``ratio_min=``, ``clearance=``,
            …), merged into ``options`` with a DeprecationWarning (a keyword that contradicts a field
            ``options`` sets: :class:`~pnskit.errors.InputError`); removed in the next release.

    Returns:
        A :class:`~pnskit.plan.Trajectory`; ``fraction`` < 1 with ``reason`` where it stops short.
    """
    started = time.perf_counter()
    opts = merged_options("plan_path", PathOptions, options, deprecated, _FLAT, obstacles)
    seed, rate, velocity_scale, acceleration_scale = opts.seed, opts.rate, opts.velocity_scale, opts.acceleration_scale
    escape_radius = opts.escape_radius
    if arm.nq < 6:
        raise InputError(f"plan_path needs an arm with ≥ 6 joints for a 6-D pose path; this one has {arm.nq}")
    obstacles = as_obstacles(obstacles)  # one Obstacle or a list of them
    checker = ValidityChecker.for_planner("plan_path", arm, obstacles, opts.validity, validity)
    start_pose = None if q0 is None else arm.placement(arm.check_q(q0, "q0"), checker.frame)
    cpath = CartesianPath(path, start=start_pose)
    q_start = _check_start(arm, q0, cpath, checker, opts)
    search = _Search(arm, cpath, checker, opts, np.random.default_rng(seed))
    info: dict = {"seed": seed, "ratio_min": checker.ratio_min, "clearance": checker.clearance,
                  "path_duration": cpath.duration, "options": opts.as_dict(), "speed_cap": search.speed_cap is not None}
    if q_start is not None:
        why = checker.describe(q_start)
        in_contact = checker.collision is not None and checker.collision.in_collision(q_start, 0.0)
        if why and not in_contact and escape_radius > 0:
            p_start, R_start = cpath.poses(np.array([0.0]))
            for esc in self_motion_escapes(checker, search.ik, q_start, p_start[0], R_start[0], escape_radius,
                                           seed=seed, tol=IK_TOL):
                main = plan_path(arm, esc.end, path, options=replace(opts, escape_radius=0.0), validity=checker)
                out = _escaped(arm, search, esc, main, rate, velocity_scale, acceleration_scale, started)
                if out is not None:
                    return out
            why += f"; no self-motion of ≤ {escape_radius:g} rad leaves it monotonically (escape_radius)"
        if why:
            # in contact: the contact refuses it (no escape is tried), whatever the first failed check
            reason = COLLIDES if in_contact else _START_REASON[checker.reasons(q_start[None, :], floor=1.0)[0] or LIMIT]
            cm = checker.collision
            if cm is not None and in_contact and not why.startswith("in collision"):
                d, k = cm.min_distance(q_start)
                a, b = cm.pairs[k]
                why = f"in collision: {a} and {b} at {d * 1e3:.1f} mm (in contact); {why}"
            return _result(arm, search, np.array([0.0]), q_start[None, :], 0.0, reason,
                           f"the start is {why}", info, started, rate, velocity_scale, acceleration_scale,
                           status=PlanStatus.START_INVALID)
    taus = cpath.stations(opts.step_length, opts.step_angle)
    beyond = _beyond_reach(arm, checker.frame, cpath, taus)
    if beyond is not None:  # refused before any search: no plan can follow the whole path
        q_any = q_start if q_start is not None else arm.neutral()
        return _result(arm, search, np.array([0.0]), q_any[None, :], 0.0, UNREACHABLE, beyond[1], info,
                       started, rate, velocity_scale, acceleration_scale, poses=cpath.poses(np.array([0.0])))
    info["stations"] = taus.tolist()
    chain, reached, fail = _beam_search(search, taus, q_start, progress)
    if chain is None:
        P0 = cpath.poses(np.array([0.0]))
        q_any = q_start if q_start is not None else arm.neutral()
        return _result(arm, search, np.array([0.0]), q_any[None, :], 0.0, fail.reason,
                       f"no valid configuration at the path's start; {search.global_check(0.0)}"
                       if q_start is None else "", info, started, rate, velocity_scale, acceleration_scale,
                       poses=P0)
    return _finish_path(arm, search, taus, reached, chain, fail, info, started, rate, velocity_scale,
                        acceleration_scale)


def _escaped(arm: Arm, search: _Search, esc: Escape, main: Trajectory, rate: float, vs: float, as_: float,
             started: float) -> Trajectory | None:
    """The self-motion ``esc`` (timed rest to rest, E at the start pose, τ = 0) followed by ``main``;
    None if its control samples leave the pose tolerances or (from a singular start) σ does not
    rise monotonically at them (then the next escape is tried)."""
    dt = 1.0 / rate
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(esc.q, axis=0), axis=1))])
    try:
        part = time_path(chord, esc.q, arm.velocity_limit * vs, arm.acceleration_limit * as_, dt, arm.lower,
                         arm.upper, velocity_cap=search.speed_cap)
    except TimingError:
        return None
    part_q = part.q.copy()
    part_q[-1] = esc.end  # the timed end is the escape's end (to rounding)
    P0, R0 = search.path.poses(np.zeros(len(part_q)))
    ep, er = search.pose_errors(part_q, np.zeros(len(part_q)), (P0, R0))
    r = search.checker.ratio(part_q)
    o = search.opts
    if ep.max() > o.position_tolerance or er.max() > o.orientation_tolerance:
        return None
    if esc.ratio[0] < search.checker.ratio_min and np.any(np.diff(r) < 0.0):
        return None
    if not search.checker.conditioned(part_q[-1:], 1.0)[0] and esc.ratio[0] >= search.checker.ratio_min:
        return None
    T0 = part.t[-1]
    info = dict(main.info)
    info["start_escape"] = {"length": esc.length, "ratio": [float(esc.ratio[0]), float(esc.ratio[-1])],
                            "q": esc.end.tolist(), "duration": float(T0)}
    info["planning_time"] = time.perf_counter() - started
    info["duration"] = float(T0 + main.duration)
    traj = Trajectory(np.concatenate([part.t, main.t[1:] + T0]), np.vstack([part_q, main.q[1:]]),
                      np.vstack([part.qdot, main.qdot[1:]]), np.vstack([part.qddot, main.qddot[1:]]),
                      np.concatenate([np.zeros(len(part_q)), main.tau[1:]]), np.vstack([P0, main.target_position[1:]]),
                      np.concatenate([R0, main.target_rotation[1:]]), fraction=main.fraction, status=main.status,
                      reason=main.reason, message=main.message, joint_names=main.joint_names, frame=main.frame,
                      obstacles=main.obstacles, info=info)
    return traj.bind(arm)


def _beyond_reach(arm: Arm, frame: str, cpath: CartesianPath, taus: np.ndarray) -> tuple[float, str] | None:
    """``(τ, message)`` of the first path pose (at the stations and 4000 points between) beyond
    :func:`reach_bound`; None if the whole path is within it."""
    origin, R = reach_bound(arm, frame)
    tau = np.union1d(taus, np.linspace(0.0, cpath.duration, 4001))
    d = np.linalg.norm(cpath.poses(tau)[0] - origin, axis=1)
    out = np.flatnonzero(d > R)
    if not out.size:
        return None
    k = int(out[0])
    return float(tau[k]), (f"the path's pose at τ = {tau[k]:.4g} is {d[k]:.3f} m from the chain's base, beyond the "
                           f"arm's reach ({R:.3f} m, the sum of its link lengths): unreachable from there on")


def _advance(search: _Search, layer: _Layer, t0: float, t1: float, depth: int) -> tuple[list, _Failure]:
    """Layers from τ = t0 to t1: one expansion, or — where it finds no valid child — two half steps,
    recursively ``depth`` times (near the boundary of the valid set the joints move much per unit of
    path). Returns the ``(τ, layer)`` reached (ending at t1 on success) and the last failure."""
    P, R = search.path.poses(np.array([t1, 0.5 * (t0 + t1)]))
    nxt, fail = search.expand(layer, t0, t1, (P[0], R[0]), (P[1], R[1]))
    if nxt is not None:
        return [(t1, nxt)], fail
    if depth == 0:
        return [], fail
    th = 0.5 * (t0 + t1)
    first, fail = _advance(search, layer, t0, th, depth - 1)
    if not first or first[-1][0] < th:
        return first, fail
    second, fail = _advance(search, first[-1][1], th, t1, depth - 1)
    return first + second, fail


def _beam_search(search: _Search, taus: np.ndarray, q_start: np.ndarray | None, progress: bool):
    """Steps 2–3: ``(chain (K, n), τ of its stations (K,), failure)``: the station configurations up to
    the last station reached (including the half steps :func:`_advance` inserted); chain None if
    not even the start has a valid configuration."""
    P0, R0 = search.path.poses(taus[:1])
    layer, fail = search.first_layer(q_start, P0[0], R0[0])
    if layer is None:
        return None, taus[:1], fail
    layers, reached = [layer], [float(taus[0])]
    bar = task = None
    if progress:
        from rich.progress import Progress

        bar = Progress(transient=True)
        bar.start()
        task = bar.add_task("planning the path (stations)", total=len(taus) - 1)
    try:
        for k in range(len(taus) - 1):
            steps, fail = _advance(search, layers[-1], float(taus[k]), float(taus[k + 1]), SUBDIVISIONS)
            reached += [t for t, _ in steps]
            layers += [lay for _, lay in steps]
            if not steps or steps[-1][0] < taus[k + 1]:
                break
            if bar is not None and task is not None:
                bar.update(task, completed=k + 1)
    finally:
        if bar is not None:
            bar.stop()
    last = layers[-1]
    i = int(np.argmin(last.cost))
    chain = []
    for lay in reversed(layers):
        chain.append(lay.Q[i])
        i = int(lay.parent[i])
    return np.array(chain[::-1]), np.array(reached), fail


def _finish_path(arm: Arm, search: _Search, taus: np.ndarray, reached: np.ndarray, chain: np.ndarray,
                 fail: _Failure, info: dict, started: float, rate: float, vs: float, as_: float) -> Trajectory:
    """Steps 4–6 on the chain of the stations reached; the reason if the search stopped short."""
    reason, message = "", ""
    if reached[-1] < taus[-1]:
        k = int(np.searchsorted(taus, reached[-1], side="right"))  # the nominal station not reached
        reason = fail.reason
        message = (f"no valid continuation toward station {k} of {len(taus) - 1} (τ = {taus[k]:.4g}, reached "
                   f"τ = {reached[-1]:.4g}): {_counts(fail)}; {search.global_check(float(taus[k]))}")
    poses = search.path.poses(reached)
    smoothed = search.smooth(chain, poses)
    info["search_time"] = time.perf_counter() - started
    tau_f, Q_f, k_fail, why = search.fine(reached, smoothed)
    if k_fail >= 0:  # the smoothing made an interval invalid: the raw chain, which the search checked
        info["smoothing"] = "reverted"
        tau_f, Q_f, k_fail, why = search.fine(reached, chain)
    if k_fail >= 0:
        reason = why
        message = (f"the fine samples between stations {k_fail} and {k_fail + 1} (τ = {reached[k_fail]:.4g}…"
                   f"{reached[k_fail + 1]:.4g}) are not valid ({why})")
        keep = tau_f <= reached[k_fail] + 1e-12
        tau_f, Q_f = tau_f[keep], Q_f[keep]
    tau_f, Q_f = search.densify(tau_f, Q_f)
    fraction = float(tau_f[-1] / search.path.duration)
    return _result(arm, search, tau_f, Q_f, min(1.0, fraction) if not reason else fraction, reason, message, info,
                   started, rate, vs, as_)


def _counts(fail: _Failure) -> str:
    return ", ".join(f"{v} {k}" for k, v in fail.counts.items() if v) or "no candidates"


def _result(arm: Arm, search: _Search, tau: np.ndarray, Q: np.ndarray, fraction: float, reason: str, message: str,
            info: dict, started: float, rate: float, vs: float, as_: float, poses=None,
            status: PlanStatus | None = None) -> Trajectory:
    """Step 6 and the :class:`Trajectory` (``status``: by default from ``reason``)."""
    dt = 1.0 / rate
    timed, tau, Q = _verified_timing(arm, search, tau, Q, dt, vs, as_, poses is None)
    if timed is None:
        timed = Timed.at_rest(Q[0], tau[0])
        fraction, reason = 0.0, reason or "timing"
        message = message or "TOPP-RA found no timing of the planned path"
    P, R = search.path.poses(timed.s) if poses is None else (np.repeat(poses[0], len(timed.t), axis=0),
                                                             np.repeat(poses[1], len(timed.t), axis=0))
    if timed is not None and poses is None and len(timed.t) > 1:
        problem = _sample_problem(search, timed, (P, R))
        if problem is not None:  # never seen in the tests; reported, not hidden
            k, why = problem
            keep = tau < timed.s[k] - 1e-9
            keep[0] = True  # a plan that fails at its very first sample keeps the start, at rest
            info["verification"] = f"{why} at t = {timed.t[k]:.4f} s: the path is cut before it"
            return _result(arm, search, tau[keep], Q[keep], float(tau[keep][-1] / search.path.duration), why,
                           info["verification"], info, started, rate, vs, as_, status=status)
    ep, er = search.pose_errors(timed.q, timed.s, (P, R))
    ratio = search.checker.ratio(timed.q)
    info.update({"duration": timed.duration, "fine_samples": len(tau), "timing_factor": timed.factor,
                 "speed_ratio": timed.ratios[0], "acceleration_ratio": timed.ratios[1],
                 "max_position_error": float(ep.max()), "max_orientation_error": float(er.max()),
                 "min_ratio": float(ratio.min()), "planning_time": time.perf_counter() - started, "dt": dt,
                 "timing_method": timed.method})
    if status is None or reason == "timing":
        status = _STATUS[reason] if reason else PlanStatus.PLANNED
    traj = Trajectory(timed.t, timed.q, timed.qdot, timed.qddot, timed.s, P, R, fraction=fraction, status=status,
                      reason=reason, message=message, joint_names=arm.joint_names, frame=search.checker.frame,
                      obstacles=search.checker.obstacles, info=info)
    return traj.bind(arm)


def _verified_timing(arm: Arm, search: _Search, tau: np.ndarray, Q: np.ndarray, dt: float, vs: float, as_: float,
                     check_pose: bool, rounds: int = 3):
    """TOPP-RA, then the pose error at every control sample; where it exceeds the tolerances, IK samples
    are added at those path parameters and the path is timed again (``rounds`` times at most)."""
    o = search.opts
    timed = _time(arm, tau, Q, dt, vs, as_, search.speed_cap)
    for _ in range(rounds):
        if timed is None or len(timed.t) < 2 or not check_pose:
            break
        ep, er = search.pose_errors(timed.q, timed.s)
        bad = np.flatnonzero((ep > o.position_tolerance) | (er > o.orientation_tolerance))
        if not bad.size:
            break
        extra = np.unique(timed.s[bad])[:: max(1, bad.size // 64)]
        extra = extra[np.min(np.abs(extra[:, None] - tau[None, :]), axis=1) > 1e-9]
        if not extra.size:
            break
        P, R = search.path.poses(extra)
        seed = np.array([np.interp(extra, tau, Q[:, j]) for j in range(Q.shape[1])]).T
        res = search.ik.solve(seed, P, R, q_pref=seed, iterations=12, tol=IK_TOL)
        ok = res.converged & search.inside(res.q)
        if not ok.all():  # stations the iteration took out of the limits: again, inside them
            lost = np.flatnonzero(~ok)
            again = search.ik.solve_within(seed[lost], P[lost], R[lost], arm.lower, arm.upper,
                                           iterations=LIMITED_IK_ITERS, tol=IK_TOL)
            res.q[lost[again.converged]] = again.q[again.converged]
            ok[lost[again.converged]] = True
        tau = np.concatenate([tau, extra[ok]])
        Q = np.vstack([Q, res.q[ok]])
        order = np.argsort(tau, kind="stable")
        tau, Q = tau[order], Q[order]
        timed = _time(arm, tau, Q, dt, vs, as_, search.speed_cap)
    return timed, tau, Q


def _sample_problem(search: _Search, timed: Timed, poses) -> tuple[int, str] | None:
    """The first control sample that leaves the path's tolerances, the conditioning floor or is in
    collision (checked every ≤ resolution/4 of joint motion), as ``(index, reason)``; None if none."""
    o, chk = search.opts, search.checker
    ep, er = search.pose_errors(timed.q, timed.s, poses)
    bad = np.flatnonzero((ep > o.position_tolerance) | (er > o.orientation_tolerance))
    first: tuple[int, str] | None = (int(bad[0]), UNREACHABLE) if bad.size else None
    low = np.flatnonzero(~chk.conditioned(timed.q))
    if low.size and (first is None or low[0] < first[0]):
        first = (int(low[0]), SINGULAR)
    if chk.collision is not None:
        travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(timed.q, axis=0), axis=1))])
        marks = np.unique(np.searchsorted(travelled, np.arange(0.0, travelled[-1], o.resolution / 4)))
        marks = np.union1d(marks, [len(timed.q) - 1])
        for k in marks:
            if first is not None and k >= first[0]:
                break
            if chk.collision.in_collision(timed.q[k], 0.0):
                first = (int(k), COLLIDES)
                break
    return first


def _time(arm: Arm, tau: np.ndarray, Q: np.ndarray, dt: float, vs: float, as_: float,
          cap: Callable[[np.ndarray], np.ndarray] | None = None) -> Timed | None:
    if len(tau) < 2 or np.abs(Q[-1] - Q[0]).max() < 1e-12 and np.abs(np.diff(Q, axis=0)).max() < 1e-12:
        return Timed.at_rest(Q[0], tau[0])
    try:
        return time_path(tau, Q, arm.velocity_limit * vs, arm.acceleration_limit * as_, dt, arm.lower, arm.upper,
                         velocity_cap=cap)
    except TimingError:  # only a path outside the joint limits has no timing at all
        return None
