"""The singular map of any serial arm: families with a membership test and a distance.

A :class:`MapFamily` is what Table 1's rows are, for an arm nobody has
derived by hand:

* **pinned joints** P with their values v (one value set per joint; the
  *branches* are the combinations that the search showed and that were
  validated), and
* the **remaining condition** on the *related* joints R: within the slice
  q_P = v the family is the zero set of σ_min(J(q)) moved along R only, with
  the *free* joints (neither pinned nor related) tangent to it.

Membership of q (:meth:`MapFamily.contains`, tolerance ``tol`` in rad):

1. wrapped |q_k − v_k| ≤ tol for every pinned k of some branch;
2. with the pins snapped (q' = q, q'_P = v) the first-order distance to the
   condition, the length of the Gauss–Newton step ‖D_R⁺ F‖ of ``_Kin.newton`` [rad]
   (σ_min / ‖∂σ_min/∂q_R‖ for a square J), is ≤ tol (families without
   related joints skip this: their pins alone were verified to make J singular);
3. the tangent analysis at q' agrees with the family (so that a point of
   another family that crosses the slice is not counted): the coverages
   ‖P_T e_k‖² of the singular set's tangent space T at q' fit one of the joint
   role patterns (free / pinned / related per joint) that the family's members
   showed — free ⇒ ≥ 1 − τ, pinned ⇒ ≤ τ, related ⇒ strictly inside (0, 1)
   (τ = :data:`ROLE_TOL`). Points where the tangent analysis is
   degenerate (corank ≥ 2, or a local dimension other than the family's — the
   intersections of families) pass on 1–2 alone.

Distance (:meth:`MapFamily.distance`, eqs. 9–10 in the joint subspace P ∪ R), one compiled
call per family (:func:`pnskit.kernel.rank_distance_into`, on the mapped chain's compiled
kinematics and SVD): the pins are snapped (exact), then damped Gauss–Newton steps on the rank
condition (the minimum-norm steps of ``_Kin.newton``, q_R ← q_R − σ_min ∇_Rσ_min /
‖∇_Rσ_min‖² for a square J, truncated to the family's codimension), at most ``max_step`` rad
each, move the related joints onto σ_min = 0; then tangent corrections (Gauss–Newton steps of
the nearest-point problem toward the nearest point of the family's linearisation; the nearest
iterate on the family is kept) make q − q_foot normal to the family — the first-order
condition of the nearest point. The same projection is repeated from q ± :data:`SEED_RADIUS`
along each related joint and the nearest foot point is kept (a single start can settle on a far
fold of the family: the kernel's "Several starts"). So d = ‖wrap(q_foot − q)‖ is the distance to a
locally nearest point (an upper bound of the global one) and d_S = (q_foot − q)/d = −∇d. The foot
point is always a singular configuration (σ_min/σ_max ≤ 1e-10 is checked, ≤ 1e-12 in
practice), possibly of another family that crosses the slice; for avoidance that is what
matters. Every loop has a fixed cap, and the answer is a function of q alone: no state is
carried from one call to the next. σ_min and the derivative of the rank condition are
analytic (:mod:`.rank_condition`, :mod:`pnskit.kernel.jacobian_derivative`), one SVD per step.

A :class:`SingularMap` holds the families of one arm and frame, with the
search's bookkeeping (members per family, coverage of a held-out part of the
search), and saves to / loads from a plain, versioned JSON file.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.linalg.lapack import dgesdd as _dgesdd

from ..arm import Arm
from ..errors import InputError, InputTypeError, PnskitError
from ..kernel import rank_distance_into, track_size, tracked_distance_into
from ..kernel.rank_projection import TRACK_SCREENS
from .manifolds import angle_text, wrap_angle
from .rank_condition import bilinear_dJ

__all__ = [
    "MapFamily",
    "SingularMap",
    "MAP_FORMAT",
    "MAP_VERSION",
    "model_fingerprint",
    "default_cache_dir",
    "ROLE_TOL",
    "SEED_RADIUS",
]

MAP_FORMAT = "pnskit-singular-map"
MAP_VERSION = 1
#: τ of the tangent test in :meth:`MapFamily.contains` (‖P_T e_k‖² thresholds).
ROLE_TOL = 1e-4
#: A projected point counts as singular when σ_min/σ_max ≤ this.
FOOT_RATIO = 1e-10
#: Gauss–Newton steps per projection at most (the mapper's validation asks for more).
PROJECT_ITERS = 40
#: Tangent corrections per projection at most (one SVD each; the nearest-point refinement).
REFINE = 12
#: Tangent corrections stop once the tangential part of the offset is below this [rad].
TANGENT_TOL = 1e-6
#: The distance's other starts, q ± this along each related joint [rad] (the kernel's "Several starts").
SEED_RADIUS = 0.3


@dataclass(frozen=True)
class PinBranch:
    """One combination of pinned values: ``pinned`` = ((full joint index, value [rad]), …)."""

    pinned: tuple[tuple[int, float], ...]


def _svd(J: np.ndarray):
    """Full SVD (U, S, Vᵀ) of a small matrix by LAPACK dgesdd (numpy's routine, without its wrapper)."""
    U, S, Vt, info = _dgesdd(J, compute_uv=1, full_matrices=1)
    if info != 0:
        return np.linalg.svd(J)
    return U, S, Vt


#: Directions of D_R whose singular value is below this fraction of the largest are dropped in the
#: Gauss–Newton step (rounding); beyond that the step keeps at most the family's codimension
#: within its pinned slice (see ``_Kin.newton``).
STEP_RCOND = 1e-8


def _min_norm_step(D: np.ndarray, F: np.ndarray, rank: int | None = None) -> np.ndarray:
    """−D⁺F for a short, wide D (m × r, m = 1 or 2 in practice) truncated to its ``rank`` largest
    singular directions (all by default); directions below :data:`STEP_RCOND` of the largest
    singular value are dropped."""
    if not D.size:
        return np.zeros(D.shape[1])
    if D.shape[0] == 1:
        n2 = float(D[0] @ D[0])
        return -D[0] * (F[0] / n2) if n2 > 0.0 else np.zeros(D.shape[1])
    if D.shape[0] == 2:  # 2 × 2 Gram matrix: eigen-decomposition in closed form
        a, b, c = float(D[0] @ D[0]), float(D[0] @ D[1]), float(D[1] @ D[1])
        h, r = 0.5 * (a + c), math.hypot(0.5 * (a - c), b)
        lam1, lam2 = h + r, h - r
        if lam1 <= 0.0:
            return np.zeros(D.shape[1])
        # eigenvector of lam1: (b, lam1 − a) or (lam1 − c, b), the better conditioned one
        e = (b, lam1 - a) if abs(lam1 - a) >= abs(lam1 - c) else (lam1 - c, b)
        ne = math.hypot(*e)
        e1 = (1.0, 0.0) if ne == 0.0 else (e[0] / ne, e[1] / ne)
        e2 = (-e1[1], e1[0])
        y0 = e1[0] * (e1[0] * F[0] + e1[1] * F[1]) / lam1
        y1 = e1[1] * (e1[0] * F[0] + e1[1] * F[1]) / lam1
        if (rank is None or rank >= 2) and lam2 > STEP_RCOND * STEP_RCOND * lam1:
            p2 = (e2[0] * F[0] + e2[1] * F[1]) / lam2
            y0, y1 = y0 + e2[0] * p2, y1 + e2[1] * p2
        return -(D[0] * y0 + D[1] * y1)
    lam, E = np.linalg.eigh(D @ D.T)
    keep = lam > STEP_RCOND * STEP_RCOND * max(float(lam[-1]), 1e-300)
    if rank is not None:
        keep &= np.arange(len(lam)) >= len(lam) - rank
    y = E[:, keep] @ ((E[:, keep].T @ F) / lam[keep])
    return -(D.T @ y)


class _Kin:
    """Kinematics of the mapped (possibly reduced) arm, shared by the families of one map.

    ``keep`` maps the mapped arm's joints into the full configuration the user
    passes (locked joints are ignored there)."""

    def __init__(self, arm: Arm, frame: str, keep: np.ndarray, nq_full: int) -> None:
        self.arm = arm
        self.frame = frame
        self.fid = arm.frame_id(frame)
        self.keep = np.asarray(keep, dtype=int)
        self.nq_full = int(nq_full)
        self.revolute = np.array(arm.joint_types) == "revolute"
        self.n = arm.nq
        self._chain: np.ndarray | None = None

    @property
    def chain(self) -> np.ndarray:
        """The mapped arm's flat compiled chain (:class:`~pnskit.kernel.ChainKernel`), built and
        checked against Pinocchio on first use (a mapped arm is a serial chain: the search needs it)."""
        if self._chain is None:
            from .batch import chain_kinematics

            self._chain = chain_kinematics(self.arm).kernel(self.frame).chain
        return self._chain

    def jac(self, qr: np.ndarray) -> np.ndarray:
        return self.arm.frame_jacobian(qr, self.fid)

    def newton(self, qr: np.ndarray, rel: np.ndarray, codim: int | None = None):
        """Minimum-norm Gauss–Newton step on the rank condition, moving only joints ``rel``.

        With J = U Σ Vᵀ, u = U[:, 5] and W = V[:, 5:] (the right vectors of σ_min and of the
        null space of a wide J), F = Wᵀ Jᵀ u = (σ_min, 0, …) and D = ∂F/∂q has rows
        D_jk = uᵀ (∂J/∂q_k) w_j, so the step is δq_R = −D_R⁺ F (singular values of D_R below
        1e-8 of its largest dropped). Unlike the gradient of σ_min alone this stays right
        when σ_min meets the structural zero singular values of a wide J (codimension > 1).
        ``codim``: the family's codimension within its pinned slice; the step keeps at most that
        many directions of D_R. (In a slice where a 7-joint arm's family is one equation the
        second row of D_R is nearly dependent; solving it exactly forced steps of radians along
        the wrong joint on Panda's q5 = ±π/2 family, singular values 0.22 and 3e-4, and the
        projection stalled at d = 0.70 instead of 0.040.)

        Returns (σ_min, σ_max, δq_R, U, S, Vᵀ, J)."""
        J = self.jac(qr)
        U, S, Vt = _svd(J)
        k = min(J.shape) - 1
        W = Vt[k:].T
        D = bilinear_dJ(J, U[:, k], W, self.revolute)[:, rel]
        F = np.zeros(W.shape[1])
        F[0] = S[k]
        step = _min_norm_step(D, F, codim)
        self._last_D = D
        return float(S[k]), float(S[0]), step, U, S, Vt, J

    def coverage(self, qr: np.ndarray, U, S, Vt, J, rank_tol: float = 1e-6, sing_tol: float = 1e-7):
        """Tangent analysis at a (near-)singular ``qr``: (corank, local dimension, ‖P_T e_k‖² (n,))."""
        n = self.n
        corank = int(np.sum(S / S[0] <= sing_tol))
        c = max(corank, 1)
        r = 6 - c
        u = U[:, 6 - c :]
        W = Vt[r:].T
        D = np.vstack([bilinear_dJ(J, u[:, a], W, self.revolute) for a in range(c)])
        s = np.linalg.svd(D, compute_uv=False)
        scale = max(float(np.abs(D).max()), 1e-12)
        rk = int(np.sum(s > rank_tol * max(scale, float(S[0]))))
        _, _, Vd = np.linalg.svd(D)
        T = Vd[rk:].T
        return corank, n - rk, np.sum(T**2, axis=1)


class MapFamily:
    """One singular family of an arm (see the module docstring for the tests it carries).

    Attributes:
        name: ``F1``, ``F2``, … (by member count, deterministic).
        joint_names: joint order of the configurations it accepts (the full arm's).
        pinned: joint → tuple of values [rad] it takes on the family.
        branches: ``PinBranch`` per validated combination of pinned values.
        related: joints tied by the remaining condition.
        free: joints the family does not depend on (tangent everywhere).
        dimension: dimension of the family in the mapped joints' space.
        members: (M, nq) member configurations from the search (full joint order).
        closed_form: a fitted closed form of the condition, when one was found
            and validated on independent points, else ``None`` (the numerical
            condition is the test either way).
    """

    #: :class:`~pnskit.avoidance.SingularityDistance` may pass ``radius=`` to :meth:`distance`.
    accepts_radius = True

    def __init__(
        self,
        name: str,
        kin: _Kin,
        joint_names: Sequence[str],
        pinned: dict[str, tuple[float, ...]],
        combos: Sequence[tuple[float, ...]],
        related: Sequence[str],
        dimension: int,
        members: np.ndarray,
        closed_form: str | None = None,
        patterns: Sequence[Sequence[int]] = (),
    ) -> None:
        self.name = name
        self._kin = kin
        self.joint_names = tuple(joint_names)
        self.nq = len(self.joint_names)
        index = {j: i for i, j in enumerate(self.joint_names)}
        mapped = [self.joint_names[i] for i in kin.keep]
        rindex = {j: i for i, j in enumerate(mapped)}
        self.pinned = {j: tuple(float(v) for v in vals) for j, vals in pinned.items()}
        self.combos = [tuple(float(v) for v in c) for c in combos]
        self.related = tuple(related)
        self.free = tuple(j for j in mapped if j not in self.pinned and j not in self.related)
        self.dimension = int(dimension)
        self.members = np.asarray(members, dtype=float).reshape(-1, self.nq)
        self.closed_form = closed_form
        self.patterns = sorted({tuple(int(r) for r in p) for p in patterns})
        self._patterns = np.array(self.patterns, dtype=int).reshape(-1, kin.n)
        pj = list(self.pinned)
        self._pin_full = np.array([index[j] for j in pj], dtype=int)
        self._pin_red = np.array([rindex[j] for j in pj], dtype=int)
        self._rel_red = np.array([rindex[j] for j in self.related], dtype=int)
        self._free_red = np.array([rindex[j] for j in self.free], dtype=int)
        self._combo_arr = np.array(self.combos, dtype=float).reshape(len(self.combos), len(pj))
        self.branches = tuple(PinBranch(tuple((int(self._pin_full[c]), float(v)) for c, v in enumerate(vals)))
                              for vals in self.combos)
        self.subspace = tuple(j for j in self.joint_names if j in self.pinned or j in self.related)
        #: codimension of the family within its pinned slice (equations left for the related joints)
        self.codim = max(1, kin.n - self.dimension - len(self.pinned))
        # the compiled projection's arrays (one branch without pins when there are none)
        self._keep64 = np.ascontiguousarray(kin.keep, dtype=np.int64)
        self._pin64 = np.ascontiguousarray(self._pin_red, dtype=np.int64)
        self._rel64 = np.ascontiguousarray(self._rel_red, dtype=np.int64)
        self._combo_k = np.ascontiguousarray(self._combo_arr if len(self._combo_arr) else np.zeros((1, len(pj))))

    # ----------------------------------------------------------- text
    @property
    def count(self) -> int:
        """Members found by the search."""
        return len(self.members)

    @property
    def condition(self) -> str:
        """The remaining condition, as text."""
        if not self.related:
            return "pins alone (verified singular)"
        if self.closed_form:
            return self.closed_form
        return f"σ_min(J) = 0 over ({', '.join(self.related)})"

    def pins_text(self) -> str:
        return "; ".join(f"{j}∈{{{', '.join(angle_text(v) for v in vals)}}}" for j, vals in self.pinned.items()) or "-"

    def describe(self) -> str:
        return (f"{self.name}: dim {self.dimension}, pinned [{self.pins_text()}], condition [{self.condition}], "
                f"free [{', '.join(self.free) or '-'}], {self.count} members, {len(self.combos)} branch(es)")

    def __repr__(self) -> str:
        return f"MapFamily({self.name}: pinned {self.pins_text()}, related {self.related}, {self.count} members)"

    # ----------------------------------------------------------- numerics
    def _pin_residuals(self, Q: np.ndarray) -> np.ndarray:
        """(N, B) largest wrapped pinned residual per branch [rad] (0 for a family without pins)."""
        if not len(self._pin_full):
            return np.zeros((len(Q), max(len(self.combos), 1)))
        r = np.abs(wrap_angle(Q[:, None, self._pin_full] - self._combo_arr[None, :, :]))
        return r.max(axis=2)

    def lower_bound(self, Q) -> np.ndarray:
        """√Σ_P wrap(q_k − v_k)² to the nearest branch [rad], (N,): a lower bound of :meth:`distance`
        (the projection never moves a pinned joint further than its residual; 0 without pins)."""
        Q = np.atleast_2d(np.asarray(Q, float))
        if not len(self._pin_full):
            return np.zeros(len(Q))
        r = wrap_angle(Q[:, None, self._pin_full] - self._combo_arr[None, :, :])
        return np.sqrt(np.min(np.sum(r * r, axis=2), axis=1))

    def _condition_one(self, qr: np.ndarray, roles: bool, tol: float) -> bool:
        """Steps 2–3 of the membership test at a reduced configuration with the pins snapped."""
        kin = self._kin
        s, smax, step, U, S, Vt, J = kin.newton(qr, self._rel_red, self.codim)
        if float(np.linalg.norm(step)) > tol and s > 1e-12 * smax:
            return False
        if not roles:
            return True
        corank, dim, cov = kin.coverage(qr, U, S, Vt, J)
        if corank != 1 or dim != self.dimension:
            return True  # an intersection or a degenerate point: the condition alone decides
        return self._pattern_match(cov)

    def _pattern_match(self, cov: np.ndarray) -> bool:
        """Whether the tangent coverages ‖P_T e_k‖² fit one of the role patterns seen on the family:
        free ⇒ ≥ 1 − ROLE_TOL, pinned ⇒ ≤ ROLE_TOL, related ⇒ strictly between 1e-9 and 1 − 1e-9."""
        if not len(self._patterns):
            return True
        P = self._patterns
        ok = np.where(P == 0, cov[None, :] >= 1.0 - ROLE_TOL,
                      np.where(P == 1, cov[None, :] <= ROLE_TOL, (cov[None, :] > 1e-9) & (cov[None, :] < 1.0 - 1e-9)))
        return bool(np.any(np.all(ok, axis=1)))

    def contains(self, Q, tol: float = 1e-6, roles: bool = True):
        """Membership test (module docstring): bool for one q (nq,), mask (N,) for Q (N, nq)."""
        one = np.ndim(Q) == 1
        Q = np.atleast_2d(np.asarray(Q, float))
        R = self._pin_residuals(Q)
        out = np.zeros(len(Q), bool)
        for i in range(len(Q)):
            ok_b = np.flatnonzero(R[i] <= tol)
            if not ok_b.size:
                continue
            if not len(self._rel_red):
                out[i] = True
                continue
            for b in ok_b[np.argsort(R[i, ok_b])]:
                qr = self._snap(Q[i], int(b))
                if self._condition_one(qr, roles, tol):
                    out[i] = True
                    break
        return bool(out[0]) if one else out

    def _snap(self, q: np.ndarray, b: int) -> np.ndarray:
        qr = q[self._kin.keep].copy()
        if len(self._pin_red):
            v = self._combo_arr[b]
            qr[self._pin_red] = qr[self._pin_red] - wrap_angle(qr[self._pin_red] - v)
        return qr

    def project(self, q: np.ndarray, b: int, iters: int = PROJECT_ITERS, max_step: float = 0.25, bail: float = np.inf,
                refine: int = REFINE, tangent_tol: float = TANGENT_TOL) -> tuple[np.ndarray, bool]:
        """Foot point of full configuration ``q`` (nq,) on branch ``b``: (foot point in the mapped
        joints (n,), converged).

        Gauss–Newton onto the condition (at most ``iters`` steps of at most ``max_step`` rad), then
        at most ``refine`` tangent corrections so that q − foot is normal to the family (they stop
        once its tangential part is below ``tangent_tol`` [rad]); not converged when the first
        step's length alone exceeds ``bail`` [rad] (module docstring;
        :func:`pnskit.kernel.rank_distance_into`)."""
        q = np.ascontiguousarray(q, dtype=float).reshape(1, self.nq)
        radius = np.array([0.5 * bail])
        foot = np.empty((1, self._kin.n))
        d = self._run(q, radius, iters, max_step, refine, tangent_tol, int(b), foot, seed_radius=0.0)[0]
        return foot[0], bool(np.isfinite(d[0]))

    def _run(self, Q: np.ndarray, radius: np.ndarray, iters: int, max_step: float, refine: int, tangent_tol: float,
             only: int, foot: np.ndarray | None = None, seed_radius: float = SEED_RADIUS
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One call of the compiled projection for validated ``Q`` (N, nq): (d, offset, branch)."""
        kin = self._kin
        N = len(Q)
        d = np.empty(N)
        off = np.empty((N, self.nq))
        br = np.empty(N, dtype=np.int64)
        if foot is None:
            foot = np.empty((N, kin.n))
        rank_distance_into(Q, radius, kin.chain, self._keep64, kin.revolute, self._pin64, self._combo_k, self._rel64,
                           self.codim, iters, max_step, refine, tangent_tol, seed_radius, only, d, off, br, foot)
        return d, off, br

    def distance_into(self, q: np.ndarray, radius: float, off: np.ndarray) -> tuple[float, int]:
        """The control loop's :meth:`distance` of one validated configuration ``q`` (nq,), float64
        and C-contiguous: writes the offset into ``off`` (nq,), returns (d, branch)."""
        kin = self._kin
        d = np.empty(1)
        br = np.empty(1, dtype=np.int64)
        rank_distance_into(q.reshape(1, -1), np.array((float(radius),)), kin.chain, self._keep64, kin.revolute,
                           self._pin64, self._combo_k, self._rel64, self.codim, PROJECT_ITERS, 0.25, REFINE,
                           TANGENT_TOL, SEED_RADIUS, -1, d, off.reshape(1, -1), br, np.empty((1, kin.n)))
        return float(d[0]), int(br[0])

    @property
    def track_size(self) -> int:
        """Length of the buffer :meth:`tracked_distance_into` carries from one query to the next."""
        return track_size(self.nq, self._combo_k.shape[0], self._kin.n)

    def tracked_distance_into(self, q: np.ndarray, radius: float, off: np.ndarray, track: np.ndarray
                              ) -> tuple[float, int]:
        """:meth:`distance_into` tracked over a run (:func:`pnskit.kernel.tracked_distance_into`): the foot
        points of the previous query, kept in ``track`` (:attr:`track_size`, float64, zeros at the start of a
        run), start this one's near q; the other starts are screened :data:`TRACK_SCREENS` a query, in
        rotation. Writes the offset into ``off`` (nq,), returns (d, branch)."""
        kin = self._kin
        d, b, _ = tracked_distance_into(q, float(radius), kin.chain, self._keep64, kin.revolute, self._pin64,
                                        self._combo_k, self._rel64, self.codim, PROJECT_ITERS, 0.25, REFINE,
                                        TANGENT_TOL, SEED_RADIUS, TRACK_SCREENS, track, off)
        return float(d), int(b)

    def distance(self, Q, radius=np.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(d, offset, branch)`` per row of ``Q`` (N, nq): d [rad], offset = q_foot − q (wrapped,
        zero outside P ∪ R), the nearest branch. ``radius`` [rad] (a number or one per row):
        branches whose pinned residual alone is ≥ the best distance so far (or ≥ ``radius``) are
        skipped, and a branch whose first Gauss–Newton step is longer than twice that gives up;
        the nearest foot point of the 1 + 2R starts (q, and q ± :data:`SEED_RADIUS` along each
        related joint); d = inf where no start converged within reach. A function of each row
        alone (module docstring)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, float)))
        radius = np.ascontiguousarray(np.broadcast_to(np.asarray(radius, dtype=float), (len(Q),)))
        d, off, br = self._run(Q, radius, PROJECT_ITERS, 0.25, REFINE, TANGENT_TOL, -1)
        return d, off, br.astype(int)

    # ----------------------------------------------------------- file
    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "pinned": {j: list(v) for j, v in self.pinned.items()},
            "branches": [list(c) for c in self.combos],
            "related": list(self.related),
            "free": list(self.free),
            "dimension": self.dimension,
            "condition": self.condition,
            "closed_form": self.closed_form,
            "role_patterns": [list(p) for p in self.patterns],
            "members": self.members.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict, kin: _Kin, joint_names: Sequence[str]) -> MapFamily:
        pinned = {j: tuple(float(x) for x in v) for j, v in d["pinned"].items()}
        branches = [tuple(float(x) for x in c) for c in d["branches"]]
        members = np.array(d["members"], dtype=float).reshape(-1, len(joint_names))
        name = d["name"]
        # a NaN pin or branch made every distance comparison false (another family was reported nearest)
        for what, values in (("pinned", [x for v in pinned.values() for x in v]),
                             ("branches", [x for c in branches for x in c]), ("members", members.ravel().tolist())):
            if not all(math.isfinite(x) for x in values):
                raise InputError(f"family {name!r}: its {what} have non-finite entries")
        dimension = d["dimension"]
        if isinstance(dimension, bool) or not isinstance(dimension, int) or not 0 <= dimension < len(joint_names):
            raise InputError(f"family {name!r}: dimension must be an integer in [0, {len(joint_names) - 1}], "
                             f"got {dimension!r}")
        return cls(name, kin, joint_names, pinned, branches, d["related"], dimension, members, d.get("closed_form"),
                   d.get("role_patterns", ()))


def model_fingerprint(arm: Arm) -> str:
    """SHA-256 (hex) of the arm's kinematics: joint kinds, placements, axes, frames (rounded to 1e-12)."""
    h = hashlib.sha256()
    m = arm.model
    for i in range(1, m.njoints):
        h.update(m.names[i].encode())
        h.update(m.joints[i].shortname().encode())
        h.update(np.round(m.jointPlacements[i].homogeneous, 12).tobytes())
    for f in m.frames:
        h.update(f.name.encode())
        h.update(np.round(f.placement.homogeneous, 12).tobytes())
    return h.hexdigest()


def default_cache_dir() -> Path:
    """``$PNSKIT_MAP_CACHE`` if set, else ``~/.cache/pnskit/maps``."""
    env = os.environ.get("PNSKIT_MAP_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "pnskit" / "maps"


class SingularMap:
    """The singular families of one arm and task frame, with their tests and distances.

    Built by :func:`~pnskit.singularity.mapper.map_arm`; read with :meth:`load`.

    Attributes:
        families: tuple of :class:`MapFamily`.
        frame: the task frame whose Jacobian was mapped.
        joint_names: joint order of q (the full arm's).
        locked_joints: joints excluded from the map (held at ``lock_values``).
        meta: the search's bookkeeping (starts, seed, rounds, held-out coverage, timings, notes).
    """

    def __init__(self, arm: Arm, mapped_arm: Arm, frame: str, families: Sequence[MapFamily],
                 locked_joints: Sequence[str] = (), lock_values: Sequence[float] = (), meta: dict | None = None,
                 robot: str | None = None) -> None:
        self.arm = arm
        self.mapped_arm = mapped_arm
        self.frame = frame
        self.families = tuple(families)
        self.joint_names = tuple(arm.joint_names)
        self.nq = len(self.joint_names)
        self.locked_joints = tuple(locked_joints)
        self.lock_values = tuple(float(v) for v in lock_values)
        self.meta = dict(meta or {})
        self.robot = robot
        self.names = tuple(f.name for f in self.families)

    # ----------------------------------------------------------- queries
    def __len__(self) -> int:
        return len(self.families)

    def __iter__(self):
        return iter(self.families)

    def __getitem__(self, key):
        if isinstance(key, str):
            for f in self.families:
                if f.name == key:
                    return f
            raise KeyError(f"no family {key!r}; families: {', '.join(self.names)}")
        return self.families[key]

    def _q(self, q) -> np.ndarray:
        from ..validation import as_configuration

        return as_configuration(q, self.nq, self.joint_names)

    def classify(self, q, tol: float = 1e-6) -> list[str]:
        """Names of the families that configuration ``q`` (nq,) lies on, ``[]`` if none."""
        q = self._q(q)
        return [f.name for f in self.families if f.contains(q, tol)]

    def classify_many(self, Q, tol: float = 1e-6) -> dict[str, np.ndarray]:
        """Batched :meth:`classify`: family name → bool mask over the rows of ``Q`` (N, nq)."""
        from ..validation import as_matrix

        Q = as_matrix(Q, self.nq, "Q")
        return {f.name: f.contains(Q, tol) for f in self.families}

    def on_map(self, Q, tol: float = 1e-6) -> np.ndarray:
        """(N,) mask: the row lies on at least one family."""
        masks = self.classify_many(Q, tol)
        return np.any(np.stack(list(masks.values())), axis=0) if masks else np.zeros(len(Q), bool)

    def distance(self, q) -> tuple[str, float, np.ndarray]:
        """``(name, d, direction)`` of the nearest family: d [rad] (eq. 9 in its joints), direction
        the unit joint-space vector toward the foot point (eq. 10; zero on a family)."""
        q = self._q(q)
        names, d, D = self.distance_batch(q[None, :])
        return str(names[0]), float(d[0]), D[0]

    def distance_batch(self, Q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Batched :meth:`distance`: names (N,) object, d (N,) [rad], directions (N, nq)."""
        from ..validation import as_matrix

        Q = as_matrix(Q, self.nq, "Q")
        N = len(Q)
        best = np.full(N, np.inf)
        off = np.zeros((N, self.nq))
        who = np.zeros(N, dtype=int)
        for k, f in enumerate(self.families):
            cand = np.flatnonzero(f.lower_bound(Q) < best)
            if not cand.size:
                continue
            # one compiled call for the family; each row searches within its nearest distance so far
            d, o, _ = f.distance(Q[cand], radius=best[cand])
            better = d < best[cand]
            sel = cand[better]
            best[sel], off[sel], who[sel] = d[better], o[better], k
        safe = np.where(best > 1e-12, best, 1.0)
        D = np.where((best > 1e-12)[:, None] & np.isfinite(best)[:, None], off / safe[:, None], 0.0)
        names = np.array(self.names, dtype=object)[who] if self.families else np.full(N, "", dtype=object)
        return names, best, D  # a map without families: no name, d = inf

    # ----------------------------------------------------------- text
    def rows(self, short: bool = True) -> list[tuple[str, ...]]:
        """One row per family: (family, dim, pinned, condition, free, members, branches); with
        ``short`` the joints are written q1…qn (see :meth:`legend`)."""
        sub = self._short_names() if short else {}

        def s(text: str) -> str:
            for j in sorted(sub, key=len, reverse=True):
                text = text.replace(j, sub[j])
            return text

        return [(f.name, f"{f.dimension}/{self.mapped_arm.nq}", s(f.pins_text()), s(f.condition),
                 s(", ".join(f.free)) or "-", str(f.count), str(len(f.combos))) for f in self.families]

    def _short_names(self) -> dict[str, str]:
        return {j: f"q{i + 1}" for i, j in enumerate(self.joint_names)}

    def legend(self) -> str:
        """``q1 = name1, q2 = name2, …`` for the short names of :meth:`rows`."""
        return ", ".join(f"{v} = {k}" + (" (locked)" if k in self.locked_joints else "")
                         for k, v in self._short_names().items())

    def summary(self) -> str:
        """The map's confidence: held-out coverage, search size, notes."""
        m = self.meta
        lines = []
        if "coverage" in m:
            lines.append(f"coverage of the held-out search: {m['coverage']:.1%} of {m.get('held_out', 0)} singular "
                         f"configurations; {m.get('starts', 0)} starts in {m.get('rounds', 1)} round(s), "
                         f"{m.get('time_s', 0.0):.1f} s")
        lines += [f"note: {n}" for n in m.get("notes", [])]
        return "\n".join(lines)

    def describe(self, short: bool = True) -> str:
        """A compact table in the style of Table 1 (one row per family) and the map's confidence."""
        head = ("family", "dim", "pinned", "condition", "free", "members", "branches")
        rows = [head] + self.rows(short)
        w = [max(len(r[c]) for r in rows) for c in range(len(head))]
        lines = [f"Singular map of {self.arm.model.name}, frame {self.frame}"
                 + (f", locked {', '.join(self.locked_joints)}" if self.locked_joints else "")]
        for r in rows:
            lines.append("  ".join(x.ljust(k) for x, k in zip(r, w, strict=True)).rstrip())
        if short:
            lines.append(self.legend())
        tail = self.summary()
        return "\n".join(lines + ([tail] if tail else []))

    def __repr__(self) -> str:
        return f"SingularMap({self.arm.model.name!r}, frame={self.frame!r}, families={self.names})"

    # ----------------------------------------------------------- file
    def to_dict(self) -> dict:
        return {
            "format": MAP_FORMAT,
            "version": MAP_VERSION,
            "robot": self.robot,
            "model": self.arm.model.name,
            "fingerprint": model_fingerprint(self.arm),
            "frame": self.frame,
            "joint_names": list(self.joint_names),
            "locked_joints": list(self.locked_joints),
            "lock_values": list(self.lock_values),
            "families": [f.to_dict() for f in self.families],
            "meta": self.meta,
        }

    def save(self, path: str | Path) -> Path:
        """Write the map as JSON (format :data:`MAP_FORMAT`, version :data:`MAP_VERSION`); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=1, ensure_ascii=False))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path, arm: Arm | None = None) -> SingularMap:
        """Read a map written by :meth:`save`.

        Args:
            path: the JSON file.
            arm: the arm it belongs to; default: rebuilt from the file's ``robot``
                (a :func:`~pnskit.robots.load_robot` name or URDF path).

        Raises:
            InputError: the file is missing or unreadable, is not JSON, is not a map file
                (a JSON object with ``"format": "pnskit-singular-map"``), has an unknown
                version or lacks a field, or ``arm`` is not the arm it was made for. The
                message names the file and what was expected.
        """
        if not isinstance(path, (str, Path)):
            raise InputTypeError(f"a map's path must be a str or a Path, got {type(path).__name__}")
        path = Path(path)
        data = _read_map_json(path)
        if data.get("format") != MAP_FORMAT:
            raise InputError(f"{path} is not a {MAP_FORMAT} file (format={data.get('format')!r})")
        if data.get("version") != MAP_VERSION:
            raise InputError(f"{path}: map version {data.get('version')!r} is not supported "
                             f"(this pnskit reads {MAP_VERSION})")
        if arm is None:
            robot = data.get("robot")
            if not robot:
                raise InputError(f"{path} names no robot; pass arm=")
            if not isinstance(robot, str):
                raise InputError(f"{path}: its robot must be a robot name or a URDF path, got {robot!r}")
            from ..robots import load_robot

            arm = load_robot(robot)
        missing = [k for k in _MAP_FIELDS if k not in data]
        if missing:
            raise InputError(f"{path}: map file lacks the field(s) {', '.join(missing)} "
                             f"(a {MAP_FORMAT} file of version {MAP_VERSION} has {', '.join(_MAP_FIELDS)})")
        if model_fingerprint(arm) != data["fingerprint"]:
            raise InputError(f"{path} was made for another model ({data['model']!r}, fingerprint "
                             f"{str(data['fingerprint'])[:12]}), not {arm.model.name!r} "
                             f"({model_fingerprint(arm)[:12]})")
        families = data["families"]
        if not isinstance(families, list):
            raise InputError(f"{path}: its families must be a list of family objects, got {families!r:.80}")
        where = "its locked joints, lock values or frame"
        try:
            mapped, keep = reduce_arm(arm, data["locked_joints"], data["lock_values"], data["frame"])
            kin = _Kin(mapped, data["frame"], keep, arm.nq)
            fams = []
            for i, f in enumerate(families):
                where = f"family {i} ({f.get('name', '?') if isinstance(f, dict) else f!r:.40})"
                try:
                    fams.append(MapFamily.from_dict(f, kin, arm.joint_names))
                except InputError as exc:  # a value the family refuses: name the file too
                    raise InputError(f"{path}: {exc}") from None
            where = "the map"
            return cls(arm, mapped, data["frame"], fams, data["locked_joints"], data["lock_values"], data["meta"],
                       data.get("robot"))
        except PnskitError:
            raise
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            what = (f"lacks the field {exc}" if isinstance(exc, KeyError)
                    else f"is malformed ({type(exc).__name__}: {exc})")
            raise InputError(f"{path}: {where} {what} "
                             f"(expected a {MAP_FORMAT} file of version {MAP_VERSION} as SingularMap.save "
                             "writes it)") from None


#: The fields :meth:`SingularMap.load` reads besides ``format``, ``version`` and ``robot``.
_MAP_FIELDS = ("fingerprint", "model", "frame", "locked_joints", "lock_values", "families", "meta")


def _read_map_json(path: Path) -> dict:
    """The JSON object in ``path``; :class:`InputError` naming the file if it cannot be one."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: no such map file (expected a JSON file written by SingularMap.save)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the map file ({exc})") from None
    try:
        data = json.loads(text)
    except RecursionError:
        raise InputError(f"{path} nests its JSON too deeply to be a {MAP_FORMAT} file") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{path} is not JSON (line {exc.lineno}, column {exc.colno}: {exc.msg}); expected "
                         f"a {MAP_FORMAT} file written by SingularMap.save") from None
    if not isinstance(data, dict):
        raise InputError(f"{path} holds a JSON {type(data).__name__}, expected an object "
                         f"(a {MAP_FORMAT} file written by SingularMap.save)")
    return data


#: Appended for the reduction to the name of a frame that a locked joint shares (:func:`reduce_arm`).
_CLASH_TAG = "#locked-joint-name"


def reduce_arm(arm: Arm, locked: Sequence[str], values: Sequence[float], frame: str) -> tuple[Arm, np.ndarray]:
    """The arm with ``locked`` joints frozen at ``values`` and the indices of the kept joints."""
    if not locked:
        return arm, np.arange(arm.nq)
    import pinocchio as pin

    q0 = pin.neutral(arm.model)
    ids = []
    for j, v in zip(locked, values, strict=True):
        k = arm.joint_index(j)
        q0[k] = v
        if arm.model.getJointId(j) in ids:
            raise InputError(f"the locked joints name {j!r} twice: {list(locked)}")
        ids.append(arm.model.getJointId(j))
    if len(ids) >= arm.nq:
        raise InputError(f"the locked joints {list(locked)} are every joint of the arm: none would be mapped")
    model = arm.model
    # A link named as a locked joint (so_arm100's link and joint "gripper"): Pinocchio's reduction looks
    # the joint's frame up by name and raises "Several frames match". Renamed in a copy, restored after.
    clash = [i for i, f in enumerate(model.frames) if f.name in set(locked) and f.type != pin.FrameType.JOINT]
    if clash:
        model = pin.Model(model)
        for i in clash:
            f = model.frames[i]
            f.name += _CLASH_TAG
            model.frames[i] = f
    model = pin.buildReducedModel(model, ids, q0)
    for i, f in enumerate(model.frames):
        if f.name.endswith(_CLASH_TAG):
            f.name = f.name[: -len(_CLASH_TAG)]
            model.frames[i] = f
    mapped = Arm.from_model(model, source=arm.source, end_frame=frame)
    keep = np.array([arm.joint_index(j) for j in mapped.joint_names], dtype=int)
    return mapped, keep
