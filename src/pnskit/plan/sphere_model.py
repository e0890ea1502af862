"""Validity at compiled speed for an arm made of spheres, and its OMPL hooks.

When every collision body of the arm is a sphere (a spherized URDF: MotionBenchMaker's and VAMP's
models) and every obstacle is a box, a cylinder or a sphere, the checks of a
:class:`~pnskit.plan.validity.ValidityChecker` — joint limits, every pair of its
:class:`~pnskit.collision.CollisionModel` (the same pairs: self-collision minus the SRDF's
disabled pairs, and every moving body against every obstacle) at its clearance, σ_min/σ_max ≥
floor · r_min — run in one compiled call (:mod:`pnskit.kernel.sphere_collision`), per state and
per straight motion. :func:`compiled_validity` gives that or ``None`` (meshes, the map criterion:
then the coal path is used). coal (through Pinocchio) remains the reference: the planners verify
their final path with the :class:`ValidityChecker` itself.

:meth:`CompiledValidity.attach` plugs both into OMPL: a state validity callback and a
:class:`ompl.base.MotionValidator` whose ``checkMotion`` checks a whole edge in one call, at the
motion resolution [rad] (Euclidean in q), the intermediate states at the floor
``RATIO_MARGIN · r_min`` and the start and goal at r_min itself (as :func:`~pnskit.plan.plan_motion`
does on the coal path).

:meth:`CompiledValidity.search` is the balanced RRT-Connect of :mod:`pnskit.kernel.rrt_connect` on the
same checks, the whole search in compiled code (:func:`~pnskit.plan.plan_motion`'s RRTConnect here).
"""

from __future__ import annotations

import math
import time
import weakref
from collections.abc import Sequence

import numpy as np

from ..collision import CollisionModel
from ..kernel import rrt_connect as rrt
from ..kernel import sphere_collision as sc
from .validity import COLLISION, LIMIT, RATIO_MARGIN, SINGULARITY, ValidityChecker

__all__ = ["SphereModel", "CompiledValidity", "compiled_validity", "sphere_model", "self_pair_bounds", "EDGE_PLANNERS",
           "NEAR", "PROOF_STEP", "PROOF_JOINTS", "PROOF_GUARD", "grouping", "out_of_reach", "BALANCED_RANGE",
           "SEARCH_CHUNK", "SPLIT_VOLUME"]

#: [m] :meth:`CompiledValidity.reasons` asks coal about every pair whose compiled distance is below
#: clearance + NEAR (``math.inf``: every pair, as :meth:`ValidityChecker.reasons`). The compiled distance
#: of a pair is the exact distance of the two shapes (closed forms; the sphere centres Pinocchio's to
#: 1e-12 m) and coal's to < 1e-7 m (tests/test_sphere_collision.py; coal's GJK tolerance is 1e-6 m), so a
#: pair it places 10 µm beyond the clearance is free by the geometry and by coal's query, with 100 × the
#: measured disagreement to spare: its verdict rests on that bound; coal decides every pair nearer. Every
#: pair of every verified sample is thus decided by coal or by the compiled distance with that margin (or
#: by a proven bound over the joint box: self_pair_bounds, out_of_reach). (It was 2 cm, then 1 mm: on MBM
#: problems 50–200 samples of a path had a pair within 1 mm, each a forward kinematics and coal queries
#: in Python, a third of the verification's time.)
NEAR = 1e-5

#: [rad] Grid step of :func:`self_pair_bounds`.
PROOF_STEP = 0.05
#: Joints a self pair may span (revolute, between its two spheres' joints) for :func:`self_pair_bounds`.
PROOF_JOINTS = 2
#: [m] A pair is left to its compiled distance when its proven bound exceeds the clearance by this.
PROOF_GUARD = 1e-6
#: Per arm: the proven bounds of :func:`self_pair_bounds` by (spheres, pairs, joint box).
_BOUNDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

#: [rad] The balanced RRT-Connect's longest step (:meth:`CompiledValidity.search`; OMPL's RRTConnect had 0.7
#: here too). On MBM Fetch's quick set (21, the search alone, seeds 0 and 1): 21/21 solved, median 51 / 48 ms,
#: against 20/21, 65 / 96 ms at 1.5 rad (bookshelf_small #2 not found in 10 s; 4.0 / 6.2 s at 0.7). On the Panda's
#: (bench_mbm --quick, plan_motion end to end): median 36 ms, p95 99 ms at 0.7; paths 7 % longer than at 1.5
#: (5.24 against 4.91 rad in the median; OMPL's: 4.87).
BALANCED_RANGE = 0.7
#: Iterations of :func:`~pnskit.kernel.rrt_connect.grow` between two looks at the clock.
SEARCH_CHUNK = 256

#: A joint's spheres get one broad-phase bound per body where one bound for them all would have more than this
#: times their bounds' volume (:func:`_bounds`).
SPLIT_VOLUME = 2.0

#: OMPL planners that check edges with ``checkMotion(s1, s2)`` only (the compiled motion validator's case).
EDGE_PLANNERS = ("RRTConnect", "RRT", "RRTstar", "PRM", "PRMstar")


class SphereModel:
    """A :class:`~pnskit.collision.CollisionModel` whose arm bodies are all spheres, as flat arrays
    (the layouts of :mod:`pnskit.kernel.sphere_collision`); build with :func:`sphere_model`.

    Attributes:
        spheres: (G, 5) ``[joint, centre in the joint frame (3) [m], radius [m]]``: the arm's S
            spheres (the collision model's bodies, in its order), then the bounding spheres of the broad phase:
            one per joint, or one per body (the URDF link a sphere belongs to) where the joint's bodies lie far
            apart (:func:`_bounds`: Fetch's head, torso and bellows on its torso joint; one bound around them
            all would be too wide to clear anything).
        n_spheres: S.
        bound_of: (S,) int64: the row of ``spheres`` bounding each arm sphere (its body's bound).
        obstacles: (O, 16) the obstacle rows.
        pairs: (P, 2) the collision model's pairs in its order (``(i, G + k)``: sphere i, obstacle k).
        grouped, groups: the same pairs grouped by link pair (obstacle groups first) and the groups
            ``[start, end, bound_i, bound_j]`` of the broad phase.
        order: (P,) int64: row k of ``grouped`` is pair ``order[k]`` of :attr:`pairs`.
        chain: the flat chain up to the last joint carrying a sphere.
    """

    def __init__(self, collision: CollisionModel, spheres: np.ndarray, n_spheres: int, obstacles: np.ndarray,
                 pairs: np.ndarray, grouped: np.ndarray, groups: np.ndarray, chain: np.ndarray,
                 order: np.ndarray, bound_of: np.ndarray) -> None:
        self.collision = collision
        self.bound_of = bound_of
        self.spheres = spheres
        self.n_spheres = n_spheres
        self.obstacles = obstacles
        self.pairs = pairs
        self.grouped = grouped
        self.groups = groups
        self.chain = chain
        self.order = order
        self._F = np.empty((chain.shape[0], 12))
        self._C = np.empty((len(spheres), 3))

    def centres(self, q: np.ndarray) -> np.ndarray:
        """World centres (S, 3) [m] of the arm's spheres at ``q``."""
        C = np.empty((len(self.spheres), 3))
        sc.sphere_centres_into(np.ascontiguousarray(q, dtype=float), self.chain, self.spheres, self._F, C)
        return C[:self.n_spheres]

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Signed distance [m] of every pair at ``q`` (the collision model's :attr:`pairs` order), (P,)."""
        out = np.empty(len(self.pairs))
        sc.sphere_centres_into(np.ascontiguousarray(q, dtype=float), self.chain, self.spheres, self._F, self._C)
        sc.pair_distances_into(self._C, self.spheres, self.obstacles, self.pairs, out)
        return out

    def min_distances(self, Q: np.ndarray) -> np.ndarray:
        """Smallest signed pair distance [m] per row of ``Q`` (N, n)."""
        Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=float)
        out = np.empty(len(Q))
        sc.min_distances(Q, self.chain, self.spheres, self.obstacles, self.pairs, out)
        return out


def sphere_model(collision: CollisionModel) -> SphereModel | None:
    """The :class:`SphereModel` of ``collision``, or ``None`` when an arm body is not a sphere or
    an obstacle is a mesh (those stay with coal)."""
    part = _arm_part(collision)
    if part is None:
        return None
    spheres, S, chain, self_pairs, moving, order_s, groups_s, bound_of = part
    G = len(spheres)
    obstacles = np.zeros((len(collision.obstacles), 16))
    for k, ob in enumerate(collision.obstacles):
        row = obstacles[k]
        row[1:4] = ob.placement.translation
        row[4:13] = np.asarray(ob.placement.rotation).ravel()
        if ob.kind == "box":
            row[0], row[13:16] = sc.BOX, 0.5 * np.asarray(ob.size)
        elif ob.kind == "cylinder":
            row[0], row[13], row[14] = sc.CYLINDER, ob.size[0], 0.5 * ob.size[1]
        elif ob.kind == "sphere":
            row[0], row[13] = sc.SPHERE, ob.size[0]
        else:
            return None
    # the collision model's geometry indices: the arm bodies (= the S spheres), then the obstacles; its pairs
    # are its self pairs, then per obstacle k every moving body (CollisionModel)
    K, n_self = len(collision.obstacles), len(self_pairs)
    if len(collision._pair_index) == n_self + K * len(moving):
        obstacle_pairs = np.column_stack([np.tile(moving, K), np.repeat(G + np.arange(K, dtype=np.int64), len(moving))])
    else:  # not the layout above: read them
        obstacle_pairs = np.array(collision._pair_index[n_self:], dtype=np.int64).reshape(-1, 2)
        obstacle_pairs[obstacle_pairs[:, 1] >= S, 1] += G - S
    pairs = np.ascontiguousarray(np.vstack([self_pairs, obstacle_pairs]), dtype=np.int64)
    # grouping() puts the obstacle groups first: the obstacle pairs' grouping, then the self pairs' (per arm)
    order_o, groups_o = grouping(spheres, obstacle_pairs, bound_of)
    order = np.concatenate([order_o + n_self, order_s])
    groups = np.ascontiguousarray(np.vstack([groups_o, groups_s + np.array([len(obstacle_pairs)] * 2 + [0, 0])]),
                                  dtype=np.int64)
    grouped = np.ascontiguousarray(pairs[order])
    return SphereModel(collision, spheres, S, obstacles, pairs, grouped, groups, chain, order, bound_of)


#: Per arm: the arm's part of a :class:`SphereModel` (:func:`_arm_part`) by its collision model's arm bodies.
_ARM_PARTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _arm_part(collision: CollisionModel):
    """``(spheres (G, 5), S, chain, self pairs (n, 2), moving bodies, order, groups, bound_of)`` of ``collision``'s
    arm — its spheres and their bounds (:func:`_bounds`), the flat chain, the self pairs with their grouping
    (:func:`grouping`) and the bodies not fixed to the world — or ``None`` when a body is not a sphere. It
    depends on the arm's bodies only: cached per arm for the collision models built on the arm's cached bodies
    (``_arm_token``)."""
    token = collision._arm_token
    per_arm = _ARM_PARTS.setdefault(collision.arm, {}) if token is not None else {}
    hit = per_arm.get(id(token))
    if hit is not None and hit[0] is token:  # the entry holds its token: an id is not reused while it lives
        return hit[1]
    part = _arm_part_of(collision)
    if token is not None:
        per_arm[id(token)] = (token, part)
    return part


def _arm_part_of(collision: CollisionModel):
    import coal

    arm = collision.arm
    rows, body = [], []
    for g in list(collision.geometry_objects)[:collision.n_arm]:
        if not isinstance(g.geometry, coal.Sphere):
            return None
        # pinocchio: oMg = oMi[parentJoint] · placement; a sphere's centre is the placement's origin
        rows.append([float(g.parentJoint), *np.asarray(g.placement.translation, dtype=float), g.geometry.radius])
        body.append((int(g.parentJoint), int(g.parentFrame)))  # the URDF link it belongs to
    arm_spheres = np.array(rows, dtype=float).reshape(-1, 5)
    S = len(arm_spheres)
    bounds, bound_of = _bounds(arm_spheres, body)
    spheres = np.vstack([arm_spheres, bounds])
    joint = arm_spheres[:, 0].astype(int)
    n_self = sum(1 for _, j in collision._pair_index if j < S)  # the self pairs come first (CollisionModel)
    self_pairs = np.array(collision._pair_index[:n_self], dtype=np.int64).reshape(-1, 2)
    order, groups = grouping(spheres, self_pairs, bound_of)
    moving = np.array([i for i in range(S) if collision._joint[i] != 0], dtype=np.int64)
    last = int(joint.max()) if S else 0
    frame = next(i for i, f in enumerate(arm.model.frames) if int(f.parentJoint) == max(last, 1))
    chain = arm.chain_kernel(frame).chain
    return spheres, S, chain, self_pairs, moving, order, groups, bound_of


def _enclosing(spheres: np.ndarray) -> tuple[np.ndarray, float]:
    """The sphere about the centroid of ``spheres`` (k, 5) enclosing them all: ``(centre (3,), radius)``."""
    c = spheres[:, 1:4].mean(axis=0)
    return c, float((np.linalg.norm(spheres[:, 1:4] - c, axis=1) + spheres[:, 4]).max()) * (1 + 1e-12) + 1e-12


def _bounds(arm_spheres: np.ndarray, body: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """``(bounds (B, 5), bound_of (S,))``: the broad phase's bounding spheres (:class:`SphereModel`) — one per
    joint, or one per body (URDF link) of a joint whose bound's volume exceeds :data:`SPLIT_VOLUME` × the sum of
    its bodies' bounds' volumes (a joint carrying bodies far apart: Fetch's torso joint, head, torso and bellows,
    5.4 ×; its wrist roll, gripper and fingers, 12 ×; the Panda's hand and fingers overlap its link 7: 0.86 ×)."""
    S = len(arm_spheres)
    joint = arm_spheres[:, 0].astype(int)
    key = np.array([b[1] for b in body], dtype=np.int64)  # the body (frame) of each sphere
    bound_of = np.empty(S, dtype=np.int64)
    rows: list[list[float]] = []
    for j in sorted(set(joint.tolist())):
        on_j = np.flatnonzero(joint == j)
        parts = [on_j[key[on_j] == f] for f in sorted(set(key[on_j].tolist()))]
        whole = _enclosing(arm_spheres[on_j])
        each = [_enclosing(arm_spheres[i]) for i in parts]
        if len(parts) > 1 and whole[1] ** 3 > SPLIT_VOLUME * sum(r ** 3 for _, r in each):
            for i, (c, r) in zip(parts, each, strict=True):
                bound_of[i] = S + len(rows)
                rows.append([float(j), *c, r])
        else:
            bound_of[on_j] = S + len(rows)
            rows.append([float(j), *whole[0], whole[1]])
    return np.array(rows, dtype=float).reshape(-1, 5), bound_of


def grouping(spheres: np.ndarray, pairs: np.ndarray, bound_of: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(order, groups)`` of the broad phase (:func:`~pnskit.kernel.sphere_collision._collides`): the pairs
    (P, 2) grouped by (body bound, body bound or obstacle), the obstacle groups first, in a group by (i, j) —
    ``pairs[order]`` in that order, ``groups`` (g, 4) ``[start, end, bound_i, bound_j]`` — for the spheres
    (G, 5) of a :class:`SphereModel` (the arm's, then one bound per body) and its ``bound_of`` (S,) (each arm
    sphere's bound row)."""
    G = len(spheres)
    obstacle = pairs[:, 1] >= G
    if len(pairs):
        k1 = bound_of[pairs[:, 0]]
        k2 = np.where(obstacle, pairs[:, 1], bound_of[np.where(obstacle, 0, pairs[:, 1])])
        order = np.lexsort((pairs[:, 1], pairs[:, 0], k2, k1, ~obstacle)).astype(np.int64)
        s1, s2 = k1[order], k2[order]
        starts = np.flatnonzero(np.r_[True, (s1[1:] != s1[:-1]) | (s2[1:] != s2[:-1])])
        ends = np.r_[starts[1:], len(pairs)]
        groups = np.ascontiguousarray(np.column_stack([starts, ends, s1[starts], s2[starts]]), dtype=np.int64)
    else:
        order, groups = np.zeros(0, dtype=np.int64), np.zeros((0, 4), dtype=np.int64)
    return order, groups


def self_pair_bounds(model: SphereModel, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(P,) a lower bound [m] on each pair's distance over the whole joint box ``[lower, upper]``
    (``-inf`` where none is proven), computed once per arm and box.

    For a self pair of spheres on joints a < b whose relative placement depends on ≤
    :data:`PROOF_JOINTS` revolute joints a+1 … b only (a rigid motion of frame a changes no distance):
    the box of those joints is cut into cells of width h_l ≤ :data:`PROOF_STEP`, the distance d is
    evaluated at every cell centre g (the compiled distances), and for every q of a cell

        d(q) ≥ d(g) − Σ_l (h_l / 2) R_l,   R_l = |c_local| + Σ_{l' = l+1 … b} |t_l'|,

    since d is 1-Lipschitz in the moving centre c (on joint b), |∂c/∂q_l| = |ω_l × (c − o_l)| ≤
    |c − o_l|, and |c − o_l| ≤ R_l (t_l': the joint placements' translations, c_local: c in frame b).
    Such a pair — e.g. the Panda's link5 and link7 spheres at a constant 15 mm — is never closer than
    the bound, so the verification need not ask coal about it (:meth:`CompiledValidity.reasons`), and
    the state and motion checks, which test the limits first, need not evaluate it. Cached per arm by
    the self pairs and the box (not the obstacles)."""
    arm = model.collision.arm
    S = model.n_spheres
    G = len(model.spheres)
    mine = model.pairs[:, 1] < G  # the self pairs: their bounds do not depend on the obstacles
    key = (model.spheres[:S].tobytes(), model.pairs[mine].tobytes(), np.asarray(lower).tobytes(),
           np.asarray(upper).tobytes())
    per_arm = _BOUNDS.setdefault(arm, {})
    out = np.full(len(model.pairs), -np.inf)
    if key in per_arm:
        out[mine] = per_arm[key]
        return out
    joint = model.spheres[:, 0].astype(int)
    spans: dict[tuple[int, int], list[int]] = {}
    for k, (i, j) in enumerate(model.pairs):
        if j >= G:
            continue
        a, b = sorted((int(joint[i]), int(joint[j])))
        if 0 < b - a <= PROOF_JOINTS and all(arm.joint_types[m - 1] == "revolute" for m in range(a + 1, b + 1)):
            spans.setdefault((a, b), []).append(k)
    placements = arm.model.jointPlacements
    for (a, b), ks in spans.items():
        cols = list(range(a, b))  # the q indices of pinocchio joints a+1 … b
        axes, half = [], []
        for c in cols:
            cells = max(1, math.ceil((upper[c] - lower[c]) / PROOF_STEP))
            h = (upper[c] - lower[c]) / cells
            axes.append(lower[c] + (np.arange(cells) + 0.5) * h)
            half.append(0.5 * h)
        mesh = np.meshgrid(*axes, indexing="ij")
        Q = np.zeros((mesh[0].size, arm.nq))
        for c, g in zip(cols, mesh, strict=True):
            Q[:, c] = g.ravel()
        mins = np.empty(len(ks))
        sc.pair_minima(Q, model.chain, model.spheres, model.obstacles, np.ascontiguousarray(model.pairs[ks]), mins)
        for row, k in enumerate(ks):
            i, j = model.pairs[k]
            moving = int(j) if joint[j] == b else int(i)
            local = float(np.linalg.norm(model.spheres[moving, 1:4]))
            loss = sum(hh * (local + sum(float(np.linalg.norm(placements[m].translation)) for m in range(l + 1, b + 1)))
                       for l, hh in zip(range(a + 1, b + 1), half, strict=True))
            out[k] = mins[row] - loss
    per_arm[key] = out[mine].copy()
    return out


def out_of_reach(model: SphereModel, lower: np.ndarray, upper: np.ndarray, clearance: float) -> np.ndarray:
    """(P,) bool: the obstacle pairs (sphere i, obstacle k) farther than ``clearance`` + :data:`PROOF_GUARD`
    apart for every q in the joint box ``[lower, upper]``, proven by the reach of i's link.

    The bounding sphere (centre c, radius r_b) of a link on pinocchio joint k (a serial chain 1 … k) keeps
    |c − o₁| ≤ R = |c_k| + Σ_{m = 2 … k} (|t_m| + |q_m| if m is prismatic) (+ |q₁| if joint 1 is), o₁ = t₁
    the first joint's origin in the world (fixed), c_k the centre in frame k, t_m joint m's placement
    translation; the signed distance to a convex obstacle is 1-Lipschitz, so every sphere of the link is
    at ≥ sdf_k(o₁) − R − r_b from obstacle k. Where that exceeds the clearance, no state inside the box
    (the state and motion checks test the limits first) has the pair in collision."""
    S, G = model.n_spheres, len(model.spheres)
    out = np.zeros(len(model.pairs), dtype=bool)
    if not len(model.obstacles) or not len(model.pairs):
        return out
    chain = model.chain
    qabs = np.maximum(np.abs(np.asarray(lower, dtype=float)), np.abs(np.asarray(upper, dtype=float)))
    o = chain[0, 0:3]
    far = np.zeros((G, len(model.obstacles)), dtype=bool)  # by the body's bound row
    for b in range(S, G):
        k = int(model.spheres[b, 0])
        if k < 1:
            continue  # fixed to the world: its pairs are not checked against obstacles
        R = float(np.linalg.norm(model.spheres[b, 1:4]))
        for m in range(k, 0, -1):
            row = chain[m - 1]
            prismatic = row[33] != 0.0
            R += (float(np.linalg.norm(row[0:3])) if m > 1 else 0.0) + (float(qabs[int(row[34])]) if prismatic else 0.0)
        for ob in range(len(model.obstacles)):
            far[b, ob] = (sc.sphere_obstacle_distance(float(o[0]), float(o[1]), float(o[2]), R + model.spheres[b, 4],
                                                      model.obstacles, ob) > clearance + PROOF_GUARD)
    obstacle = model.pairs[:, 1] >= G
    i, k = model.pairs[obstacle, 0], model.pairs[obstacle, 1] - G
    out[obstacle] = far[model.bound_of[i], k]
    return out


class CompiledValidity:
    """A :class:`ValidityChecker`'s criteria on its :class:`SphereModel` (module doc).

    Build with :func:`compiled_validity`. ``floor`` multiplies r_min as in
    :meth:`ValidityChecker.is_valid`."""

    def __init__(self, checker: ValidityChecker, model: SphereModel) -> None:
        self.checker = checker
        self.model = model
        self.lower = np.ascontiguousarray(checker.lower, dtype=float)
        self.upper = np.ascontiguousarray(checker.upper, dtype=float)
        self.jchain = checker.kernel.chain
        self.clearance = float(checker.clearance)
        self._body_list: list | None = None  # _bodies()
        self.r_min = float(checker.ratio_min) if checker.singular == "ratio" else 0.0
        # pairs farther than the clearance all over the box (self_pair_bounds): the verification asks coal
        # about none of them, and the state and motion checks (inside the box: the limits come first)
        # leave them out of their groups — the same verdicts, e.g. 250 of the Panda's 324 link5–link7 pairs
        self._proven = self_pair_bounds(model, self.lower, self.upper) > self.clearance + PROOF_GUARD
        # and the link–obstacle pairs whose link cannot reach the obstacle from anywhere in the box
        kept = np.flatnonzero(~(self._proven | out_of_reach(model, self.lower, self.upper, self.clearance)))
        order, self.groups = grouping(model.spheres, model.pairs[kept], model.bound_of)
        self.grouped = np.ascontiguousarray(model.pairs[kept[order]])
        # the rates of the edge check's proofs (sc.motion_valid_bounded): per sphere and joint, per joint of J
        self.rates = np.empty((len(model.spheres), len(model.chain) - 1))
        sc.sphere_rates_into(model.chain, model.spheres, self.lower, self.upper, self.rates)
        self.jrates = np.empty(len(self.lower))
        sc.jacobian_rates_into(self.jchain, self.lower, self.upper, self.jrates)
        self._kept_order = np.ascontiguousarray(kept[order], dtype=np.int64)  # grouped row → the model's pair

    def _args(self, floor: float):
        m = self.model
        return (self.lower, self.upper, m.chain, self.jchain, m.spheres, m.obstacles, self.grouped, self.groups,
                self.clearance, floor * self.r_min)

    def is_valid(self, q: np.ndarray, floor: float = RATIO_MARGIN) -> bool:
        """:meth:`ValidityChecker.is_valid` on the sphere model (``q``: float64 (n,))."""
        return bool(sc.state_valid(q, *self._args(floor)))

    def valid(self, Q: np.ndarray, floor: float = 1.0) -> np.ndarray:
        """(N,) bool per row of ``Q``."""
        Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=float)
        out = np.empty(len(Q), dtype=np.bool_)
        sc.states_valid(Q, *self._args(floor), out)  # type: ignore[call-arg]
        return out

    def reasons(self, Q: np.ndarray, floor: float = 1.0) -> list[str | None]:
        """:meth:`ValidityChecker.reasons` with coal as the judge of every pair within :data:`NEAR`
        of the clearance: one compiled pass (:func:`~pnskit.kernel.sphere_collision.screen_states`:
        the limits, σ_min/σ_max ≥ floor · r_min, and the pairs whose compiled distance — equal to
        coal's to 1e-7 m, tests — is below clearance + NEAR, found through the broad phase) selects
        them, coal's collision query (Pinocchio's placements) decides each; a pair farther than that
        is cleared by its compiled distance."""
        Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=float)
        code, near = self._screen(Q, floor)
        hits = self._coal_hits(Q, np.flatnonzero((code == 0) & near.any(axis=1)), near)
        out: list[str | None] = [None] * len(Q)
        for j in np.flatnonzero(code):
            out[j] = LIMIT if code[j] == 1 else SINGULARITY
        for i in hits:
            out[i] = COLLISION
        return out

    def collision_free(self, Q: np.ndarray) -> np.ndarray:
        """(N,) bool: no pair closer than the clearance at each row of ``Q`` (the collision part of
        :meth:`reasons`: coal decides every pair within :data:`NEAR`; a row outside the joint box, where
        the proven bounds do not hold, by coal over every pair), σ not checked."""
        Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=float)
        code, near = self._screen(Q, 0.0)
        out = code == 0
        out[self._coal_hits(Q, np.flatnonzero(out & near.any(axis=1)), near)] = False
        cm = self.model.collision
        for i in np.flatnonzero(code):  # outside the box (a NaN row stays not free)
            out[i] = bool(np.isfinite(Q[i]).all()) and not cm.in_collision(Q[i], self.clearance)
        return out

    def _screen(self, Q: np.ndarray, floor: float) -> tuple[np.ndarray, np.ndarray]:
        # the pairs the state checks keep: a proven bound (self_pair_bounds, out_of_reach: the compiled distance
        # > clearance + PROOF_GUARD everywhere in the box, 10 × the compiled distance's disagreement with coal)
        # clears the others inside the box, where a row that is not of code 1 lies
        m = self.model
        code = np.empty(len(Q), dtype=np.int8)
        near = np.zeros((len(Q), len(m.pairs)), dtype=np.bool_)
        sc.screen_states(Q, self.lower, self.upper, m.chain, self.jchain, m.spheres, m.obstacles, self.grouped,
                         self._kept_order, self.groups, self.clearance + NEAR, floor * self.r_min, self._proven, code,
                         near)
        return code, near

    def _coal_hits(self, Q: np.ndarray, rows: np.ndarray, near: np.ndarray) -> list[int]:
        """The rows (of ``rows``) where coal finds one of the row's ``near`` pairs closer than the clearance.

        Pinocchio's forward kinematics places each body (oMg = oMi[parent joint] · placement, as
        ``pin.updateGeometryPlacements``), ``coal.collide`` decides each pair with the request Pinocchio's
        ``computeCollision`` uses (no contacts, security margin = the clearance): the same verdicts without
        the collision model's ``GeometryData``, which is not built for it (~5 ms on an MBM scene)."""
        import coal
        import pinocchio as pin

        hits: list[int] = []
        if not len(rows):
            return hits
        cm = self.model.collision
        model, data = cm.model, cm.data
        bodies, pairs = self._bodies(), cm._pair_index
        request = coal.CollisionRequest(coal.CollisionRequestFlag.NO_REQUEST, 1)
        request.security_margin = self.clearance
        fk, collide, Result = pin.forwardKinematics, coal.collide, coal.CollisionResult
        # the near pairs of all the rows in one pass (row-major: by row, then pair, as flatnonzero per row)
        r, k = np.nonzero(near[rows])
        cuts = np.searchsorted(r, np.arange(len(rows) + 1)).tolist()
        ks = k.tolist()
        for a, i in enumerate(rows.tolist()):
            fk(model, data, Q[i])
            oMi = data.oMi
            for kk in ks[cuts[a]:cuts[a + 1]]:
                g1, g2 = pairs[kk]
                j1, M1, s1 = bodies[g1]
                j2, M2, s2 = bodies[g2]
                if collide(s1, oMi[j1] * M1, s2, oMi[j2] * M2, request, Result()):
                    hits.append(i)
                    break
        return hits

    def _bodies(self) -> list:
        """``(parent joint, placement, coal geometry)`` of every body of the collision model, read once."""
        if self._body_list is None:
            self._body_list = [(int(g.parentJoint), g.placement, g.geometry)
                               for g in self.model.collision.geometry_objects]
        return self._body_list

    def motion_valid(self, q0: np.ndarray, q1: np.ndarray, resolution: float, floor: float = RATIO_MARGIN,
                     end_floor: float | None = None) -> bool:
        """The straight segment q0 → q1 at ``resolution`` [rad]
        (:func:`~pnskit.kernel.sphere_collision.motion_valid`'s verdict, by
        :func:`~pnskit.kernel.sphere_collision.motion_valid_bounded`)."""
        lo, up, ch, jc, sp, ob, pa, gr, cl, fl = self._args(floor)
        ef = fl if end_floor is None else end_floor * self.r_min
        return bool(sc.motion_valid_bounded(q0, q1, float(resolution), lo, up, ch, jc, sp, ob, pa, gr, cl, fl, ef,
                                            self.rates, self.jrates))

    def search(self, starts: Sequence[np.ndarray], goals: Sequence[np.ndarray], resolution: float, seed: int,
               time_limit: float, step_range: float = BALANCED_RANGE) -> np.ndarray | None:
        """The balanced RRT-Connect (:mod:`pnskit.kernel.rrt_connect`) from the ``starts`` to the ``goals``
        (valid states, checked by the caller), every motion at ``resolution`` and the floor
        ``RATIO_MARGIN · r_min``: the path's states (K, n) from a start to a goal, or ``None`` after
        ``time_limit`` [s]. Seeded by ``seed`` (equal inputs, equal path)."""
        n = len(self.lower)
        lo, up, ch, jc, sp, ob, pa, gr, cl, fl = self._args(RATIO_MARGIN)
        cap = 4096
        nodes = np.zeros((2, cap, n))
        parents = np.full((2, cap), -1, dtype=np.int64)
        sizes = np.array([len(starts), len(goals)], dtype=np.int64)
        nodes[0, :len(starts)] = starts
        nodes[1, :len(goals)] = goals
        link = np.zeros(2, dtype=np.int64)
        rrt.seed(int(seed))
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < time_limit:
            out = rrt.grow(nodes, parents, sizes, link, SEARCH_CHUNK, float(step_range), float(resolution), lo, up,
                           ch, jc, sp, ob, pa, gr, cl, fl)
            if out == rrt.CONNECTED:
                ways = []
                for t in (0, 1):
                    k, way = int(link[t]), []
                    while k >= 0:
                        way.append(nodes[t, k].copy())
                        k = int(parents[t, k])
                    ways.append(way)
                return np.array(ways[0][::-1] + ways[1])
            if out == rrt.FULL:  # twice the room, the trees as they are
                cap *= 2
                nodes = np.concatenate([nodes, np.zeros_like(nodes)], axis=1)
                parents = np.concatenate([parents, np.full_like(parents, -1)], axis=1)
        return None

    def attach(self, space_information, ends: Sequence[np.ndarray], resolution: float,
               motion: bool = True) -> None:
        """Set OMPL's state validity checker and (``motion``) motion validator of ``space_information``
        (module doc). Only for planners that ask ``checkMotion(s1, s2)`` (:data:`EDGE_PLANNERS`), not
        the variant with a last valid state.

        The callbacks hold arrays only (no OMPL object: no reference cycle through nanobind)."""
        n = len(self.lower)
        lo, up, ch, jc, sp, ob, pa, gr, cl, fl = self._args(RATIO_MARGIN)
        f_end = self.r_min
        ends_ = [list(map(float, e)) for e in ends]
        res = float(resolution)
        state_valid, motion_valid, asarray = sc.state_valid, sc.motion_valid_bounded, np.asarray
        rates, jrates = self.rates, self.jrates

        # the start and the goal are checked against r_min itself (list equality: cheaper than arrays)
        def valid(state) -> bool:
            x = state[0:n]
            return bool(state_valid(asarray(x, dtype=float), lo, up, ch, jc, sp, ob, pa, gr, cl,
                                    f_end if x in ends_ else fl))

        def check(s1, s2) -> bool:
            x = s2[0:n]
            return bool(motion_valid(asarray(s1[0:n], dtype=float), asarray(x, dtype=float), res, lo, up, ch, jc,
                                     sp, ob, pa, gr, cl, fl, f_end if x in ends_ else fl, rates, jrates))

        space_information.setStateValidityChecker(valid)
        if motion:
            space_information.setMotionValidator(_motion_validator(space_information, check))


def _motion_validator(si, check):
    """An :class:`ompl.base.MotionValidator` whose ``checkMotion(s1, s2)`` is ``check``."""
    from ompl import base as ob

    class _EdgeValidator(ob.MotionValidator):
        def __init__(self, si_) -> None:
            super().__init__(si_)

        def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
            return check(s1, s2)

    return _EdgeValidator(si)


def compiled_validity(checker: ValidityChecker) -> CompiledValidity | None:
    """The compiled checks of ``checker`` (module doc), or ``None`` when they do not apply: no
    collision model, a body that is not a sphere, a mesh obstacle, or the map criterion."""
    if checker.collision is None or checker.singular not in ("ratio", "none"):
        return None
    if not hasattr(checker, "_compiled"):
        model = sphere_model(checker.collision)
        checker._compiled = None if model is None else CompiledValidity(checker, model)  # type: ignore[attr-defined]
    compiled: CompiledValidity | None = checker._compiled  # type: ignore[attr-defined]
    return compiled
