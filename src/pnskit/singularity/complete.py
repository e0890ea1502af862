"""The complete singularity map of the RTR⁶ arm: Table 1 plus what it misses.

Derivation (``symbolic.py`` does it in sympy; the tests re-run it). With the
wrist singular, WT ∈ {0, ±π}, the LA and WP axes coincide and the three wrist
columns of J at C span only the angular directions w = LA axis and t_WT; the
missing angular direction is n = w × t_WT. Removing the wrist columns,

    rank J = 2 + rank M,   M = [[d_TR d_TL d_SH d_UA d_EL]; [nᵀt_TR 0 nᵀt_SH nᵀt_UA nᵀt_EL]]   (4 × 5),

and the TL column [z; 0] splits off, leaving a 3 × 4 matrix M' (horizontal
linear rows in the TR frame + the n row). J is singular ⇔ all four 3 × 3
minors of M' vanish. Their factorisation (sympy, exact) gives, with
g = sin LA cos UA + sin UA cos EL cos LA,

* ``W0``  (SH ∈ {0, ±π}):   g = 0;
* ``W90`` (SH = ±π/2):      d3·g + d4 sin EL cos LA = 0;
* ``WE0`` (EL = 0):         d3 d5 sin UA sin(UA + LA) − d4 (d4 + d5) sin SH cos SH sin LA = 0;
* ``WEπ`` (EL = ±π):        d3 d5 sin UA sin(UA − LA) − d4 (d4 − d5) sin SH cos SH sin LA = 0;

each together with WT ∈ {0, ±π}. Each is a 2-dimensional family in the five
coordinates (SH, UA, EL, LA, WT) — one pinned joint besides WT and one
nonlinear relation among the other three — i.e. of the codimension 3 that a
rank drop of a 6 × 8 matrix has. Table 1's A1–A6 pin four of the five and are
1-dimensional *slices* of these: A2, A3, A5 ⊂ W0; A4, A6 ⊂ W90; A1 ⊂ WE0 ∩ WEπ.

The lengths d3 = |OA|, d4 = |AB|, d5 = |BC| come from the model
(:func:`~pnskit.singularity.published.arm_lengths`), never typed in.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..arm import Arm, load_arm
from ..kernel import relation_distance_into
from .manifolds import PLUS_MINUS_HALF_PI, ZERO_OR_PI, wrap_angle
from .published import arm_lengths, published_manifolds

__all__ = ["Relation", "RelationFamily", "COMPLETE", "MISSING", "complete_manifolds", "wrist_families"]


@dataclass(frozen=True)
class Relation:
    """A smooth relation f(q) = 0 over some joints, with its gradient.

    ``f(Q) -> (N,)`` and ``grad(Q) -> (N, nq)`` take full configurations
    (N, nq); ``text`` is the closed form. ``code`` ≥ 0 names the compiled closed form of
    :mod:`pnskit.kernel.relations` (0 W0, 1 W90, 2 WE0, 3 WEπ) with ``lengths`` (d3, d4, d5)
    [m] and ``angles`` the indices of SH, UA, EL, LA in q: the distance then runs compiled
    (−1: a relation given by its callables alone, projected by NumPy Gauss–Newton).
    """

    text: str
    joints: tuple[str, ...]
    f: Callable[[np.ndarray], np.ndarray]
    grad: Callable[[np.ndarray], np.ndarray]
    code: int = -1
    lengths: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angles: tuple[int, int, int, int] = (-1, -1, -1, -1)


#: Gauss–Newton steps per projection at most.
GN_ITERS = 100
#: Tangent corrections per distance at most (each a short Gauss–Newton projection, ~10 sines a step).
REFINE = 32


@dataclass(frozen=True)
class _Spec:
    """The arrays of :func:`~pnskit.kernel.relation_distance_into` for one family (or branch)."""

    code: int
    lengths: np.ndarray
    angles: np.ndarray
    free: np.ndarray
    pin_idx: np.ndarray
    pin_val: np.ndarray


def _kernel_spec(relation: Relation, pins: Sequence[tuple[tuple[int, float], ...]], nq: int) -> _Spec | None:
    """The compiled form of a relation and its branches' pins, or None when there is none (no
    ``code``, or a pinned joint that the relation involves: the branches' foot points would then
    differ, which the kernel does not handle)."""
    if relation.code < 0 or min(relation.angles) < 0 or max(relation.angles) >= nq:
        return None
    pin_idx = [i for i, _ in pins[0]]
    if any([i for i, _ in p] != pin_idx for p in pins):
        return None
    joints = set(relation.joint_idx)  # type: ignore[attr-defined]
    if joints & set(pin_idx):
        return None
    free = np.array([a in joints for a in relation.angles], dtype=bool)
    return _Spec(int(relation.code), np.array(relation.lengths, dtype=float), np.array(relation.angles, np.int64),
                 free, np.array(pin_idx, np.int64), np.array([[v for _, v in p] for p in pins], dtype=float))


def _run_kernel(spec: _Spec, Q: np.ndarray, revolute: np.ndarray, iters: int, max_step: float,
                refine: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(d, offset, branch) of the compiled relation distance for validated ``Q`` (N, nq)."""
    N, nq = Q.shape
    d = np.empty(N)
    off = np.empty((N, nq))
    b = np.empty(N, dtype=np.int64)
    relation_distance_into(Q, spec.code, spec.lengths, spec.angles, spec.free, spec.pin_idx, spec.pin_val, revolute,
                           iters, max_step, refine, d, off, b)
    return d, off, b


@dataclass(frozen=True)
class RelationBranch:
    """Pinned joints (index → value mod 2π) plus a relation: one sign variant."""

    pinned: tuple[tuple[int, float], ...]
    relation: Relation

    def text(self, names: Sequence[str]) -> str:
        from .manifolds import _angle_text

        pins = ", ".join(f"{names[i]}={_angle_text(v)}" for i, v in self.pinned)
        return f"{pins}, {self.relation.text}"

    def project(self, Q: np.ndarray, iters: int = GN_ITERS, max_step: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
        """Foot point on the branch: pinned joints set, then damped Gauss–Newton steps
        ``q ← q − f ∇f/‖∇f‖²`` on the relation's joints (the minimum-norm correction to first
        order, at most ``max_step`` rad and ``iters`` steps; :mod:`pnskit.kernel.relations`).
        Returns (points, converged mask); no tangent correction (see :meth:`RelationFamily.distance`)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, float)))
        spec = _kernel_spec(self.relation, (self.pinned,), Q.shape[1])
        if spec is None:
            return self._project_numpy(Q, iters, max_step)
        d, off, _ = _run_kernel(spec, Q, np.zeros(Q.shape[1], bool), iters, max_step, 0)
        return Q + off, np.isfinite(d)

    def _project_numpy(self, Q: np.ndarray, iters: int, max_step: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`project` for a relation without a compiled closed form (same rules, vectorised)."""
        P = Q.copy()
        for i, v in self.pinned:
            P[:, i] = Q[:, i] - wrap_angle(Q[:, i] - v)
        mask = np.zeros(Q.shape[1], bool)
        mask[list(self.relation.joint_idx)] = True  # type: ignore[attr-defined]
        for i, _ in self.pinned:
            mask[i] = False
        for _ in range(iters):
            f = self.relation.f(P)
            gr = self.relation.grad(P) * mask
            n2 = np.einsum("ij,ij->i", gr, gr)
            if np.all(np.abs(f) <= 1e-15 * np.sqrt(n2)):  # first-order distance below what q resolves
                break
            step = np.where(n2 > 1e-300, f / np.maximum(n2, 1e-300), 0.0)
            length = np.abs(step) * np.sqrt(n2)
            step *= np.minimum(1.0, max_step / np.maximum(length, 1e-300))
            P -= step[:, None] * gr
        n = np.sqrt(np.einsum("ij,ij->i", self.relation.grad(P) * mask, self.relation.grad(P) * mask))
        ok = np.abs(self.relation.f(P)) <= np.maximum(1e-12 * n, 1e-300)
        return P, ok

    def residual(self, Q: np.ndarray) -> np.ndarray:
        """Largest of the wrapped pinned residuals and the first-order distance
        |f|/‖∇f‖ to the relation [rad], (N,)."""
        r = np.zeros(len(Q))
        for i, v in self.pinned:
            r = np.maximum(r, np.abs(wrap_angle(Q[:, i] - v)))
        P = Q.copy()
        for i, v in self.pinned:
            P[:, i] = v
        f = self.relation.f(P)
        gr = self.relation.grad(P)
        idx = list(self.relation.joint_idx)  # type: ignore[attr-defined]
        pinned_idx = {i for i, _ in self.pinned}
        free = [j for j in idx if j not in pinned_idx]
        n = np.sqrt(np.sum(gr[:, free] ** 2, axis=1))
        d = np.where(np.abs(f) == 0.0, 0.0, np.abs(f) / np.maximum(n, 1e-300))
        return np.maximum(r, d)


class RelationFamily:
    """A singular family with a nonlinear relation: same interface as :class:`Manifold`.

    Branches are the sign variants of the pinned joints; each carries the
    relation. No relation involves its family's pinned joints, so ``distance`` projects
    once (:mod:`pnskit.kernel.relations`: pins snapped, Gauss–Newton onto the relation,
    tangent corrections until the offset is normal to the family) and keeps the branch of
    the smallest pinned residual: the offset leads to the locally nearest point *on* the
    family, so ``d`` is an upper bound of the true distance in S (exact for the pinned part,
    equal to it wherever that local optimum is the global one). The steps are damped
    (≤ 0.25 rad each) and the offset is wrapped to [−π, π) per joint, which keeps the point
    on the family because the relations are 2π-periodic.
    """

    #: :meth:`distance` has no early exit, so :class:`~pnskit.avoidance.SingularityDistance` passes no radius.
    accepts_radius = False

    def __init__(
        self,
        name: str,
        kind: str,
        pinned_choices: Sequence[tuple[str, Sequence[float]]],
        relation: Relation,
        joint_names: Sequence[str],
        free_range: tuple[np.ndarray, np.ndarray],
        rule: str,
        source: str,
        note: str = "",
    ) -> None:
        import itertools

        self.name, self.kind, self.rule, self.source, self.note = name, kind, rule, source, note
        self.joint_names = tuple(joint_names)
        self.free_lower = np.asarray(free_range[0], float)
        self.free_upper = np.asarray(free_range[1], float)
        index = {j: i for i, j in enumerate(self.joint_names)}
        object.__setattr__(relation, "joint_idx", tuple(index[j] for j in relation.joints))
        self.relation = relation
        combos = itertools.product(*[[(index[j], float(v)) for v in vals] for j, vals in pinned_choices])
        self.branches: tuple[RelationBranch, ...] = tuple(RelationBranch(tuple(c), relation) for c in combos)
        involved = {j for j, _ in pinned_choices} | set(relation.joints)
        self.subspace: tuple[str, ...] = tuple(j for j in self.joint_names if j in involved)
        self.subspace_indices = np.array([index[j] for j in self.subspace], dtype=int)
        self._pinned = {j: tuple(sorted(round(float(wrap_angle(v)), 12) for v in vals)) for j, vals in pinned_choices}
        self._spec = _kernel_spec(relation, tuple(b.pinned for b in self.branches), len(self.joint_names))

    @property
    def pinned(self) -> dict[str, tuple[float, ...]]:
        return dict(self._pinned)

    @property
    def relations(self) -> tuple[str, ...]:
        return (self.relation.text,)

    @property
    def free(self) -> tuple[str, ...]:
        return tuple(j for j in self.joint_names if j not in self.subspace)

    @property
    def dimension(self) -> int:
        """Dimension in the full configuration space (pins + one relation removed)."""
        return len(self.joint_names) - len(self._pinned) - 1

    def __repr__(self) -> str:
        return f"RelationFamily({self.name}: {self.rule}, {len(self.branches)} branches)"

    def residual(self, Q) -> np.ndarray:
        Q = np.atleast_2d(np.asarray(Q, float))
        return np.min(np.stack([b.residual(Q) for b in self.branches], axis=-1), axis=-1)

    def contains(self, Q, tol: float = 1e-6):
        res = self.residual(Q) <= tol
        return bool(res[0]) if np.ndim(Q) == 1 else res

    def distance(self, Q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(d, offset, branch)`` as :meth:`Manifold.distance`; offset = q_sing − q (zero outside S).

        Compiled (:func:`pnskit.kernel.relation_distance_into`): the pins snapped, the relation's
        joints moved onto it by damped Gauss–Newton, then tangent corrections until the offset
        is normal to the family, so d is the distance to a locally nearest point of the family
        (eqs. 9–10; an upper bound of the global distance, exact for the pinned part). Every
        loop has a fixed cap."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, float)))
        if self._spec is None:
            return self._distance_numpy(Q)
        d, off, b = _run_kernel(self._spec, Q, self._revolute_k, GN_ITERS, 0.25, REFINE)
        return d, off, b.astype(int)

    def distance_into(self, q: np.ndarray, radius: float, off: np.ndarray) -> tuple[float, int]:
        """The control loop's :meth:`distance` of one validated configuration ``q`` (nq,), float64
        and C-contiguous: writes the offset into ``off`` (nq,), returns (d, branch). ``radius`` is
        not needed (the projection is cheap and has no early exit); the families of a
        :class:`~pnskit.singularity.singular_map.SingularMap` use theirs."""
        if self._spec is None:
            d, o, b = self._distance_numpy(q[None, :])
            off[:] = o[0]
            return float(d[0]), int(b[0])
        sp = self._spec
        d = np.empty(1)
        b = np.empty(1, dtype=np.int64)
        relation_distance_into(q.reshape(1, -1), sp.code, sp.lengths, sp.angles, sp.free, sp.pin_idx, sp.pin_val,
                               self._revolute_k, GN_ITERS, 0.25, REFINE, d, off.reshape(1, -1), b)
        return float(d[0]), int(b[0])

    def _distance_numpy(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`distance` for a relation without a compiled closed form: the nearest branch's
        Gauss–Newton foot point (no tangent correction)."""
        N = len(Q)
        best_d = np.full(N, np.inf)
        best_off = np.zeros_like(Q)
        best_b = np.zeros(N, int)
        for k, b in enumerate(self.branches):
            P, ok = b.project(Q)
            off = P - Q
            off[:, self._revolute] = wrap_angle(off[:, self._revolute])  # relations are 2π-periodic
            d = np.where(ok, np.linalg.norm(off, axis=1), np.inf)
            better = d < best_d
            best_d[better], best_off[better], best_b[better] = d[better], off[better], k
        return best_d, best_off, best_b

    def sample(self, n: int, rng: np.random.Generator | int | None = None, branch: int | None = None) -> np.ndarray:
        """``n`` members: free joints uniform, projected onto the branches in turn (redrawn until converged)."""
        rng = np.random.default_rng(rng)
        out = np.empty((n, len(self.joint_names)))
        filled = 0
        rounds = 0
        while filled < n:
            rounds += 1
            if rounds > 200:
                raise RuntimeError(f"{self.name}: could not sample {n} members")
            m = 2 * (n - filled) + 8
            Q = rng.uniform(self.free_lower, self.free_upper, size=(m, len(self.joint_names)))
            for k in range(m):
                if filled >= n:
                    break
                bidx = branch if branch is not None else filled % len(self.branches)
                P, ok = self.branches[bidx].project(Q[k : k + 1])
                if ok[0]:
                    out[filled] = np.where(self._revolute, wrap_angle(P[0]), P[0])
                    filled += 1
        return out

    #: Which joints are revolute (angles wrapped in samples and offsets); set by the builder.
    _revolute: np.ndarray = np.zeros(0, bool)

    @property
    def _revolute_k(self) -> np.ndarray:
        """:attr:`_revolute` as the kernel takes it: (nq,) bool, all False when not set."""
        rev = self._revolute
        return rev if len(rev) == len(self.joint_names) else np.zeros(len(self.joint_names), bool)


class _WristForms:
    """The closed forms of the four wrist relations and their gradients (module docstring) at the
    joint indices SH, UA, EL, LA of q (nq,) and the lengths d3, d4, d5 [m]: module-level methods, so
    that a :class:`Relation` made of them (and a solver holding the map) pickles."""

    def __init__(self, nq: int, SH: int, UA: int, EL: int, LA: int, d3: float, d4: float, d5: float) -> None:
        self.nq, self.SH, self.UA, self.EL, self.LA = nq, SH, UA, EL, LA
        self.d3, self.d4, self.d5 = d3, d4, d5

    def _parts(self, Q):
        UA, EL, LA = self.UA, self.EL, self.LA
        su, cu = np.sin(Q[:, UA]), np.cos(Q[:, UA])
        se, ce = np.sin(Q[:, EL]), np.cos(Q[:, EL])
        sl, cl = np.sin(Q[:, LA]), np.cos(Q[:, LA])
        g = sl * cu + su * ce * cl
        dg = np.zeros((len(Q), self.nq))
        dg[:, UA] = -sl * su + cu * ce * cl
        dg[:, EL] = -su * se * cl
        dg[:, LA] = cl * cu - su * ce * sl
        return g, dg, se, ce, sl, cl

    def f_w0(self, Q):
        return self._parts(Q)[0]

    def d_w0(self, Q):
        return self._parts(Q)[1]

    def f_w90(self, Q):
        g, _, se, _, _, cl = self._parts(Q)
        return self.d3 * g + self.d4 * se * cl

    def d_w90(self, Q):
        g, dg, se, ce, sl, cl = self._parts(Q)
        out = self.d3 * dg
        out[:, self.EL] += self.d4 * ce * cl
        out[:, self.LA] += -self.d4 * se * sl
        return out

    # WE0 / WEπ: d3 d5 sin UA sin(UA + sign·LA) − k sin SH cos SH sin LA, k = d4 (d4 + sign·d5)
    def _f_el(self, Q, sign: float, k: float):
        d3, d5 = self.d3, self.d5
        u, l, s = Q[:, self.UA], Q[:, self.LA], Q[:, self.SH]
        return d3 * d5 * np.sin(u) * np.sin(u + sign * l) - k * 0.5 * np.sin(2 * s) * np.sin(l)

    def _d_el(self, Q, sign: float, k: float):
        d3, d5 = self.d3, self.d5
        u, l, s = Q[:, self.UA], Q[:, self.LA], Q[:, self.SH]
        out = np.zeros((len(Q), self.nq))
        out[:, self.UA] = d3 * d5 * (np.cos(u) * np.sin(u + sign * l) + np.sin(u) * np.cos(u + sign * l))
        out[:, self.LA] = d3 * d5 * np.sin(u) * np.cos(u + sign * l) * sign - k * 0.5 * np.sin(2 * s) * np.cos(l)
        out[:, self.SH] = -k * np.cos(2 * s) * np.sin(l)
        return out

    def f_we0(self, Q):
        return self._f_el(Q, 1.0, self.d4 * (self.d4 + self.d5))

    def d_we0(self, Q):
        return self._d_el(Q, 1.0, self.d4 * (self.d4 + self.d5))

    def f_wepi(self, Q):
        return self._f_el(Q, -1.0, self.d4 * (self.d4 - self.d5))

    def d_wepi(self, Q):
        return self._d_el(Q, -1.0, self.d4 * (self.d4 - self.d5))


def _relations(names: Sequence[str], d3: float, d4: float, d5: float) -> dict[str, Relation]:
    """Closed forms of the four wrist relations and their gradients (see module docstring)."""
    ix = {j: i for i, j in enumerate(names)}
    SH, UA, EL, LA = ix["SH"], ix["UA"], ix["EL"], ix["LA"]
    forms = _WristForms(len(names), SH, UA, EL, LA, d3, d4, d5)
    f_w0, d_w0, f_w90, d_w90 = forms.f_w0, forms.d_w0, forms.f_w90, forms.d_w90
    fe0, de0, fep, dep = forms.f_we0, forms.d_we0, forms.f_wepi, forms.d_wepi
    lengths = (float(d3), float(d4), float(d5))
    angles = (SH, UA, EL, LA)
    return {
        "W0": Relation("sin LA cos UA + sin UA cos EL cos LA = 0", ("UA", "EL", "LA"), f_w0, d_w0, 0, lengths, angles),
        "W90": Relation(
            f"d3(sin LA cos UA + sin UA cos EL cos LA) + d4 sin EL cos LA = 0  (d3={d3:g}, d4={d4:g})",
            ("UA", "EL", "LA"), f_w90, d_w90, 1, lengths, angles,
        ),
        "WE0": Relation(
            f"d3 d5 sin UA sin(UA+LA) = d4(d4+d5) sin SH cos SH sin LA  (d3={d3:g}, d4={d4:g}, d5={d5:g})",
            ("SH", "UA", "LA"), fe0, de0, 2, lengths, angles,
        ),
        "WEπ": Relation(
            f"d3 d5 sin UA sin(UA-LA) = d4(d4-d5) sin SH cos SH sin LA  (d3={d3:g}, d4={d4:g}, d5={d5:g})",
            ("SH", "UA", "LA"), fep, dep, 3, lengths, angles,
        ),
    }


def wrist_families(arm: Arm) -> tuple[RelationFamily, ...]:
    """The four 2-D wrist families W0, W90, WE0, WEπ of an arm with the RTR⁶ joints."""
    d = arm_lengths(arm)
    names = arm.joint_names
    rel = _relations(names, d["d3"], d["d4"], d["d5"])
    lo = np.where(np.array(arm.joint_types) == "prismatic", arm.lower, -math.pi)
    hi = np.where(np.array(arm.joint_types) == "prismatic", arm.upper, math.pi)
    src = "derived (complete.py / symbolic.py): rank of the 4×5 wrist-reduced Jacobian"
    rows: list[tuple[str, list[tuple[str, tuple[float, ...]]], str, str]] = [
        ("W0", [("SH", ZERO_OR_PI)],
         "SH∈{0,±π}, WT∈{0,±π}, sin LA cos UA + sin UA cos EL cos LA = 0",
         "contains A2, A3, A5"),
        ("W90", [("SH", PLUS_MINUS_HALF_PI)],
         "SH=±π/2, WT∈{0,±π}, d3(sin LA cos UA + sin UA cos EL cos LA) + d4 sin EL cos LA = 0",
         "contains A4, A6"),
        ("WE0", [("EL", (0.0,))],
         "EL=0, WT∈{0,±π}, d3 d5 sin UA sin(UA+LA) = d4(d4+d5) sin SH cos SH sin LA",
         "contains A1 (EL=0 half), A5/A6 (EL=0)"),
        ("WEπ", [("EL", (math.pi,))],
         "EL=±π, WT∈{0,±π}, d3 d5 sin UA sin(UA−LA) = d4(d4−d5) sin SH cos SH sin LA",
         "contains A1 (EL=π half), A5/A6 (EL=π)"),
    ]
    fams = []
    for name, pins, rule, note in rows:
        fam = RelationFamily(name, "wrist (2-D)", pins + [("WT", ZERO_OR_PI)], rel[name], names, (lo, hi),
                             rule, src, note)
        fam._revolute = np.array(arm.joint_types) == "revolute"
        fams.append(fam)
    return tuple(fams)


def complete_manifolds(arm: Arm) -> tuple:
    """Table 1 (L1–L4, A1–A6) followed by the families it lacks (W0, W90, WE0, WEπ)."""
    return tuple(published_manifolds(arm)) + wrist_families(arm)


#: Families that Table 1 lacks (its A1–A6 are 1-D slices of them); built on first access.
MISSING: tuple[RelationFamily, ...]
#: The complete map: PUBLISHED + MISSING; built on first access.
COMPLETE: tuple

_BUILD_LOCK = threading.Lock()


def __getattr__(name: str):
    """MISSING and COMPLETE, built from the bundled arm on first access (importing parses no URDF)."""
    if name not in ("MISSING", "COMPLETE"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    with _BUILD_LOCK:
        if "COMPLETE" not in globals():
            arm = load_arm()
            missing = wrist_families(arm)
            globals()["MISSING"] = missing
            globals()["COMPLETE"] = tuple(published_manifolds(arm)) + missing
    return globals()[name]
