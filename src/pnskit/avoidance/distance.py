"""Distance to the singular manifolds in their joint subspaces (paper, eqs. 9–10).

Every manifold of the map shrinks to a point (or a finite set of points) in
the subspace S of the joints its rules involve (section 4). There,

    d   := √Σ_{i∈S} (q_{i,sing} − q_i)²          (eq. 9)  [rad]
    d_S := (q_{S,sing} − q_S) / d,  ‖d_S‖ = 1    (eq. 10)

with q_{S,sing} the *nearest* singular point and every difference wrapped to
[−π, π) (angles are defined modulo 2π). ``d_S`` points *toward* the
singularity, so ∇_q d = −d_S: a repulsive motion goes along −d_S.

How the nearest point is found (``Manifold.distance`` / ``Branch.offset``):
each sign variant (branch) of a manifold is a set of linear conditions
``c_k·q ≡ v_k (mod 2π)`` whose coefficient vectors are mutually orthogonal.
The nearest point of a branch removes each wrapped residual
``r_k = wrap(c_k·q − v_k)`` along its own normal, so

    q_sing − q = −Σ_k r_k c_k/‖c_k‖²,   d² = Σ_k (r_k/‖c_k‖)².

For single-joint pins (L1–L4, A1–A4, and SH/EL/WT of A5/A6) this is eq. (9)
literally. For the relations of A5/A6 (``UA ± LA ≡ v``) it is the change of
coordinates the paper alludes to: the rotation of the (UA, LA) plane by ∓45°,

    u = (UA ± LA)/√2,   w = (UA ∓ LA)/√2    (orthonormal, det = +1),

which maps the relation onto the single axis u ≡ v/√2 (mod 2π/√2), leaves w
free, and preserves Euclidean distances — so the distance in the (UA, LA)
plane is |wrap(UA ± LA − v)|/√2, exactly the formula above with ‖c‖ = √2.
(Wrapping the relation is enough on the torus: the lattice shifts
(2π, 0) and (0, 2π) of (UA, LA) both shift UA ± LA by ±2π.)

A :class:`~pnskit.singularity.singular_map.SingularMap` of any arm (from
:func:`~pnskit.singularity.mapper.map_arm`) is accepted as the map: its
families are evaluated like the relation families below (pinned-joint lower
bound first, then their compiled foot point, :func:`pnskit.kernel.rank_distance_into`),
and since they accept a ``radius`` they stop early when the first step alone leaves it.

Families whose relation among joints is *nonlinear* (W0, W90, WE0, WEπ of
the complete map, :mod:`pnskit.singularity.complete`) do not shrink to points
in any joint subspace. The brief's fallback — the subspace of their pinned
joints (SH or EL, and WT) as a conservative superset — would be a lower bound
of d but a very loose one (it ignores the relation entirely and would flag
large regular regions), so it is used here only as a *pruning bound*: a
family is evaluated only if √Σ wrap(q_pinned − v)² is below the radius asked
for (or below the nearest distance found so far). The distance itself is the
family's own ``distance()`` (compiled, :func:`pnskit.kernel.relation_distance_into`):
pins snapped, Gauss–Newton onto the relation, then tangent corrections until the
offset is normal to the family — the distance to a locally nearest point *on* the
family, an upper bound of the true distance. Measured against SLSQP on the same
branch (the best of 8 starts, 15 noisy samples per family and range): equal to
≤ 3e-12 relative for d ≤ 0.18 rad on every family and for d ≈ 0.2–0.6 rad on W0,
W90, WE0; on WEπ at d ≈ 0.2–0.6 rad up to 0.26 % above (another local optimum).
(The Gauss–Newton foot point alone, used until the distance was compiled, was up
to 0.5 % / 8.5 % (WEπ) above at d ≤ 0.18 rad and up to 17 % at 0.2–0.6 rad.) One
evaluation costs a few µs (≈ 5–80 evaluations of the closed form, every loop capped),
and the pruning keeps most of them out of the loop: in the L2 scenario the W
families are never evaluated (WT stays ≥ 0.75 rad from its singular values).
Every answer of the map's own queries is a function of q alone: nothing is carried from
one query to the next but the Lipschitz skip's reference, which only skips queries whose
full evaluation provably returns nothing. The one exception is the step's query
(:meth:`SingularityDistance.query` with the step's state): there a SingularMap's families
are *tracked* over the run (:func:`pnskit.kernel.tracked_distance_into`): each starts from
its foot point of the previous step, and screens its other starts a few a step in
rotation, at about a third of the cost; :meth:`SingularityDistance.forget` (the Planner's
start of a run) clears what is carried.

This module stacks the conditions of all branches of all manifolds into one
matrix, so the nearest point over the whole map costs one matrix–vector
product per configuration (the 1 kHz loop calls it every step). The result
is identical to calling ``Manifold.distance`` for every manifold (tested).
The control loop's :meth:`SingularityDistance.query` is one compiled pass
(:func:`pnskit.kernel.map_query_into`) over the stack and the wrist-relation
families; a SingularMap's families follow, one compiled projection each, only
where their pinned lower bound from that pass is within the radius.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..kernel import map_query_into, stacked_distances
from ..singularity.complete import GN_ITERS as RELATION_ITERS
from ..singularity.complete import REFINE as RELATION_REFINE
from ..singularity.manifolds import Manifold, wrap_angle
from ..state import ArmState
from ..validation import as_configuration, as_matrix, is_clean_vector

__all__ = ["SingularityDistance", "Nearest", "default_manifolds", "ON_SINGULARITY"]

_EMPTY_INT = np.zeros(0, dtype=int)
_EMPTY_INT.flags.writeable = False
_EMPTY_F = np.zeros(0)
_EMPTY_F.flags.writeable = False

#: Safety margin [rad] of the Lipschitz skip of :meth:`SingularityDistance.query` (rounding of the
#: distances is ~1e-15 rad): within it the map is evaluated in full.
LIPSCHITZ_MARGIN = 1e-9


def _smallest(a: np.ndarray) -> float:
    """``float(a.min())`` of a short float array, by Python's ``min`` on its list (a fraction of numpy's
    reduction on the query's ~10 entries); NaN if any entry is (as numpy's), ``inf`` if empty."""
    if not len(a):
        return math.inf
    values = a.tolist()
    total = sum(values)  # NaN iff an entry is (the entries are distances, ≥ 0: no inf − inf)
    return min(values) if total == total else math.nan


#: Below this distance [rad] a configuration counts as lying *on* a manifold:
#: d_S is undefined there and reported as the zero vector.
ON_SINGULARITY = 1e-12


def default_manifolds() -> tuple:
    """The complete map ``pnskit.singularity.complete.COMPLETE`` if it exists, else Table 1.

    Returns:
        a tuple of manifold objects, each with ``name`` and ``distance(Q)``.
    """
    try:
        from ..singularity.complete import COMPLETE  # written by the complete-map work
    except Exception:  # module missing or not importable yet: fall back to Table 1
        COMPLETE = ()
    if COMPLETE:
        return tuple(COMPLETE)
    from ..singularity import PUBLISHED

    return tuple(PUBLISHED)


@dataclass(frozen=True)
class Nearest:
    """Distance of one configuration to one manifold (eqs. 9–10).

    Attributes:
        name: manifold name, e.g. ``"L2"``.
        distance: d of eq. (9) [rad] (radians and, for TL, metres would mix;
            no manifold of the map involves TL, so d is in rad).
        direction: d_S of eq. (10) in full-q coordinates, shape ``(nq,)``,
            unit norm, zero outside S; the zero vector when d ≤
            :data:`ON_SINGULARITY` (undefined on the manifold).
        offset: ``q_sing − q`` (= d · d_S), shape ``(nq,)`` [rad].
        branch: index of the nearest branch (sign variant) of the manifold.
    """

    name: str
    distance: float
    direction: np.ndarray
    offset: np.ndarray
    branch: int

    @property
    def on_singularity(self) -> bool:
        """True when q lies on the manifold (d ≤ ON_SINGULARITY): d_S undefined, reported as 0."""
        return self.distance <= ON_SINGULARITY


def fast_configuration(q, nq: int, names) -> np.ndarray:
    """``as_configuration`` with a cheap path for a finite float array of the right shape (hot loop)."""
    if is_clean_vector(q, (nq,)):
        return q
    return as_configuration(q, nq, names)


def _unit(offset: np.ndarray, d: np.ndarray) -> np.ndarray:
    """offset/d row-wise, zero rows where d ≤ ON_SINGULARITY (no NaN)."""
    d = np.asarray(d, dtype=float)
    safe = np.where(d > ON_SINGULARITY, d, 1.0)
    return np.where((d > ON_SINGULARITY)[..., None], offset / safe[..., None], 0.0)


class SingularityDistance:
    """Nearest singular point over a whole singularity map (eqs. 9–10).

    Args:
        manifolds: the map, e.g. :data:`pnskit.singularity.PUBLISHED` or
            ``COMPLETE``; default :func:`default_manifolds`. Members that are
            :class:`~pnskit.singularity.Manifold` instances use the stacked
            fast path; any other object with ``name`` and
            ``distance(Q) -> (d, offset, branch)`` is called as is.
        joint_names: joint order of ``q`` (default: the manifolds' own).

    Example:
        >>> from pnskit.singularity import PUBLISHED
        >>> sd = SingularityDistance(PUBLISHED)
        >>> name, d, d_S = sd(q)            # nearest over the map
        >>> rows = sd.per_manifold(q)       # one Nearest per manifold, sorted by d
    """

    def __init__(self, manifolds: Sequence | None = None, joint_names: Sequence[str] | None = None) -> None:
        if manifolds is not None and hasattr(manifolds, "families") and hasattr(manifolds, "joint_names"):
            # a SingularMap (pnskit.singularity.singular_map) of any arm: its families carry
            # name, joint_names, distance(Q, radius=…) and pinned branches for the pruning bound
            joint_names = joint_names or manifolds.joint_names
            manifolds = tuple(manifolds.families)
        manifolds = default_manifolds() if manifolds is None else tuple(manifolds)
        if not manifolds:
            raise InputError("manifolds must contain at least one manifold")
        for m in manifolds:
            if not hasattr(m, "distance") or not hasattr(m, "name"):
                raise InputError(f"{m!r} is not a manifold: it needs .name and .distance(Q)")
        self.manifolds: tuple = manifolds
        names = [m.name for m in manifolds]
        if len(set(names)) != len(names):
            raise InputError(f"manifold names must be unique, got {names}")
        self.names: tuple[str, ...] = tuple(names)
        jn = joint_names or getattr(manifolds[0], "joint_names", None)
        if jn is None:
            raise InputError("joint_names is required when the manifolds do not carry them")
        self.joint_names: tuple[str, ...] = tuple(jn)
        self.nq = len(self.joint_names)
        for m in manifolds:
            mj = getattr(m, "joint_names", None)
            if mj is not None and tuple(mj) != self.joint_names:
                raise InputError(
                    f"manifold {m.name} is built for joints {tuple(mj)}, not {self.joint_names}"
                )
        # Lipschitz skip: every distance (and every pinned-joint lower bound) is
        # 1-Lipschitz in q, so with D_ref = min over the map at q_ref, no
        # manifold is within r of q while ‖q − q_ref‖ < D_ref − r (minus a margin far
        # above rounding, so that the skip never changes an answer: a query's result does not
        # depend on which query came before it).
        self._ref_q: np.ndarray | None = None
        self._ref_d = 0.0
        #: Full per-configuration evaluations so far (queries the bound skips do not count).
        self.evaluations = 0
        self._empty_off = np.zeros((0, self.nq))
        self._empty_off.flags.writeable = False
        #: per member, its compiled single-configuration distance (``distance_into``) or None
        self._hot = [getattr(m, "distance_into", None) for m in manifolds]
        #: per member, its tracked distance of the step's query (``tracked_distance_into``) or None, and its
        #: part of ``_track``: what each carries from one step to the next (zeros: nothing; :meth:`forget`)
        self._tracked = [getattr(m, "tracked_distance_into", None) for m in manifolds]
        sizes = [int(m.track_size) if t is not None else 0 for m, t in zip(manifolds, self._tracked, strict=True)]
        self._track = np.zeros(sum(sizes))
        self._track_at = np.concatenate(([0], np.cumsum(sizes))).astype(np.int64)
        self._build_stack()

    def forget(self) -> None:
        """Clear what the step's query carries from one step to the next (the tracked families' foot
        points): the next step's query starts from its configuration alone. The Planner calls it at the
        start of every run, so that a run's result does not depend on the runs before it."""
        self._track[:] = 0.0

    # ------------------------------------------------------------ fast path
    def _build_stack(self) -> None:
        """Stack the conditions of all branches of all :class:`Manifold` members."""
        # Conditions are shared by many branches (SH ≡ 0 appears in most
        # rows of Table 1): store each distinct (c, v) once and an incidence
        # matrix branch ← condition.
        rows: list[np.ndarray] = []
        values: list[float] = []
        lookup: dict[tuple, int] = {}
        self._fast = [i for i, m in enumerate(self.manifolds) if isinstance(m, Manifold)]
        self._slow = [i for i, m in enumerate(self.manifolds) if not isinstance(m, Manifold)]
        incidence, branch_manifold, branch_local = self._collect_fast(rows, values, lookup)
        n_fast_rows = len(rows)
        slow_incidence, slow_owner = self._collect_bounded(rows, values, lookup)
        #: stack row of each bounded relation family's pinned lower bound
        self._lb_row = {mi: len(self._fast) + k for k, mi in enumerate(self._bounded)}
        self._all_bounded = len(self._bounded) == len(self._slow)
        self._has_stack = bool(rows)
        self._build_relation_tables()
        if not rows:
            return
        C_all = np.array(rows)
        v_all = np.array(values)
        norms2_all = np.einsum("ij,ij->i", C_all, C_all)
        if incidence:
            self._stack_fast(C_all, v_all, norms2_all, n_fast_rows, incidence, branch_manifold, branch_local)
        self._stack_hot(C_all, v_all, norms2_all, n_fast_rows, incidence, slow_incidence, slow_owner)

    def _build_relation_tables(self) -> None:
        """The wrist-relation families that the compiled query projects itself (their compiled
        closed form and a pinned lower bound in the stack; layout of
        :mod:`pnskit.kernel.map_query`), and the slow members left to Python (``_py_slow``)."""
        from ..kernel.map_query import RF_PINS, RI_ANG, RI_CODE, RI_FREE, RI_LB_ROW, RI_MEMBER, RI_NB, RI_NPIN, RI_PINS

        fams = []
        rev = None
        for mi in self._slow:
            m = self.manifolds[mi]
            spec = getattr(m, "_spec", None)
            r = getattr(m, "_revolute_k", None)
            if spec is None or mi not in self._lb_row or r is None or (rev is not None and not np.array_equal(r, rev)):
                continue
            rev = np.asarray(r, dtype=bool)
            fams.append((mi, spec))
        in_kernel = {mi for mi, _ in fams}
        self._py_slow = [mi for mi in self._slow if mi not in in_kernel]
        P = max((len(sp.pin_idx) for _, sp in fams), default=0)
        B = max((len(sp.pin_val) for _, sp in fams), default=0)
        self._rel_int = np.zeros((len(fams), RI_PINS + P), dtype=np.int64)
        self._rel_float = np.zeros((len(fams), RF_PINS + B * P))
        for f, (mi, sp) in enumerate(fams):
            row = self._rel_int[f]
            row[RI_MEMBER], row[RI_LB_ROW], row[RI_CODE] = mi, self._lb_row[mi], sp.code
            row[RI_ANG : RI_ANG + 4] = sp.angles
            row[RI_FREE : RI_FREE + 4] = sp.free
            row[RI_NB], row[RI_NPIN] = sp.pin_val.shape
            row[RI_PINS : RI_PINS + len(sp.pin_idx)] = sp.pin_idx
            self._rel_float[f, :RF_PINS] = sp.lengths
            self._rel_float[f, RF_PINS : RF_PINS + sp.pin_val.size] = sp.pin_val.ravel()
        self._rel_rev = np.ascontiguousarray(rev if rev is not None else np.zeros(self.nq, bool))

    @staticmethod
    def _condition_row(rows: list[np.ndarray], values: list[float], lookup: dict[tuple, int], c, v) -> int:
        """Index of the condition ``c·q ≡ v`` in ``rows``/``values``, appended when new."""
        key = (tuple(np.round(c, 12)), round(float(wrap_angle(v)), 12))
        if key not in lookup:
            lookup[key] = len(rows)
            rows.append(np.asarray(c, dtype=float))
            values.append(float(v))
        return lookup[key]

    def _collect_fast(
        self, rows: list[np.ndarray], values: list[float], lookup: dict[tuple, int]
    ) -> tuple[list[list[int]], list[int], list[int]]:
        """The conditions of every branch of the :class:`Manifold` members.

        Returns ``(incidence, branch_manifold, branch_local)``: per branch, its condition
        rows, the index of its manifold and its index within that manifold.
        """
        incidence: list[list[int]] = []
        branch_manifold: list[int] = []
        branch_local: list[int] = []
        for mi in self._fast:
            for bi, br in enumerate(self.manifolds[mi].branches):
                incidence.append(
                    [self._condition_row(rows, values, lookup, c, v) for c, v in zip(br.matrix, br.values, strict=True)]
                )
                branch_manifold.append(mi)
                branch_local.append(bi)
        return incidence, branch_manifold, branch_local

    def _collect_bounded(
        self, rows: list[np.ndarray], values: list[float], lookup: dict[tuple, int]
    ) -> tuple[list[list[int]], list[int]]:
        """The pinned-joint conditions of the relation families (sets :attr:`_bounded`).

        Families with a nonlinear relation (complete map): their distance()
        iterates, so skip them when a cheap lower bound already exceeds the
        radius asked for. Their branches pin some joints exactly (RelationBranch.pinned:
        (index, value) pairs) and the projection never moves a pinned joint
        further than its wrapped residual, so √Σ wrap(q_i − v_i)² ≤ d.

        Returns ``(slow_incidence, slow_owner)``: per pin-branch, its condition rows and
        the index of its family.
        """
        slow_incidence: list[list[int]] = []
        slow_owner: list[int] = []
        self._bounded: list[int] = []
        for mi in self._slow:
            branches: list[tuple] = []
            for br in getattr(self.manifolds[mi], "branches", ()):
                pinned = getattr(br, "pinned", None)
                if not pinned or not isinstance(pinned, tuple):
                    branches = []
                    break
                branches.append(pinned)
            if not branches:
                continue
            self._bounded.append(mi)
            for pinned in branches:
                members = []
                for i, v in pinned:
                    c = np.zeros(self.nq)
                    c[int(i)] = 1.0
                    members.append(self._condition_row(rows, values, lookup, c, v))
                slow_incidence.append(members)
                slow_owner.append(mi)
        return slow_incidence, slow_owner

    def _stack_fast(
        self, C_all: np.ndarray, v_all: np.ndarray, norms2_all: np.ndarray, n_fast_rows: int,
        incidence: list[list[int]], branch_manifold: list[int], branch_local: list[int],
    ) -> None:
        """The batch path's arrays (:meth:`_all_fast`) of the :class:`Manifold` members."""
        nb = len(incidence)
        C = C_all[:n_fast_rows]
        norms2 = norms2_all[:n_fast_rows]
        self._C = C
        self._v = v_all[:n_fast_rows]
        self._inv_norm = 1.0 / np.sqrt(norms2)
        self._Cn = C / norms2[:, None]  # c_k/‖c_k‖², for the offsets
        self._branch_manifold = np.array(branch_manifold)
        self._branch_local = np.array(branch_local)
        self._S = np.zeros((nb, n_fast_rows))  # branch ← condition incidence
        for b, members in enumerate(incidence):
            self._S[b, members] = 1.0
        # padded (M_f, max branches) index into the branch list; the pad
        # points at an extra +inf entry so argmin per manifold is one call
        width = max(int(np.sum(self._branch_manifold == mi)) for mi in self._fast)
        pad = np.full((len(self._fast), width), nb, dtype=int)
        for k, mi in enumerate(self._fast):
            idx = np.flatnonzero(self._branch_manifold == mi)
            pad[k, : len(idx)] = idx
        self._pad = pad
        self._mrange = np.arange(len(self._fast))[None, :]
        self._fast_idx = np.array(self._fast, dtype=int)

    def _stack_hot(
        self, C_all: np.ndarray, v_all: np.ndarray, norms2_all: np.ndarray, n_fast_rows: int,
        incidence: list[list[int]], slow_incidence: list[list[int]], slow_owner: list[int],
    ) -> None:
        """The hot path's arrays for one q (:meth:`_state`, the control loop).

        Fast branches and the pinned parts of the relation families in one stack —
        residuals of all distinct conditions, squared distances per branch through one
        incidence matrix weighted by 1/‖c‖², one padded argmin per member.
        """
        nb = len(incidence)
        nslow = len(slow_incidence)
        S2 = np.zeros((nb + nslow, len(C_all)))
        for b, members in enumerate(incidence):
            S2[b, members] = 1.0 / norms2_all[members]
        for b, members in enumerate(slow_incidence):
            S2[nb + b, members] = 1.0 / norms2_all[members]
        members_of = [list(np.flatnonzero(self._branch_manifold == mi)) for mi in self._fast] if incidence else []
        owner = np.array(slow_owner, dtype=int)
        members_of += [list(nb + np.flatnonzero(owner == mi)) for mi in self._bounded]
        width = max(len(m) for m in members_of)
        hpad = np.full((len(members_of), width), nb + nslow, dtype=int)
        for k, m in enumerate(members_of):
            hpad[k, : len(m)] = m
        self._hC = np.ascontiguousarray(C_all, dtype=float)
        self._hv = np.ascontiguousarray(v_all, dtype=float)
        self._hS2 = np.ascontiguousarray(S2)
        self._hpad = np.ascontiguousarray(hpad, dtype=np.int64)
        self._n_fast_rows = n_fast_rows
        self._row_member = np.array(list(self._fast) + list(self._bounded), dtype=np.int64)

    def _all_fast(self, Q: np.ndarray, chunk: int = 256):
        """Per fast manifold: d (N, M_f), offset (N, M_f, nq), local branch (N, M_f)."""
        N, Mf = len(Q), len(self._fast)
        if not Mf:
            return np.zeros((N, 0)), np.zeros((N, 0, self.nq)), np.zeros((N, 0), dtype=int)
        d_out = np.empty((N, Mf))
        off = np.empty((N, Mf, self.nq))
        best = np.empty((N, Mf), dtype=int)
        for a in range(0, N, chunk):
            Qc = Q[a : a + chunk]
            n = len(Qc)
            r = wrap_angle(Qc @ self._C.T - self._v)  # (n, R) wrapped residuals
            d2 = np.empty((n, self._S.shape[0] + 1))
            d2[:, :-1] = ((r * self._inv_norm) ** 2) @ self._S.T  # (n, B) per branch
            d2[:, -1] = np.inf
            seg = d2[:, self._pad]  # (n, M_f, width)
            j = np.argmin(seg, axis=2)  # (n, M_f)
            b = self._pad[self._mrange, j]  # chosen branch per manifold
            d_out[a : a + n] = np.sqrt(d2[np.arange(n)[:, None], b])
            # q_sing − q = −Σ_{rows k of the chosen branch} r_k c_k/‖c_k‖²
            W = (self._S[b] * r[:, None, :]).reshape(n * Mf, -1)
            off[a : a + n] = -(W @ self._Cn).reshape(n, Mf, self.nq)
            best[a : a + n] = b
        return d_out, off, self._branch_local[best]

    def _lower_bounds(self, q: np.ndarray) -> np.ndarray:
        """The stacked distances at ``q``: the exact distance of every :class:`Manifold` member
        and the pinned-joint lower bound of every bounded relation family (rows of the stack)."""
        if not self._has_stack:
            return np.zeros(0)
        r = np.empty(self._hC.shape[0])
        dm = np.empty(self._hpad.shape[0])
        bm = np.empty(self._hpad.shape[0], dtype=np.int64)
        stacked_distances(q, self._hC, self._hv, self._hS2, self._hpad, r, dm, bm)
        return dm

    def _slow_lower_bound(self, mi: int, q: np.ndarray) -> float:
        """Lower bound of the distance to relation family ``mi`` (0 if unknown)."""
        row = self._lb_row.get(mi)
        return 0.0 if row is None else float(self._lower_bounds(q)[row])

    def query(self, state: ArmState | np.ndarray, radius: float = np.inf,
              nearest_only: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The control loop's query: the manifolds with d < ``radius`` [rad] (eq. 9).

        ``state`` is the step's :class:`~pnskit.state.ArmState` (its work is shared with the
        other terms of the step through ``state.memo``) or a configuration (validated here).
        Returns ``(index, d, offset)``: indices into ``names``, distances [rad] and
        offsets q_sing − q (shape ``(k, nq)``), unsorted; with ``nearest_only`` the result
        contains at least the nearest manifold.
        """
        if isinstance(state, ArmState):
            return self._query(state.q, float(radius), nearest_only, state.memo)
        q = fast_configuration(state, self.nq, self.joint_names)
        return self._query(q, float(radius), nearest_only)

    def _query(
        self, q: np.ndarray, radius: float = np.inf, nearest_only: bool = False, memo: dict | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hot path for one validated ``q``: the manifolds with d < radius.

        Returns ``(index, d, offset)``: indices into ``names``, distances
        [rad] and offsets q_sing − q (shape ``(k, nq)``), unsorted. With
        ``nearest_only`` relation families that cannot beat the nearest one
        found so far are skipped (the result then still contains the nearest).
        Queries at the same ``q`` and radius (force, sphere and logging at one step)
        share one evaluation through ``memo``.
        """
        return self._query_full(q, radius, nearest_only, memo)[:3]

    def _query_full(self, q: np.ndarray, radius: float, nearest_only: bool, memo: dict | None = None) -> tuple:
        """:meth:`_query` and the branch of every member returned (the stacked branch index for
        :class:`Manifold` members, the family's own for the others).

        One compiled pass (:func:`pnskit.kernel.map_query_into`) covers the stacked members and
        the wrist-relation families; the other families (a SingularMap's, generic ones) follow,
        each only where its pinned lower bound from that pass is below the limit."""
        key = (self, radius, nearest_only)
        if memo is not None:  # first: a result of this step is the answer (an empty one too, below)
            hit = memo.get(key)
            if hit is not None:
                return hit
        if not nearest_only and self._ref_q is not None and self._ref_d - radius > 0.0:
            dq = q - self._ref_q
            if math.sqrt(float(dq @ dq)) < self._ref_d - radius - LIPSCHITZ_MARGIN:
                return _EMPTY_INT, _EMPTY_F, self._empty_off, _EMPTY_INT  # nothing can be within radius
        self.evaluations += 1
        M = len(self.manifolds)
        idx = np.empty(M, dtype=np.int64)
        d = np.empty(M)
        off = np.empty((M, self.nq))
        br = np.empty(M, dtype=np.int64)
        k, best = 0, np.inf
        if self._has_stack:
            dm = np.empty(self._hpad.shape[0])
            k, best = map_query_into(q, radius, nearest_only, self._hC, self._hv, self._hS2, self._hpad,
                                     self._row_member, len(self._fast), self._rel_int, self._rel_float, self._rel_rev,
                                     RELATION_ITERS, 0.25, RELATION_REFINE, dm, idx, d, off, br)
        else:
            dm = _EMPTY_F
        tracked = memo is not None and not nearest_only  # the step's query (the fused step's, too)
        for mi in self._py_slow:
            limit = min(radius, best) if nearest_only else radius
            row = self._lb_row.get(mi)
            if row is not None and not dm[row] < limit:
                continue
            dmi, omi, bmi = self._evaluate(mi, q, limit, tracked)[:3]
            if nearest_only:
                best = min(best, dmi)
            if dmi < radius:
                idx[k], d[k], off[k], br[k] = mi, dmi, omi, bmi
                k += 1
        # reference for the Lipschitz skip: a lower bound of every member's distance
        self._ref_q = q.copy()
        self._ref_d = _smallest(dm) if self._all_bounded else 0.0
        out = (idx[:k], d[:k], off[:k], br[:k]) if k else (_EMPTY_INT, _EMPTY_F, self._empty_off, _EMPTY_INT)
        if memo is not None:
            memo[key] = out
        return out

    def _evaluate(self, mi: int, q: np.ndarray, limit: float, tracked: bool = False) -> tuple:
        """Distance of one configuration to slow member ``mi``: (d, offset, branch[, limit]) — the
        limit is kept for members that stop early beyond it (``accepts_radius``). Members with a
        compiled single-configuration entry (``distance_into``) are called through it; with
        ``tracked`` (the step's query) those that track it over a run through ``tracked_distance_into``."""
        m = self.manifolds[mi]
        hot = self._hot[mi]
        radius_aware = getattr(m, "accepts_radius", False)
        track = self._tracked[mi]
        if tracked and track is not None:
            off = np.empty(self.nq)
            d, b = track(q, limit, off, self._track[self._track_at[mi]:self._track_at[mi + 1]])
            return (d, off, b, limit) if radius_aware else (d, off, b)
        if hot is not None:
            off = np.empty(self.nq)
            d, b = hot(q, limit, off)
            return (d, off, b, limit) if radius_aware else (d, off, b)
        if radius_aware:
            dmi, omi, bmi = m.distance(q[None, :], radius=limit)
            return float(dmi[0]), np.asarray(omi[0], dtype=float), int(bmi[0]), limit
        dmi, omi, bmi = m.distance(q[None, :])
        return float(dmi[0]), np.asarray(omi[0], dtype=float), int(bmi[0])

    def within_arrays(self, q, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Array form of :meth:`within` for the control loop.

        Returns ``(index, d, d_S)`` for the manifolds with d < ``radius``
        (indices into ``names``, unsorted; d_S rows zero on a manifold).
        """
        q = as_configuration(q, self.nq, self.joint_names)
        idx, d, off = self._query(q, float(radius))
        return idx, d, _unit(off, d)

    # ------------------------------------------------------------- public
    def _check_batch(self, Q) -> np.ndarray:
        arr = np.asarray(Q, dtype=float) if not isinstance(Q, np.ndarray) else Q
        if getattr(arr, "ndim", 0) == 1:
            raise InputError(f"Q must have shape (N, {self.nq}); pass a single q to per_manifold()/nearest()")
        return as_matrix(Q, self.nq, "Q")

    def all_distances(self, Q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distances of every configuration to every manifold.

        Args:
            Q: configurations, shape ``(N, nq)``.

        Returns:
            ``(d, offset, branch)`` of shapes ``(N, M)``, ``(N, M, nq)``,
            ``(N, M)`` in the order of ``names`` (offset = q_sing − q).
        """
        Q = self._check_batch(Q)
        N, M = len(Q), len(self.manifolds)
        d = np.empty((N, M))
        off = np.empty((N, M, self.nq))
        br = np.empty((N, M), dtype=int)
        df, of, bf = self._all_fast(Q)
        d[:, self._fast], off[:, self._fast], br[:, self._fast] = df, of, bf
        for mi in self._slow:
            dm, om, bm = self.manifolds[mi].distance(Q)
            d[:, mi], off[:, mi], br[:, mi] = dm, om, bm
        return d, off, br

    def per_manifold(self, q) -> list[Nearest]:
        """One :class:`Nearest` per manifold for configuration ``q`` (shape ``(nq,)``), nearest first."""
        q = as_configuration(q, self.nq, self.joint_names)
        d, off, br = self.all_distances(q[None, :])
        dirs = _unit(off[0], d[0])
        order = np.argsort(d[0], kind="stable")
        return [Nearest(self.names[i], float(d[0, i]), dirs[i], off[0, i], int(br[0, i])) for i in order]

    def within(self, q, radius: float) -> list[Nearest]:
        """The manifolds closer than ``radius`` [rad] to ``q``, nearest first (hot path, pruned)."""
        q = as_configuration(q, self.nq, self.joint_names)
        idx, d, off, br = self._query_full(q, float(radius), False)
        if not idx.size:
            return []
        fast = set(self._fast)
        dirs = _unit(off, d)
        out = []
        for i, dk, ok, dk_dir, b in zip(idx.tolist(), d.tolist(), off, dirs, br.tolist(), strict=True):
            local = int(self._branch_local[b]) if i in fast else int(b)
            out.append(Nearest(self.names[i], dk, dk_dir, ok, local))
        return sorted(out, key=lambda n: n.distance)

    def nearest(self, q) -> Nearest:
        """The nearest manifold over the whole map for ``q`` (shape ``(nq,)``)."""
        return self.per_manifold(q)[0]

    def __call__(self, q) -> tuple[str, float, np.ndarray]:
        """``(name, d, d_S)`` of the nearest manifold (eqs. 9–10); d_S = 0 on a manifold. Where no
        family's distance is finite at q (a foot-point search that found no point of any family
        of a numerical map): ``("", inf, 0)``."""
        q = as_configuration(q, self.nq, self.joint_names)
        idx, d, off = self._query(q, nearest_only=True)
        if not len(d):
            return "", math.inf, np.zeros(self.nq)
        k = int(np.argmin(d))
        return self.names[idx[k]], float(d[k]), _unit(off[k : k + 1], d[k : k + 1])[0]

    def nearest_batch(self, Q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Batched ``__call__``.

        Args:
            Q: configurations, shape ``(N, nq)``.

        Returns:
            ``(names, d, d_S)``: names ``(N,)`` (object array of str), d ``(N,)``
            [rad], d_S ``(N, nq)`` (zero rows where d ≤ ON_SINGULARITY).
        """
        Q = self._check_batch(Q)
        N = len(Q)
        rows = np.arange(N)
        if self._fast:
            df, of, _ = self._all_fast(Q)
            k = np.argmin(df, axis=1)
            idx = np.asarray(self._fast)[k]
            dmin, omin = df[rows, k], of[rows, k]
        else:
            idx = np.zeros(N, dtype=int)
            dmin, omin = np.full(N, np.inf), np.zeros((N, self.nq))
        # Relation families only where their pinned joints alone (a lower bound of the
        # distance) do not already rule them out: same result, most projections skipped.
        for mi in self._slow:
            lb = _pinned_lower_bound(self.manifolds[mi], Q)
            cand = np.flatnonzero(lb < dmin)
            if not cand.size:
                continue
            dm, om, _ = self.manifolds[mi].distance(Q[cand])
            better = dm < dmin[cand]
            sel = cand[better]
            idx[sel], dmin[sel], omin[sel] = mi, dm[better], om[better]
        return np.array(self.names, dtype=object)[idx], dmin, _unit(omin, dmin)


def _pinned_lower_bound(manifold, Q: np.ndarray) -> np.ndarray:
    """Distance to the superset given by a family's pinned joints only (≤ its distance), (N,).

    Families without ``branches[...].pinned`` get 0 (never skipped).
    """
    branches = getattr(manifold, "branches", None)
    if not branches or not all(hasattr(b, "pinned") for b in branches):
        return np.zeros(len(Q))
    out = np.full(len(Q), np.inf)
    for b in branches:
        d2 = np.zeros(len(Q))
        for i, v in b.pinned:
            d2 += wrap_angle(Q[:, i] - v) ** 2
        np.minimum(out, np.sqrt(d2), out=out)
    return out
