"""The singularity-distance layer's terms packed for the one-call control step.

:func:`pnskit.kernel.avoidance_step.avoidance_step_into` runs a whole control step of
``PNS(arm, avoid_singularities=True)`` — envelope box, distance query (eq. 9), repulsive force
(eq. 10), PNS core (eqs. 12–13), the braking-aware sphere's rows (eq. 11 and its speed cap), the
conditioning guard's row and the step QP — in one compiled call. :func:`fused_terms` recognises that
layer's terms on a solver (:class:`~pnskit.avoidance.RepulsiveForce` sharing the query of a braking
:class:`~pnskit.avoidance.SafetySphere`, optionally a :class:`~pnskit.avoidance.ConditioningGuard` at the
solver's frame, maps whose members are all compiled) and packs their constants once
(:class:`FusedTerms`); anything else (other terms, a paper-style sphere, a map with a Python member)
returns ``None`` and the solver composes the step term by term. The terms are read when packed:
their parameters are taken as fixed from then on (their own caches — the sphere's cap radii, the
query's stacks — assume the same).

What the pack hands back to Python per step (:meth:`FusedTerms.finish`): the query's result in the
state's memo (so the log and a monitor reuse it, as in the composed step), the terms' diagnostics
(the families q lies on, those that push) and the rows' labels.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..kernel.avoidance_step import LABEL_GUARD_ESCAPE, LABEL_GUARD_NO_DEEPER, LABEL_GUARD_SAFETY, buffer_sizes
from ..kernel.rank_projection import TRACK_SCREENS
from ..kernel.step import step_layout
from ..singularity.complete import GN_ITERS as RELATION_ITERS
from ..singularity.complete import REFINE as RELATION_REFINE
from ..singularity.singular_map import PROJECT_ITERS, REFINE, SEED_RADIUS, TANGENT_TOL, MapFamily
from ..state import ArmState
from .distance import _EMPTY_F, _EMPTY_INT, LIPSCHITZ_MARGIN, ON_SINGULARITY, SingularityDistance
from .force import RepulsiveForce
from .guard import ConditioningGuard
from .sphere import ON_KEY, SafetySphere

__all__ = ["FusedTerms", "fused_terms"]

_FORCE_ACTIVE, _FORCE_ON = "singularity_force.active", "singularity_force.on"


def _c(a: Any, dtype: Any = float) -> np.ndarray:
    """A writable C-contiguous copy (the compiled call takes one signature)."""
    return np.array(a, dtype=dtype, order="C", copy=True)


class FusedTerms:
    """The constants of one solver's avoidance terms as the compiled step takes them.

    Args:
        force: the repulsive force (its query shared with ``sphere``'s).
        sphere: the braking-aware safety sphere.
        guard: the conditioning guard, or ``None``.
        m: the arm's joint count.

    Not reentrant: the scratch arrays of a step are the pack's (one step at a time per solver).
    """

    def __init__(self, force: RepulsiveForce, sphere: SafetySphere, guard: ConditioningGuard | None, m: int) -> None:
        sd = sphere.distance
        self.distance: SingularityDistance = sd
        self.sphere = sphere
        self.m = m
        M = len(sd.names)
        self._names = tuple(sd.names)
        self._force_d_safe = force.d_safe
        self._query = self._query_args(sd)
        self._families = self._family_args(sd)
        cap_joints = np.asarray(sphere._map_joints, dtype=np.int64)
        acc = sphere.acceleration
        assert acc is not None and sphere.braking is not None
        self._sphere_fixed = (_c(sphere._inv_acc), sphere.d_safe, sphere.d_circ, sphere.floor, sphere.k_out,
                              float(sphere.braking), sphere.smooth_speed, sphere.escape_speed, bool(sphere.speed_cap))
        self._cap_joints = _c(cap_joints, np.int64)
        self._cap_acc = _c(acc[cap_joints])
        self._cap_a = float(sphere._cap_a)
        self._n_members = M
        self._force_args = (float(force.d_safe), float(force.gain))
        if guard is None:
            self._guard = (False, np.zeros(m, bool), 2.0, 0.5, 0.0, 1.0, 1.0, -1.0, np.zeros(m))
        else:
            assert guard._revolute is not None
            self._guard = (True, _c(guard._revolute, bool), guard.zone, guard.ratio_min, guard.floor, guard.rate,
                           guard.max_escape_speed, float(guard._kappa), _c(guard._inv_acc))
        #: Each row's label by its index (the kernel's ``label``): the sphere's rows, its escape rows, its
        #: profile rows, its cap rows, then the guard's.
        self.labels: tuple[str, ...] = (sphere._row_labels + sphere._escape_labels + sphere._profile_labels
                                        + sphere._cap_labels + ("", "", ""))
        base = 3 * M + len(cap_joints)
        lab = list(self.labels)
        lab[base + LABEL_GUARD_SAFETY] = "guard:sigma_ratio"
        lab[base + LABEL_GUARD_ESCAPE] = "guard:escape"
        lab[base + LABEL_GUARD_NO_DEEPER] = "guard:no_deeper"
        self.labels = tuple(lab)
        self._per_dt: dict[tuple[float, bytes], tuple] = {}
        kept, kept_i, scratch, scratch_i = buffer_sizes(m, M, len(cap_joints), self._query[4].shape[0])
        self._sizes = (kept, kept_i)
        self._scratch = (np.empty(scratch), np.empty(scratch_i, np.int64))
        size = step_layout(m)["size"][0]
        # views of the kept buffer (kernel.avoidance_step._views): box, distances, offsets, command, tightened box
        o = size
        self.box_at = (o, o + m, o + 2 * m)
        self.d_at = (o + 2 * m, o + 2 * m + M)
        self.off_at = (o + 2 * m + M, o + 2 * m + M + M * m)
        q0 = o + 2 * m + M + M * m
        self.qdot_at = (q0, q0 + m)
        self.tightened_at = (q0 + m, q0 + 2 * m, q0 + 3 * m)
        rows = 2 * M + len(cap_joints) + 2
        self._label_at = 3 * rows + 4 * M  # label_out in the int scratch
        self._row_at = (rows, 2 * rows)  # row labels and row bounds in the scratch (a row that is not sound)
        self._bounds_at = (self._query[4].shape[0] + m + rows * m, rows)
        self._empty = (_EMPTY_INT, _EMPTY_F, sd._empty_off, _EMPTY_INT)  # the composed query's empty result

    # ------------------------------------------------------------------ packing
    @staticmethod
    def _query_args(sd: SingularityDistance) -> tuple:
        nq = sd.nq
        ref = np.zeros(nq + 2)
        if sd._has_stack:
            return (True, _c(sd._hC), _c(sd._hv), _c(sd._hS2), _c(sd._hpad, np.int64), _c(sd._row_member, np.int64),
                    len(sd._fast), _c(sd._rel_int, np.int64), _c(sd._rel_float), _c(sd._rel_rev, bool),
                    int(RELATION_ITERS), 0.25, int(RELATION_REFINE), bool(sd._all_bounded), LIPSCHITZ_MARGIN, ref)
        return (False, np.zeros((0, nq)), np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0), np.int64),
                np.zeros(0, np.int64), 0, np.zeros((0, 0), np.int64), np.zeros((0, 0)), np.zeros(nq, bool),
                int(RELATION_ITERS), 0.25, int(RELATION_REFINE), bool(sd._all_bounded), LIPSCHITZ_MARGIN, ref)

    @staticmethod
    def _family_args(sd: SingularityDistance) -> tuple:
        fams = [(mi, sd.manifolds[mi]) for mi in sd._py_slow]
        chain = fams[0][1]._kin.chain if fams else np.zeros((1, 1))
        meta = np.zeros((len(fams), 12), np.int64)
        keep, rev, pins, combos, rel = [], [], [], [], []
        o = [0, 0, 0, 0]
        for f, (mi, fam) in enumerate(fams):
            n, P, R = len(fam._keep64), len(fam._pin64), len(fam._rel64)
            B = fam._combo_k.shape[0]
            row = sd._lb_row.get(mi)
            meta[f] = (mi, -1 if row is None else row, o[0], n, o[1], P, o[2], B, o[3], R, fam.codim,
                       sd._track_at[mi])
            keep.append(fam._keep64)
            rev.append(np.asarray(fam._kin.revolute, bool))
            pins.append(fam._pin64)
            combos.append(np.asarray(fam._combo_k, float).reshape(-1)[: B * P])
            rel.append(fam._rel64)
            o = [o[0] + n, o[1] + P, o[2] + B * P, o[3] + R]

        def cat(parts: list, dtype: Any) -> np.ndarray:
            return _c(np.concatenate(parts) if parts else np.zeros(0), dtype)

        return (_c(chain), cat(keep, np.int64), cat(rev, bool), cat(pins, np.int64), cat(combos, float),
                cat(rel, np.int64), meta, int(PROJECT_ITERS), 0.25, int(REFINE), float(TANGENT_TOL),
                float(SEED_RADIUS), sd._track, int(TRACK_SCREENS))  # the track: the composed query's own buffer

    def _terms(self, dt: float, velocity_limit: np.ndarray) -> tuple:
        """The kernel's ``terms`` for a period ``dt`` (the sphere's cap radius and target depend on it)."""
        key = (dt, velocity_limit.tobytes())
        hit = self._per_dt.get(key)
        if hit is None:
            s = self.sphere
            cap_radius, _ = s._state_limits(velocity_limit, dt)
            vlim = _c(np.asarray(velocity_limit, float)[self._cap_joints])
            (inv_acc, d_safe, d_circ, floor, k_out, kappa, smooth, escape, speed_cap) = self._sphere_fixed
            sphere = (inv_acc, d_safe, d_circ, floor, k_out, kappa, smooth, escape, speed_cap, float(cap_radius),
                      float(s._target(dt)), self._cap_a, self._cap_joints, self._cap_acc, vlim, self._n_members,
                      ON_SINGULARITY)
            hit = self._per_dt[key] = ((sphere, self._force_args, self._guard), self._query, self._families)
        return hit

    def arguments(self, dt: float, velocity_limit: np.ndarray) -> tuple:
        """``(terms, query, families)`` of the kernel for this period."""
        return self._terms(dt, velocity_limit)

    def work(self) -> tuple:
        """The kernel's ``work``: fresh arrays for what the step's result keeps, the pack's scratch for the rest."""
        kept, kept_i = self._sizes
        return (np.empty(kept), np.empty(kept_i, np.int64), *self._scratch)

    # ------------------------------------------------------------------ results
    def finish(self, state: ArmState, radius: float, work: tuple, k: int, n_force: int, n_on: int) -> None:
        """Record the step's query in ``state.memo`` (as ``SingularityDistance.query`` would: not where the
        Lipschitz bound skipped it, ``k < 0``; and the sphere's query radius) and the terms' findings in
        ``state.diagnostics`` (as the force and the sphere would: ``n_force`` families push, q is on ``n_on``).
        The step defers it to the state's first read of either (:meth:`~pnskit.state.ArmState.defer`)."""
        state.memo[self.sphere._radius_key] = radius
        if k < 0:  # the Lipschitz skip: nothing within the radius, nothing evaluated
            return
        sd = self.distance
        if k == 0:
            state.memo[(sd, radius, False)] = self._empty
            return
        kept = work[0]
        M = self._n_members
        idx, d = work[1][:k], kept[self.d_at[0]:self.d_at[0] + k]
        off = kept[self.off_at[0]:self.off_at[1]].reshape(M, self.m)[:k]
        state.memo[(sd, radius, False)] = (idx, d, off, work[1][M:M + k])
        if not (n_force or n_on):
            return
        names = self._names
        pairs = list(zip(idx.tolist(), d.tolist(), strict=True))
        diag = state.diagnostics
        if n_force:
            fd = self._force_d_safe
            diag[_FORCE_ACTIVE] = tuple([names[i] for i, dv in pairs if ON_SINGULARITY < dv < fd])
        if n_on:
            on = tuple([names[i] for i, dv in pairs if dv <= ON_SINGULARITY])
            diag[_FORCE_ON] = on
            diag[ON_KEY] = on

    def row_labels(self, work: tuple, n: int, start: int = 0) -> tuple[str, ...]:
        """The labels of ``n`` rows the kernel listed from ``start`` on."""
        labels = self.labels
        o = self._label_at + start
        return tuple([labels[i] for i in work[3][o:o + n].tolist()])

    def unsound(self, work: tuple, row: int) -> str:
        """What to say of row ``row`` the step QP found not sound."""
        f0, rows = self._bounds_at
        label = self.labels[int(work[3][self._row_at[0] + row])]
        return (f"row {label!r} of this step is not sound (non-finite coefficients, or bounds that are NaN, empty "
                f"or infinite on the wrong side): lower {work[2][f0 + row]!r}, upper {work[2][f0 + rows + row]!r}")


def fused_terms(preferences: list, constraints: list, frame_id: int, m: int) -> FusedTerms | None:
    """The pack of a solver's terms when they are exactly the avoidance layer's (module doc), else ``None``."""
    if len(preferences) != 1 or not 1 <= len(constraints) <= 2:
        return None
    force, sphere = preferences[0], constraints[0]
    guard = constraints[1] if len(constraints) == 2 else None
    if type(force) is not RepulsiveForce or type(sphere) is not SafetySphere:
        return None
    if guard is not None and (type(guard) is not ConditioningGuard or guard._fid != frame_id
                              or guard._revolute is None or guard.arm.nq != m):
        return None
    sd = sphere.distance
    if (type(sd) is not SingularityDistance or force.distance is not sd or sd.nq != m or sphere.braking is None
            or sphere.acceleration is None or force.query_radius != sphere.state_radius
            or not force.d_safe <= sphere.d_safe):
        return None
    fams = [sd.manifolds[mi] for mi in sd._py_slow]
    if any(type(f) is not MapFamily or getattr(f, "distance_into", None) is None for f in fams):
        return None
    if fams and any(not np.array_equal(f._kin.chain, fams[0]._kin.chain) for f in fams):
        return None
    return FusedTerms(force, sphere, guard, m)

