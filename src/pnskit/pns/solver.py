"""The PNS solver: Parameterization through Null Space (paper, section 4, Figs. 11 and 14).

One :meth:`PNS.step` solves the inverse differential kinematics of a redundant
arm for a commanded twist ``ẋ`` of the task frame:

1. ``J = J(q)`` (6 × m, linear rows first, world-aligned; eq. 1) and its full
   SVD ``J = U Σ Vᵀ``.
2. Detection and handling (eqs. 12–13, :mod:`.handling`): ``σ_crit = ε σ_max``;
   each ``σ_a < 2σ_crit`` → ``σ_a²/(4σ_crit) + σ_crit``.
3. Particular solution ``q̇_p = V_p Σ_mod⁻¹ Uᵀ ẋ`` and the orthonormal
   null-space basis ``N = V[:, p:]`` (``k = m − p`` columns; 2 for the RTR⁶ arm).
4. Criterion (6): ``min ½‖B q̇ − z_r‖²`` over ``q̇ = q̇_p + N t`` with
   ``B = diag(weights)`` and ``z_r = B Σ_j pref_j(q) + z_r,explicit``
   (preferences such as :class:`.ConfigurationControl`, Fig. 10). Its
   unconstrained optimum ``t*`` solves ``(NᵀB²N) t = NᵀB(z_r − B q̇_p)`` in
   closed form (an explicit k×k SPD solve, or ``t = Nᵀ(z_r − q̇_p)`` for B = I) —
   no QP solver is called for it. ``q̇_unc = q̇_p + N t*``.
5. Constraints (:mod:`.constraint`) are evaluated on ``(q, q̇_unc)``; they
   propose rows ``A q̇ = b``, i.e. ``(A N) t = b − A q̇_p`` (eq. 7). Rows are
   taken by decreasing urgency while they add rank to ``A N`` and while the
   budget ``k`` lasts; the others are reported in
   :attr:`StepResult.dropped_constraints` (never an exception mid-trajectory).
6. With rows (or with active velocity boxes) the QP is solved by proxsuite's
   dense ProxQP (:mod:`.qp`), one reused, warm-started solver per problem shape.

What the criterion means. When J is regular, ``{q̇_p + N t}`` is exactly the
solution set of ``J q̇ = ẋ``, so step 4 returns the KKT solution of
``min ½‖Bq̇ − z_r‖² s.t. J q̇ = ẋ`` for any diagonal B > 0 (tested against a
direct KKT solve). Near a singularity the handled ``q̇_p`` is no longer an exact
solution: the affine set is the null-space of the *modified* J through the
damped particular solution, and the criterion is minimised over that set. As
``J N = 0`` the task residual ``‖J q̇ − ẋ‖ = ‖U(ΣΣ_mod⁻¹ − I)Uᵀẋ‖`` is the same
for every t — B, z_r, constraints and boxes never cost task accuracy; only the
σ-handling does. For B ≠ I the particular part is the Euclidean (not the
B-weighted) damped solution; the weighted optimum is then recovered exactly
within the null space, which is what makes the result coincide with the
weighted KKT solution when J is regular.

The envelope (beyond the paper, :mod:`.envelope`, :mod:`.priorities`). A step
that knows its control period — ``step(q, ẋ, qdot_prev=…, dt=…)``, as the
:class:`~pnskit.planner.Planner` calls it — returns a q̇ inside the physical
envelope: ``|q̇_i| ≤ v_i``, ``|q̇_i − q̇_i,prev| ≤ a_i dt`` and
``lower ≤ q + q̇ dt ≤ upper`` (with the braking distance kept, so the box is
never empty along a run). Priorities: envelope > safety rows (joint limits,
safety spheres, the conditioning guard) > the task, which gives way first by a
uniform time-scaling ``ẋ → s ẋ`` (:attr:`StepResult.task_scale`), only then in
least squares. A bare ``step(q, ẋ)`` (no ``dt``) is a kinematic query: only
limits asked for explicitly apply (``velocity_limits=True``).
:meth:`PNS.paper` is the paper's method without any envelope.

Bad input (NaN, inf, wrong shapes) raises ``ValueError`` naming the argument.
Huge but finite ``ẋ``/``z_r`` may overflow in ``Σ_mod⁻¹``; the step is then
re-solved on inputs scaled by ``1/c`` and the result multiplied by ``c``
(exact: the problem is positively homogeneous in ``(ẋ, z_r, b, v_max)`` for
rows that are homogeneous in q̇, such as the joint-limit rows), and finally
saturated at ±``float max`` if it still overflows (``scaled`` / ``saturated``
flags).
"""

from __future__ import annotations

import math
from typing import Callable, Iterable, Sequence

import numpy as np
import scipy.linalg.lapack as _lapack

from ..arm import Arm
from ..validation import as_configuration, as_vector
from .constraint import Constraint, ConstraintRows
from .envelope import Envelope, EnvelopeBox
from .handling import SIGMA_FLOOR, _SVDWorkspace
from .priorities import solve_within_envelope
from .qp import NullSpaceQP, solve_unconstrained

__all__ = ["PNS", "StepResult"]

Preference = Callable[[np.ndarray], np.ndarray]

_NO_LABELS: tuple[str, ...] = ()
_FMAX = np.finfo(float).max
_F64 = np.dtype(np.float64)
_XSHAPE = (6,)
#: Inputs with all |entries| below this take the direct path (no overflow possible there).
_MODERATE = 1e100


def _norm(a: np.ndarray) -> float:
    """Euclidean norm by ``math.hypot`` (C, scaled: no overflow for finite entries, no numpy
    warnings); ``inf`` if an entry is infinite or the norm exceeds the float range, ``nan`` for NaN.
    About 10× cheaper than a numpy reduction on the 6–8 entry vectors of a step."""
    try:
        return math.hypot(*a.tolist())
    except OverflowError:
        return math.inf


def _finite(a: np.ndarray) -> bool:
    """All entries finite (a huge but finite vector whose norm overflows counts as not finite
    here; callers then take the careful path)."""
    return math.isfinite(_norm(a))


def _moderate(a: np.ndarray) -> bool:
    """All entries finite with ``‖a‖ < _MODERATE`` (False for NaN)."""
    return _norm(a) < _MODERATE


def _frozen_false(n: int) -> np.ndarray:
    a = np.zeros(n, dtype=bool)
    a.flags.writeable = False
    return a


class StepResult:
    """Everything one PNS step computed.

    Attributes:
        qdot: (m,) joint velocity [rad/s, m/s for prismatic joints].
        qdot_particular: (m,) ``q̇_p = J⁺_mod ẋ``.
        qdot_unconstrained: (m,) ``q̇_p + N t*`` before constraint rows and boxes.
        null_space_basis: (m, k) ``N``.
        t: (k,) null-space coordinates of the returned ``qdot``.
        singular_values: (p,) singular values of J (unmodified), descending.
        singular_values_modified: (p,) after eq. (13).
        modified: (p,) bool mask, ``σ_a < 2σ_crit`` (eq. 12).
        sigma_crit: ``ε σ_max``.
        active_constraints: labels of the rows enforced.
        dropped_constraints: labels of the rows not enforced (budget or rank).
        drop_reasons: one reason per dropped label: ``"budget"``,
            ``"dependent"`` (adds no rank to A N) or ``"no_null_space_effect"``.
        qp_status: ``"closed_form"`` (no QP needed), ``"proxqp"`` or
            ``"proxqp:<status>…"``.
        qp_iterations: ProxQP iterations.
        infeasible: rows (or the task) had to give way: hard rows over the budget,
            or the envelope forced the least-squares stage.
        box_violation: 0 — the returned q̇ is clipped into the envelope box (kept
            for compatibility; an inconsistent state shows in ``envelope``'s ``+repaired``).
        scaled, saturated: the huge-input path was taken / the result was saturated.
        jacobian, xdot: the inputs of the step (for :attr:`task_error`).
        task_scale: s ∈ [0, 1] of the time-scaled task (1: the full ẋ; in least squares the
            scale the result realises along ẋ).
        envelope: ``""`` (no envelope), ``"inside"`` (the PNS solution already met it),
            or the stage of :mod:`.priorities` that met it (``"null_space"``,
            ``"scaled"``, ``"least_squares"``); ``"+repaired"`` when the state was
            outside the envelope already.
        bounds: ``(lo, hi)`` of the envelope box, or ``None``.

    Fields may share memory (e.g. ``qdot is qdot_particular`` for the plain
    minimum-norm step): copy an array before modifying it in place.
    """

    __slots__ = (
        "qdot", "qdot_particular", "qdot_unconstrained", "null_space_basis", "t",
        "singular_values", "singular_values_modified", "modified", "sigma_crit",
        "active_constraints", "dropped_constraints", "drop_reasons", "qp_status",
        "qp_iterations", "infeasible", "box_violation", "scaled", "saturated",
        "jacobian", "xdot", "rows", "task_scale", "envelope", "bounds",
    )

    def __init__(
        self, qdot, qdot_particular, qdot_unconstrained, null_space_basis, t,
        singular_values, singular_values_modified, modified, sigma_crit,
        active_constraints, dropped_constraints, drop_reasons, qp_status,
        qp_iterations, infeasible, box_violation, scaled, saturated, jacobian, xdot,
        rows=None, task_scale: float = 1.0, envelope: str = "", bounds=None,
    ) -> None:
        self.rows = rows
        self.task_scale = task_scale
        self.envelope = envelope
        self.bounds = bounds
        self.qdot = qdot
        self.qdot_particular = qdot_particular
        self.qdot_unconstrained = qdot_unconstrained
        self.null_space_basis = null_space_basis
        self.t = t
        self.singular_values = singular_values
        self.singular_values_modified = singular_values_modified
        self.modified = modified
        self.sigma_crit = sigma_crit
        self.active_constraints = active_constraints
        self.dropped_constraints = dropped_constraints
        self.drop_reasons = drop_reasons
        self.qp_status = qp_status
        self.qp_iterations = qp_iterations
        self.infeasible = infeasible
        self.box_violation = box_violation
        self.scaled = scaled
        self.saturated = saturated
        self.jacobian = jacobian
        self.xdot = xdot

    @property
    def task_error(self) -> float:
        """``‖J q̇ − ẋ‖`` (computed on access) [m/s and rad/s mixed, Euclidean]."""
        return float(np.linalg.norm(self.jacobian @ self.qdot - self.xdot))

    @property
    def any_modified(self) -> bool:
        """Whether any singular value was propped up (the arm is near a singularity)."""
        return bool(self.modified.any())

    def __repr__(self) -> str:
        return (
            f"StepResult(max|qdot|={float(np.abs(self.qdot).max()):.4g}, sigma_min={self.singular_values[-1]:.3g}, "
            f"modified={int(self.modified.sum())}, active={list(self.active_constraints)}, "
            f"dropped={list(self.dropped_constraints)}, qp={self.qp_status!r})"
        )


class PNS:
    """Inverse differential kinematics by Parameterization through Null Space.

    Args:
        arm: the arm (:func:`pnskit.load_arm`).
        epsilon: ε of eq. (12), ``σ_crit = ε σ_max``.
        weights: diagonal of B (positive, (nq,)); default ones (B = I).
        frame: task frame whose twist is commanded (default ``arm.end_frame``).
        constraints: :class:`~pnskit.pns.constraint.Constraint` objects evaluated every step.
        preferences: callables ``pref(q) -> (nq,)`` joint-velocity preferences
            [rad/s]; summed into ``v_pref``, and ``z_r = B v_pref`` (+ the
            ``z_r`` passed to :meth:`step`).
        velocity_limits, acceleration_limits, position_limits: the envelope
            (module doc). ``None`` (default): on for every step that gives ``dt``
            (a control loop), off for a bare kinematic query. ``True``: always
            (acceleration and position limits then require ``dt``). ``False``: off.
            An (nq,) array: these limits instead of the arm's [rad/s | rad/s²];
            ``position_limits`` takes a ``(lower, upper)`` pair.
        avoid_singularities: add the preferences and constraints of
            :func:`pnskit.avoidance.singularity_avoidance` (paper eqs. 9–11).
        max_rows: row budget (default and maximum ``k = m − p``).
        rank_tol: a row is dropped as dependent when the part of its ``A N``
            row orthogonal to the rows already kept is below ``rank_tol ·‖A_j‖``
            (bounds the amplification of near-dependent rows by ``1/rank_tol``).
        qp_eps: ProxQP absolute tolerance.
        avoidance_options: keyword arguments for ``singularity_avoidance``.
    """

    def __init__(
        self,
        arm: Arm,
        epsilon: float = 1e-3,
        weights: Sequence[float] | None = None,
        frame: str | None = None,
        constraints: Iterable[Constraint] = (),
        preferences: Iterable[Preference] = (),
        velocity_limits: bool | Sequence[float] | None = None,
        avoid_singularities: bool = False,
        max_rows: int | None = None,
        rank_tol: float = 1e-6,
        acceleration_limits: bool | Sequence[float] | None = None,
        position_limits: bool | tuple | None = None,
        qp_eps: float = 1e-12,
        avoidance_options: dict | None = None,
    ) -> None:
        self.arm = arm
        m = arm.nq
        if not (isinstance(epsilon, (int, float)) and math.isfinite(epsilon) and 0 < epsilon < 0.5):
            raise ValueError(f"epsilon must be a finite number in (0, 0.5), got {epsilon!r}")
        self.epsilon = float(epsilon)
        self.frame = arm.end_frame if frame is None else frame
        self._fid = arm.frame_id(self.frame)
        if weights is None:
            w = np.ones(m)
        else:
            w = as_vector(weights, m, "weights", arm.joint_names)
            if np.any(w <= 0):
                bad = [arm.joint_names[i] for i in np.flatnonzero(w <= 0)]
                raise ValueError(f"weights must be positive (B = diag(weights) full rank); not for {bad}")
        self.weights = w
        self._w2 = w * w
        self._unit = bool(np.all(w == 1.0))
        self.constraints: list[Constraint] = list(constraints)
        self.preferences: list[Preference] = list(preferences)
        for c in self.constraints:
            _check_constraint(c)
        if avoid_singularities:
            try:
                from ..avoidance import singularity_avoidance  # noqa: PLC0415 (optional layer)
            except ImportError as exc:
                raise ImportError(
                    "avoid_singularities=True needs pnskit.avoidance.singularity_avoidance, "
                    f"which could not be imported: {exc}"
                ) from exc
            prefs, cons = singularity_avoidance(arm, **(avoidance_options or {}))
            self.preferences.extend(prefs)
            for c in cons:
                _check_constraint(c)
            self.constraints.extend(cons)
        flags = {"velocity_limits": velocity_limits, "acceleration_limits": acceleration_limits,
                 "position_limits": position_limits}
        on = {k: (True if v is None else v) for k, v in flags.items()}
        #: The envelope of a step that gives ``dt`` (:mod:`.envelope`).
        self.envelope = Envelope(arm, velocity=on["velocity_limits"], acceleration=on["acceleration_limits"],
                                 position=on["position_limits"])
        #: Limits asked for explicitly (``True`` or an array): they apply to bare steps too.
        self._explicit = {k for k, v in flags.items() if v is not None and v is not False}
        self._query_envelope = (
            Envelope(arm, velocity=on["velocity_limits"], acceleration=False, position=False)
            if "velocity_limits" in self._explicit else None
        )
        self.velocity_limit = self.envelope.velocity
        self.n_task = 6
        self.p = min(self.n_task, m)
        self.k = m - self.p
        if max_rows is None:
            max_rows = self.k
        if not (0 <= int(max_rows) <= self.k):
            raise ValueError(f"max_rows must be in [0, {self.k}] (the redundancy m − p), got {max_rows}")
        self.max_rows = int(max_rows)
        self.rank_tol = float(rank_tol)
        self.qp = NullSpaceQP(eps_abs=qp_eps)
        # The envelope's QPs (:mod:`.priorities`) are met to 1e-10 and then clipped into the
        # box exactly; a tighter tolerance only costs iterations there.
        self.envelope_qp = NullSpaceQP(eps_abs=1e-10, max_iter=200, max_iter_in=200)
        self._lwork = _SVDWorkspace.lwork(m, self.n_task)
        self._no_mod = _frozen_false(self.p)
        self._m = m
        self._qshape = (m,)
        self._eye_k = np.eye(self.k)
        self._zero_t = np.zeros(self.k)
        self._zero_t.flags.writeable = False
        #: The box without bounds: inequality rows (the guard) but no envelope.
        self._no_box = EnvelopeBox(np.full(m, -np.inf), np.full(m, np.inf))

    @classmethod
    def paper(cls, arm: Arm, **kwargs) -> "PNS":
        """The paper's method as published (eqs. 6–8, 12–13): no speed, acceleration or
        position envelope, even in a control loop. Keyword arguments as for :class:`PNS`."""
        for key in ("velocity_limits", "acceleration_limits", "position_limits"):
            kwargs.setdefault(key, False)
        return cls(arm, **kwargs)

    # ------------------------------------------------------------------ API
    def jacobian(self, q) -> np.ndarray:
        """Task Jacobian at ``q`` (6 × m) of the solver's frame."""
        return self.arm._jacobian_unchecked(self._check_q(q), self._fid)

    def step(
        self,
        q,
        xdot,
        z_r=None,
        constraints: Iterable[Constraint] = (),
        *,
        qdot_prev=None,
        dt: float | None = None,
    ) -> StepResult:
        """One PNS step: joint velocity for the twist ``xdot`` of the task frame at ``q``.

        Args:
            q: configuration (m,).
            xdot: twist of the frame, ``[v (m/s); ω (rad/s)]`` in world-aligned axes, (6,).
            z_r: explicit motion preference of criterion (6), (m,), added to
                ``B Σ pref(q)``; ``None`` with no preferences = weighted minimum norm.
            constraints: extra constraints for this step only.
            qdot_prev: the joint velocity commanded in the previous period
                [rad/s, m/s], for the acceleration limit; ``None`` = at rest.
            dt: the control period [s] the returned q̇ is held for. Given, the
                envelope applies (module doc); omitted, the step is a kinematic query.

        Raises:
            ValueError: non-finite or wrongly shaped ``q``, ``xdot``, ``z_r``,
                ``qdot_prev``; a non-positive ``dt``; explicit acceleration or
                position limits without ``dt``.
        """
        # Validation fast path: right type/shape and a finite (math.hypot) norm, below
        # 1e100 for xdot and z_r; anything else goes through the careful checks, which
        # raise ValueError naming the argument or flag the input as huge (scaled path).
        if not (type(q) is np.ndarray and q.dtype is _F64 and q.shape == self._qshape and _finite(q)):
            q = as_configuration(q, self._m, self.arm.joint_names)
        huge = False
        if not (type(xdot) is np.ndarray and xdot.dtype is _F64 and xdot.shape == _XSHAPE and _moderate(xdot)):
            xdot = as_vector(xdot, self.n_task, "xdot")
            huge = not _moderate(xdot)
        zr = z_r
        if zr is not None:
            if not (type(zr) is np.ndarray and zr.dtype is _F64 and zr.shape == self._qshape and _moderate(zr)):
                zr = as_vector(zr, self._m, "z_r")
                huge = huge or not _moderate(zr)
        if self.preferences:
            v = None
            for pref in self.preferences:
                pv = pref(q)
                if not (type(pv) is np.ndarray and pv.dtype is _F64 and pv.shape == self._qshape and _finite(pv)):
                    pv = np.asarray(pv, dtype=float)
                    pv = as_vector(pv, self._m, f"preference {getattr(pref, 'name', pref)!r} output")
                v = pv if v is None else v + pv
            zb = v if self._unit else self.weights * v
            zr = zb if zr is None else zr + zb
        box = self._box(q, qdot_prev, dt)
        cons = self.constraints
        if constraints:
            extra = list(constraints)
            for c in extra:
                _check_constraint(c)
            cons = cons + extra
        J = self.arm._jacobian_unchecked(q, self._fid)
        if not huge:
            res = self._solve(q, J, xdot, zr, cons, 1.0, box)
            # Plain minimum-norm step: ‖q̇‖ = ‖q̇_p‖ ≤ ‖ẋ‖/σ_crit < 1e100/σ_crit is finite
            # whenever σ_crit > 1e-200, so the output check is only needed otherwise.
            if (res.qdot is res.qdot_particular and res.sigma_crit > 1e-200) or _finite(res.qdot):
                return res
        return self._solve_scaled(q, J, xdot, zr, cons, box)

    # ------------------------------------------------------------- internals
    def _check_q(self, q) -> np.ndarray:
        arr = np.asarray(q, dtype=float)
        if arr.shape == self._qshape and _finite(arr):
            return arr
        return as_configuration(q, self._m, self.arm.joint_names)

    def _box(self, q: np.ndarray, qdot_prev, dt) -> EnvelopeBox | None:
        """The envelope box of this step (``None`` without an envelope)."""
        if dt is None:
            needs = self._explicit & {"acceleration_limits", "position_limits"}
            if needs:
                raise ValueError(f"{' and '.join(sorted(needs))} need the control period: pass dt (and qdot_prev) to step")
            if qdot_prev is not None:
                raise ValueError("qdot_prev is given without dt: the acceleration limit needs the period dt")
            return None if self._query_envelope is None else self._query_envelope.box(q)
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive, finite number of seconds, got {dt!r}")
        if qdot_prev is not None:
            qdot_prev = as_vector(qdot_prev, self._m, "qdot_prev", self.arm.joint_names)
        if self.envelope.empty:
            return None
        return self.envelope.box(q, qdot_prev, float(dt))

    def _solve_scaled(self, q, J, xdot, zr, cons, box=None) -> StepResult:
        """Huge inputs: solve on ``(ẋ, z_r)/c`` and multiply by ``c`` (module doc)."""
        c = float(np.max(np.abs(xdot)))
        if zr is not None:
            c = max(c, float(np.max(np.abs(zr))))
        c = max(c, 1.0)
        sbox = None if box is None else EnvelopeBox(box.lower / c, box.upper / c, box.consistent)
        res = self._solve(q, J, xdot / c, None if zr is None else zr / c, cons, c, sbox)
        with np.errstate(over="ignore", invalid="ignore"):
            for name in ("qdot", "qdot_particular", "qdot_unconstrained", "t"):
                setattr(res, name, getattr(res, name) * c)
            res.box_violation = res.box_violation * c
        res.xdot = xdot
        res.scaled = True
        if not np.isfinite(res.qdot).all():
            res.qdot = np.nan_to_num(res.qdot, nan=0.0, posinf=_FMAX, neginf=-_FMAX)
            res.saturated = True
        if box is not None:
            res.qdot = box.clip(res.qdot)  # the product by c must not round out of the box
            res.bounds = (box.lower, box.upper)
        return res

    def _solve(self, q, J, xdot, zr, cons, scale: float, box: EnvelopeBox | None = None) -> StepResult:
        p = self.p
        # SVD of Jᵀ (Fortran-ordered view of the C-ordered J: no copy): Jᵀ = V Σ Uᵀ,
        # so LAPACK's "u" is V (m × m) and its "vt" is Uᵀ (6 × 6).
        v, s, ut, info = _lapack.dgesvd(J.T, compute_uv=1, full_matrices=1, lwork=self._lwork)
        if info != 0:  # pragma: no cover - finite J converges
            ut_, s, vt_ = np.linalg.svd(J)
            v, ut = vt_.T, ut_.T
        # Eq. (12): σ_crit = ε σ_max; eq. (13) for σ_a < 2σ_crit.
        sc = self.epsilon * s.item(0)
        if sc < SIGMA_FLOOR:
            sc = SIGMA_FLOOR
        if s.item(p - 1) >= 2.0 * sc:
            smod, mask = s, self._no_mod
        else:
            mask = s < 2.0 * sc
            smod = np.where(mask, s * s / (4.0 * sc) + sc, s)
        # q̇_p = V_p Σ_mod⁻¹ Uᵀ ẋ ; N = V[:, p:].
        ux = ut.dot(xdot) if p == self.n_task else ut[:p].dot(xdot)
        qp_ = v[:, :p].dot(ux / smod)
        N = v[:, p:]
        Nt = N.T
        # Unconstrained optimum of criterion (6) in null-space coordinates.
        H = None
        if self._unit:
            if zr is None:
                g = None  # Nᵀq̇_p = 0 exactly (orthogonal columns of V): t* = 0
                t = self._zero_t
                q_unc = qp_
            else:
                # Nᵀq̇_p = 0 (orthogonal columns of V), so g = Nᵀ(q̇_p − z_r) = −Nᵀz_r
                t = Nt.dot(zr)
                g = -t
                q_unc = qp_ + t.dot(Nt)
        else:
            w2 = self._w2
            Ntw2 = Nt * w2
            H = Ntw2.dot(Nt.T)
            g = Ntw2.dot(qp_) if zr is None else Ntw2.dot(qp_) - Nt.dot(self.weights * zr)
            t = solve_unconstrained(H, g)
            q_unc = qp_ + t.dot(Nt)
        qdot = q_unc
        status, iters, infeasible = "closed_form", 0, False
        active = dropped = reasons = _NO_LABELS
        forced = ()
        enforced = None
        box_violation = 0.0

        ineq: list[ConstraintRows] = []
        bounds_of: dict[str, tuple[np.ndarray, float, float]] = {}  # label → (a, b, safe side)
        if cons:
            if g is None:
                g = Nt.dot(qp_)
            if H is None:
                H = self._eye_k
            A_t = b_t = None
            gathered = []
            for c in cons:
                rows = c.rows(q, q_unc)
                if rows is not None and len(rows):
                    rows = _check_rows(rows, self._m, c)
                    (ineq if rows.inequality else gathered).append(rows)
                    _record_sides(rows, bounds_of)
            if gathered:
                A_t, b_t, active, dropped, reasons, forced, enforced = self._select(gathered, N, qp_)
            if A_t is not None:
                sol = self.qp.solve(H, g, A_t, b_t)
                t, status, iters = sol.t, sol.status, sol.iterations
                qdot = qp_ + t.dot(Nt)
                # Beyond the paper's single pass: the rows redistribute motion in the null
                # space and may push *another* joint into its zone, which (8) tested on q̇_unc
                # could not see. Re-test on the constrained q̇ and add the new rows (≤ k passes;
                # only constraints that ask for it with ``recheck = True``, e.g. joint limits).
                recheck = [c for c in cons if getattr(c, "recheck", False)]
                for _ in range(self.k if recheck else 0):
                    extra = _new_rows(recheck, q, qdot, set(active) | set(dropped), self._m)
                    if not extra:
                        break
                    gathered = gathered + extra
                    for r_ in extra:
                        _record_sides(r_, bounds_of)
                    A_t, b_t, active, dropped, reasons, forced, enforced = self._select(gathered, N, qp_)
                    if A_t is None:
                        break
                    sol = self.qp.solve(H, g, A_t, b_t)
                    t, status, iters = sol.t, sol.status, iters + sol.iterations
                    qdot = qp_ + t.dot(Nt)
            if forced:
                # Hard rows that did not fit (more joints at their limits than redundant
                # DOF): the limit wins over the task; reported, never raised.
                qdot = qdot.copy()
                for i, bi in forced:
                    qdot[i] = bi  # rows were formed on the same (scaled) problem
                infeasible = True
                status += "->hard_rows_enforced"
            if enforced is not None and enforced[2]:
                # Kept hard rows q̇_i = b hold to the QP tolerance (~1e-12); set them
                # exactly so a joint at its limit does not creep out by rounding.
                qdot = qdot.copy()
                for i, bi in enforced[2]:
                    qdot[i] = bi
            if ineq:
                labels_in = tuple(lab for r in ineq for lab in r.labels)
                active = tuple(active) + labels_in
        task_scale, env_status, bounds = 1.0, "", None
        if box is not None or ineq:
            A_in = b_in = None
            if ineq:
                A_in = ineq[0].A if len(ineq) == 1 else np.vstack([r.A for r in ineq])
                b_in = ineq[0].b if len(ineq) == 1 else np.concatenate([r.b for r in ineq])
            check = box if box is not None else self._no_box
            tol = 1e-12 * (1.0 + float(np.abs(qdot).max()))
            inside = check.contains(qdot, tol) and (A_in is None or bool(np.all(A_in.dot(qdot) >= b_in - tol)))
            if inside:
                env_status = "inside"
            else:
                # Safety rows become bounds on their safe side (a speed toward a limit or a
                # singularity no larger than the target): q̇ = 0 with the task scaled to 0 then
                # always meets them, and rows dropped for the budget are enforced as bounds too.
                A_eq = b_eq = A_x = b_x = None
                eq_rows, in_rows = [], []
                if enforced is not None:
                    for j in range(len(enforced[1])):
                        lab = active[j] if j < len(active) else None
                        side = bounds_of[lab][2] if lab in bounds_of else 0.0
                        row = (enforced[0][j], float(enforced[1][j]))
                        (in_rows if side else eq_rows).append((row, side))
                for lab in dropped:
                    if lab in bounds_of and bounds_of[lab][2]:
                        a_, b_, side = bounds_of[lab]
                        in_rows.append(((a_, b_), side))
                if eq_rows:
                    A_eq = np.array([r[0][0] for r in eq_rows])
                    b_eq = np.array([r[0][1] for r in eq_rows])
                if in_rows:
                    # side +1: a q̇ ≤ b  ⇔  −a q̇ ≥ −b ;  side −1: a q̇ ≥ b
                    A_b = np.array([-r[1] * r[0][0] for r in in_rows])
                    b_b = np.array([-r[1] * r[0][1] for r in in_rows])
                    A_in = A_b if A_in is None else np.vstack([A_in, A_b])
                    b_in = b_b if b_in is None else np.concatenate([b_in, b_b])
                if forced:
                    A_x = np.zeros((len(forced), self._m))
                    for r, (i, _) in enumerate(forced):
                        A_x[r, i] = 1.0
                    b_x = np.array([bi for _, bi in forced])
                task_M = smod[:, None] * v[:, :p].T
                psol = solve_within_envelope(
                    qp_, N, self.weights, zr, check, task_M, ux, self.envelope_qp,
                    A_eq=A_eq, b_eq=b_eq, A_in=A_in, b_in=b_in, A_extra=A_x, b_extra=b_x,
                )
                qdot, task_scale, env_status = psol.qdot, psol.task_scale, psol.status
                iters += psol.iterations
                if psol.t is not None and psol.t.shape == t.shape:
                    t = psol.t
                status += "->envelope:" + psol.status
                if psol.status == "least_squares":
                    infeasible = True
            if box is not None:
                qdot = box.clip(qdot)
                bounds = (box.lower, box.upper)
                if not box.consistent:
                    env_status += "+repaired"
        return StepResult(
            qdot, qp_, q_unc, N, t, s, smod, mask, sc, active, dropped, reasons,
            status, iters, infeasible, box_violation, False, False, J, xdot,
            None if enforced is None else enforced[:2], task_scale, env_status, bounds,
        )

    def _select(self, gathered: list[ConstraintRows], N: np.ndarray, qp_: np.ndarray):
        """Pick rows by urgency that add rank to ``A N``, within the budget; map them to t."""
        if len(gathered) == 1:
            g0 = gathered[0]
            A, b, urg, labels = g0.A, g0.b, g0.urgency, g0.labels
            hard = (g0.hard,) * len(labels)
        else:
            A = np.vstack([g.A for g in gathered])
            b = np.concatenate([g.b for g in gathered])
            urg = np.concatenate([g.urgency for g in gathered])
            labels = tuple(lab for g in gathered for lab in g.labels)
            hard = tuple(g.hard for g in gathered for _ in g.labels)
        AN = A.dot(N)
        nrows = len(b)
        order = (0,) if nrows == 1 else np.argsort(-urg, kind="stable").tolist()
        AN_rows = AN.tolist()
        A_rows = A.tolist()
        kept: list[int] = []
        basis: list[list[float]] = []
        dropped: list[str] = []
        reasons: list[str] = []
        tol = self.rank_tol
        # Gram–Schmidt on the (k-vector) rows of A N, in plain Python: k = m − p is tiny.
        for j in order:
            scale = math.hypot(*A_rows[j])
            r = AN_rows[j]
            if math.hypot(*r) <= tol * scale:
                dropped.append(labels[j])
                reasons.append("no_null_space_effect")
                continue
            if len(kept) >= self.max_rows:
                dropped.append(labels[j])
                reasons.append("budget")
                continue
            for e in basis:
                c = math.fsum(ri * ei for ri, ei in zip(r, e))
                r = [ri - c * ei for ri, ei in zip(r, e)]
            nr = math.hypot(*r)
            if nr <= tol * scale:
                dropped.append(labels[j])
                reasons.append("dependent")
            else:
                kept.append(int(j))
                basis.append([ri / nr for ri in r])
        forced = ()
        if dropped and any(hard):
            forced = _forced_rows(A_rows, b, hard, labels, set(dropped))
        if not kept:
            return None, None, _NO_LABELS, tuple(dropped), tuple(reasons), forced, None
        exact = _forced_rows(A_rows, b, hard, labels, {labels[j] for j in kept}) if any(hard) else ()
        if len(kept) == len(b) and kept == sorted(kept):
            A_t, b_t = AN, b - A.dot(qp_)
            enforced = (A, b, exact)
        else:
            A_t = AN[kept]
            b_t = b[kept] - A[kept].dot(qp_)
            enforced = (A[kept], b[kept], exact)
        active = labels if len(kept) == len(b) and kept == sorted(kept) else tuple(labels[i] for i in kept)
        return A_t, b_t, tuple(active), tuple(dropped), tuple(reasons), forced, enforced


def _record_sides(rows: ConstraintRows, bounds_of: dict) -> None:
    """``label → (a, b, safe side)`` of the equality rows that declare a safe side."""
    if rows.sides is None or rows.inequality:
        return
    for j, lab in enumerate(rows.labels):
        bounds_of[lab] = (rows.A[j], float(rows.b[j]), float(rows.sides[j]))


def _new_rows(cons, q, qdot, seen: set, m: int) -> list[ConstraintRows]:
    """Rows the constraints propose at ``(q, q̇)`` whose labels are not in ``seen``."""
    out = []
    for c in cons:
        rows = c.rows(q, qdot)
        if rows is None or not len(rows):
            continue
        rows = _check_rows(rows, m, c)
        keep = [i for i, lab in enumerate(rows.labels) if lab not in seen]
        if keep:
            out.append(ConstraintRows(rows.A[keep], rows.b[keep], rows.urgency[keep],
                                      tuple(rows.labels[i] for i in keep), rows.hard, rows.inequality,
                                      None if rows.sides is None else rows.sides[keep]))
    return out


def _forced_rows(A_rows, b, hard, labels, dropped: set) -> tuple[tuple[int, float], ...]:
    """(joint index, velocity) of the dropped hard rows of the form ``q̇_i = b``."""
    out = []
    for j, lab in enumerate(labels):
        if hard[j] and lab in dropped:
            nz = [i for i, a in enumerate(A_rows[j]) if a != 0.0]
            if len(nz) == 1:
                out.append((nz[0], float(b[j]) / A_rows[j][nz[0]]))
    return tuple(out)


def _check_constraint(c) -> None:
    if not callable(getattr(c, "rows", None)):
        raise ValueError(f"constraint {c!r} has no rows(q, qdot_unconstrained) method (Constraint protocol)")


def _check_rows(rows: ConstraintRows, m: int, c) -> ConstraintRows:
    """Shape and finiteness of a constraint's rows (ValueError naming the constraint)."""
    A, b, urg = rows.A, rows.b, rows.urgency
    if not (type(A) is np.ndarray and type(b) is np.ndarray and type(urg) is np.ndarray
            and A.dtype == _F64 and b.dtype == _F64 and urg.dtype == _F64):
        A, b, urg = (np.asarray(v, dtype=float) for v in (A, b, urg))
    name = getattr(c, "name", type(c).__name__)
    k = b.shape[0] if b.ndim == 1 else -1
    if A.shape != (k, m) or urg.shape != (k,):
        raise ValueError(
            f"constraint {name!r} returned rows with A {A.shape}, b {b.shape}, urgency {urg.shape}; "
            f"expected A (k, {m}), b (k,), urgency (k,)"
        )
    if not math.isfinite(_norm(A.ravel()) + _norm(b) + _norm(urg)):
        if not (np.isfinite(A).all() and np.isfinite(b).all() and np.isfinite(urg).all()):
            raise ValueError(f"constraint {name!r} returned non-finite rows")
    labels = rows.labels
    if len(labels) != k:
        if labels:
            raise ValueError(f"constraint {name!r} returned {len(labels)} labels for {k} rows")
        labels = tuple(f"{name}[{i}]" for i in range(k))
    sides = getattr(rows, "sides", None)
    if sides is not None:
        sides = np.asarray(sides, dtype=float)
        if sides.shape != (k,) or not np.isin(sides, (-1.0, 0.0, 1.0)).all():
            raise ValueError(f"constraint {name!r} returned sides {sides!r}; expected (k,) entries in {{-1, 0, 1}}")
    if A is rows.A and b is rows.b and urg is rows.urgency and labels is rows.labels and sides is rows.sides:
        return rows
    return ConstraintRows(A, b, urg, tuple(labels), bool(getattr(rows, "hard", False)),
                          bool(getattr(rows, "inequality", False)), sides)
