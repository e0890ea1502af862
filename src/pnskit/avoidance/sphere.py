"""Radial safety-sphere constraint around the singular manifolds (paper, eq. 11).

A (hyper)sphere of radius d_safe is drawn around the nearest singular point
in the subspace S of each manifold. Condition (11),

    (d < d_safe) ∧ (d_Sᵀ q̇_S > 0),

is tested on the *unconstrained* PNS solution q̇_unc (as condition 8 is for
the joint limits). When it holds, the radial approach speed is scaled down
by one equality row on the linear combination of joint velocities weighted
by d_S (it costs one of the redundant DOF, not |S| of them):

    d_Sᵀ q̇ = s(d) · d_Sᵀ q̇_unc,     s(d) = x(2 − x),  x = (d − d_circ)/(d_safe − d_circ),

(:func:`~.profiles.radial_scaling`): s = 1 with zero slope at d_safe (the row
switches on without a jump of q̇ or q̈), s = 0 at d_circ, so the radial speed
dies out exponentially and the arm stops radially *before* the
"circumvention distance" 0 < d_circ < d_safe. The tangential motion is free:
the arm slides around the singularity.

Switching off without a jump of q̈ (beyond the paper). The row also switches
off when the unconstrained radial speed v = d_Sᵀq̇_unc drops through 0 inside
the sphere. With the literal row (target s·v for v > 0, no row for v ≤ 0) the
target has a kink at v = 0 (slope s on one side, 1 on the other), so q̈ jumps
by (1 − s)·v̇ there. The target
used here is

    b(d, v) = v − (1 − s(d))·h(v) − k_out·max(0, d_circ − d),
    h(v) = v·y(2 − y),  y = clip(v/ε, 0, 1)   (h = 0 for v ≤ 0, h = v for v ≥ ε),

i.e. exactly s·v once v ≥ ε (``smooth_speed``, default 0.05 rad/s) and a C¹
blend below it: b = v and ∂b/∂v = 1 at v = 0, so the row leaves as smoothly
as it enters. ``smooth_speed=0`` restores the literal row. The price is a
creep: at d_circ (s = 0) a slow approach 0 < v < ε keeps
b = v(1 − y)² ≤ (4/27)ε > 0, so the radial stop holds up to
d ≥ d_circ − (4/27)·ε/k_out (1.5e-3 rad with the defaults ε = 0.05 rad/s,
k_out = 5 /s) instead of exactly. In the L2 scenario the blend spreads the
switch-off over ~15 steps: the largest change of q̈ in one step is 0.04 rad/s²
(0.5 rad/s² with the literal row).

Inside d_circ (the start is there, discretisation, or the creep) the
``−k_out (d_circ − d)`` term [rad/s] pushes outward; it vanishes at d_circ
(continuous), and the row is kept there for any v.

Several manifolds: one row per manifold whose sphere is entered and
approached, labelled ``"sphere:<name>"``. A single row on the *nearest*
manifold would jump when the nearest manifold switches (d_S of the new one
points elsewhere); with one row per entered sphere each row switches on at its
own sphere boundary, where s = 1 makes it coincide with the unconstrained
solution, so the switching stays continuous. Rows of overlapping manifolds
that are (nearly) parallel are dropped by the solver as dependent.

Priority (the row budget is the m − n redundant DOF, shared with the
joint-limit rows): urgency = depth into the zone, 1 − x ∈ [0, 1], plus
``urgency_offset``. The default offset −1 puts every sphere row below every
joint-limit row (whose urgency 1 − x lies in [0, 1], :mod:`pnskit.pns.joint_limits`):
joint limits are physical and hard, a singularity is survivable with PNS's
σ-handling (eqs. 12–13) at the price of task accuracy. Among spheres, the
deeper one wins. ``urgency_offset=0`` makes spheres and joint limits compete
by depth alone.

On a manifold (d ≤ ON_SINGULARITY) d_S is undefined and every direction
leads away: no row is emitted for that manifold and its name is reported in
:attr:`SafetySphere.on_singularity`.

Braking-aware sphere (beyond the paper; ``braking=κ`` with the arm's joint
``acceleration`` limits). In a control loop the envelope (speed, acceleration,
position limits; :mod:`pnskit.pns.envelope`) outranks every safety row, so the
paper's row fails where the radial approach is too fast to be stopped at the
acceleration limits before d_circ: the arm passes d_circ with the row
infeasible. The braking-aware row caps the radial speed by what can still be
braked before d_circ,

    d_Sᵀq̇ ≤ v_brake(d) = a (√(dt² + 2 (d − d_circ)/a) − dt)     (d ≥ d_circ),

the discrete-time stopping bound of the envelope's position limits (with dt
unknown, its limit √(2 a (d − d_circ))): a speed below it can be reduced to 0 by
decelerations ≤ a before d − d_circ is used up, even with the step held for dt.
Here a = κ · min_i a_i/|d_S,i| is the radial deceleration a pure radial q̈ = −a d_S
reaches within the joint acceleration limits a_i, of which the fraction κ ∈ (0, 1]
is granted to the sphere (the rest is left for the tangential motion and the
turning of d_S). Inside d_circ, v_brake = −k_out (d_circ − d), the outward push.

The row is then the *stricter* of the two:

    d_Sᵀq̇ ≤ b = min(v_brake(d), b_paper(d, v_unc))    (b_paper only where (11) holds),

and it is an *inequality* row (``ConstraintRows.inequality``): the radial speed
toward the map is a one-sided bound, met in the solver's envelope stage before
the task (which is time-scaled if it must give way), at no cost of the row
budget. So one bound per family within d_safe holds at once (two close
families no longer compete for one redundant DOF), and it is emitted whenever
q is inside a sphere, whether q̇_unc approaches or not: the command the solver
returns can approach where q̇_unc did not (a time-scaled step, the
acceleration box). Where q̇_unc satisfies every bound the step is unchanged
(the paper's solution). ``braking=None`` (the default of this class) is the
paper's row.

Speed cap (with ``braking``; ``slide_speed=None`` leaves it out). The distance
of a :class:`~pnskit.singularity.singular_map.SingularMap` is to a *locally*
nearest point: where another part of the singular set becomes the nearest, d
has a kink and d_S turns at once, so a fast tangential slide becomes a fast
radial approach in one step that no radial row can have braked for (measured on
xArm7: the radial speed jumped from −0.14 to +1.6 rad/s while the arm slid at
d = d_circ with |q̇| ≈ 4 rad/s). The distance itself is 1-Lipschitz, ḋ ≥ −‖q̇_M‖
over the n joints M of the map's families, so the sphere also caps every joint
of M inside d_safe,

    |q̇_j| ≤ V(d)/√n,    V(d) = max(slide_speed, v_brake(d; κ·min_j a_j)),

which bounds the approach to *any* part of the map by what can be braked (above
slide_speed). At d_circ the arm may still slide at ‖q̇_M‖ ≤ slide_speed
(default 0.2 rad/s); an approach at that speed stops within
slide_speed²/(2κ a_min) (6–9 mrad on Panda and xArm7 with κ = 0.5) — the price of not freezing
at d_circ. Inside d_circ V ≥ 2√n·k_out (d_circ − d), room for the outward push.
These are inequality rows too (``sphere_speed:<joint>:upper|lower``); the task is
time-scaled when they bind: near the map the arm slows down.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..pns.constraint import Constraint, ConstraintRows
from ..state import ArmState
from ..validation import as_vector, is_clean_vector
from .distance import ON_SINGULARITY, SingularityDistance, fast_configuration
from .profiles import check_radii, radial_scaling

__all__ = ["SafetySphere"]


class SafetySphere(Constraint):
    """Constraint (protocol :class:`~pnskit.pns.constraint.Constraint`) of eq. (11).

    Args:
        distance: the map's :class:`~.distance.SingularityDistance`.
        d_safe: sphere radius [rad].
        d_circ: circumvention distance [rad], 0 < d_circ < d_safe.
        k_out: outward gain inside d_circ [1/s]: radial speed k_out·(d_circ − d).
        urgency_offset: added to the depth 1 − x (see the module doc).
        smooth_speed: ε of the C¹ switch-off blend [rad/s]; 0 for the literal row.
        braking: κ ∈ (0, 1] of the braking-aware row (module doc), or ``None`` for the
            paper's row (eq. 11).
        acceleration: (nq,) joint acceleration limits [rad/s², m/s²] (``arm.acceleration_limit``);
            required with ``braking``. Non-finite entries are unbounded joints.
        dt: control period [s] of the discrete braking bound (``None``: the continuous one).
        slide_speed: floor of the joint-speed cap V(d) [rad/s] (module doc), ``None``: no cap;
            only with ``braking``.
    """

    name = "singularity_sphere"

    def __init__(
        self,
        distance: SingularityDistance | None = None,
        d_safe: float = 0.3,
        d_circ: float = 0.1,
        k_out: float = 5.0,
        urgency_offset: float = -1.0,
        smooth_speed: float = 0.05,
        braking: float | None = None,
        acceleration=None,
        dt: float | None = None,
        slide_speed: float | None = 0.2,
    ) -> None:
        check_radii(d_safe, d_circ)
        if not (np.isfinite(k_out) and k_out >= 0):
            raise InputError(f"k_out must be a finite rate ≥ 0 [1/s], got {k_out!r}")
        if not np.isfinite(urgency_offset):
            raise InputError(f"urgency_offset must be finite, got {urgency_offset!r}")
        if not (np.isfinite(smooth_speed) and smooth_speed >= 0):
            raise InputError(f"smooth_speed must be a finite speed ≥ 0 [rad/s], got {smooth_speed!r}")
        self.distance = distance if distance is not None else SingularityDistance()
        self.d_safe, self.d_circ = float(d_safe), float(d_circ)
        self.k_out = float(k_out)
        self.urgency_offset = float(urgency_offset)
        self.smooth_speed = float(smooth_speed)
        self.on_singularity: tuple[str, ...] = ()
        if braking is not None:
            if not (isinstance(braking, (int, float, np.floating)) and 0.0 < float(braking) <= 1.0):
                raise InputError(f"braking must be a fraction in (0, 1] (or None), got {braking!r}")
            if acceleration is None:
                raise InputError("braking needs the joint acceleration limits (acceleration=arm.acceleration_limit)")
            acc = np.asarray(acceleration, dtype=float)
            if acc.shape != (self.distance.nq,) or np.any(np.isnan(acc)) or np.any(acc <= 0):
                raise InputError(f"acceleration must be ({self.distance.nq},) positive limits, got {acceleration!r}")
            if dt is not None and not (np.isfinite(dt) and dt > 0):
                raise InputError(f"dt must be a positive number of seconds, got {dt!r}")
            acc = np.where(np.isfinite(acc), acc, np.inf)
            self._inv_acc = 1.0 / acc  # 0 for unbounded joints
        if slide_speed is not None and not (np.isfinite(slide_speed) and slide_speed > 0):
            raise InputError(f"slide_speed must be a positive speed [rad/s] (or None), got {slide_speed!r}")
        self.slide_speed = None if slide_speed is None else float(slide_speed)
        self.braking = None if braking is None else float(braking)
        self.acceleration = None if braking is None else acc
        self.dt = None if dt is None else float(dt)

    def radial_deceleration(self, dS: np.ndarray) -> float:
        """a = κ · min_i a_i/|d_S,i| [rad/s²]: the share κ of the largest deceleration along the unit
        d_S that the joint acceleration limits allow (inf where d_S only moves unbounded joints)."""
        kappa = self.braking
        if kappa is None:
            raise InputError("radial_deceleration is defined for the braking-aware sphere only (braking=κ)")
        m = float(np.max(np.abs(dS) * self._inv_acc))
        return math.inf if m == 0.0 else kappa / m

    def braking_speed(self, d: float, a: float) -> float:
        """v_brake(d) [rad/s] of the module doc: the radial speed toward the map from which a
        deceleration ≤ a stops before d_circ (discrete form with dt); −k_out (d_circ − d) inside d_circ."""
        room = d - self.d_circ
        if room <= 0.0:
            return -self.k_out * (-room)
        if not math.isfinite(a):
            return math.inf
        if self.dt is None:
            return math.sqrt(2.0 * a * room)
        dt = self.dt
        return a * (math.sqrt(dt * dt + 2.0 * room / a) - dt)

    def scaling(self, d) -> np.ndarray:
        """s(d) of the radial row (1 at d_safe, 0 at d_circ)."""
        return radial_scaling(d, self.d_safe, self.d_circ)

    def _h(self, v: np.ndarray) -> np.ndarray:
        """C¹ ramp: 0 for v ≤ 0, v for v ≥ ε, v·y(2 − y) between (y = v/ε)."""
        if self.smooth_speed == 0.0:
            return np.maximum(v, 0.0)
        y = np.clip(v / self.smooth_speed, 0.0, 1.0)
        return np.maximum(v, 0.0) * y * (2.0 - y)

    def target(self, d, v_unc) -> np.ndarray:
        """Radial velocity d_Sᵀq̇ the row imposes [rad/s] (module doc):
        ``v − (1 − s(d))·h(v) − k_out·max(0, d_circ − d)``; = s(d)·v for v ≥ smooth_speed, d ≥ d_circ."""
        d = np.asarray(d, dtype=float)
        v = np.asarray(v_unc, dtype=float)
        return v - (1.0 - self.scaling(d)) * self._h(v) - self.k_out * np.maximum(0.0, self.d_circ - d)

    def _target_scalar(self, d: float, v: float) -> float:
        """:meth:`target` for one row, on Python floats (the control loop's path)."""
        x = (d - self.d_circ) / (self.d_safe - self.d_circ)
        x = 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)
        s = x * (2.0 - x)
        if v <= 0.0:
            h = 0.0
        elif self.smooth_speed == 0.0 or v >= self.smooth_speed:
            h = v
        else:
            y = v / self.smooth_speed
            h = v * y * (2.0 - y)
        push = self.d_circ - d
        return v - (1.0 - s) * h - (self.k_out * push if push > 0.0 else 0.0)

    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray) -> ConstraintRows | None:
        """One row ``d_Sᵀ q̇ = target`` per manifold where (11) holds (or d < d_circ), else ``None``."""
        sd = self.distance
        q = fast_configuration(q, sd.nq, sd.joint_names)
        qdot = qdot_unconstrained
        if not is_clean_vector(qdot, (sd.nq,)):
            qdot = as_vector(qdot_unconstrained, sd.nq, "qdot_unconstrained", sd.joint_names)
        return self._rows(qdot, *sd.query(q, self.d_safe))

    def evaluate(self, state: ArmState, qdot_unconstrained: np.ndarray) -> ConstraintRows | None:
        """:meth:`rows` at the step's state; its distance query is shared through ``state.memo``."""
        return self._rows(qdot_unconstrained, *self.distance.query(state, self.d_safe))

    def _rows(self, qdot: np.ndarray, idx: np.ndarray, d: np.ndarray, off: np.ndarray) -> ConstraintRows | None:
        """The rows of eq. (11) (or the braking rows) for a query within d_safe."""
        sd = self.distance
        if not idx.size:
            self.on_singularity = ()
            return None
        if self.braking is not None:
            return self._braking_rows(idx, d, off, qdot)
        # A handful of manifolds at most: the per-row logic runs on Python floats.
        radial = (off @ qdot).tolist()  # (q_sing − q)ᵀ q̇ = d · (d_Sᵀ q̇)
        on, hit, b, urg = [], [], [], []
        span = self.d_safe - self.d_circ
        for k, (i, dk) in enumerate(zip(idx.tolist(), d.tolist(), strict=True)):
            if dk <= ON_SINGULARITY:
                on.append(sd.names[i])
                continue
            v = radial[k] / dk  # radial speed toward the singularity
            # (11): inside the sphere and approaching; inside d_circ: always (outward push)
            if not (v > 0.0 or dk < self.d_circ):
                continue
            x = (dk - self.d_circ) / span
            x = 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)
            hit.append(k)
            b.append(self._target_scalar(dk, v))
            urg.append((1.0 - x) + self.urgency_offset)
        self.on_singularity = tuple(on)
        if not hit:
            return None
        A = off[hit] / d[hit][:, None]  # rows d_S
        if len(hit) > 1:
            keep = self._independent(np.arange(len(hit)), d[hit], A)
            if len(keep) < len(hit):
                A = A[keep]
                hit = [hit[k] for k in keep]
                b = [b[k] for k in keep]
                urg = [urg[k] for k in keep]
        return ConstraintRows(
            A=A,
            b=np.array(b),
            urgency=np.array(urg),
            labels=tuple(f"sphere:{sd.names[idx[k]]}" for k in hit),
            sides=np.ones(len(hit)),  # safe: approach no faster than the target (d_Sᵀq̇ ≤ b)
        )

    def _braking_rows(self, idx, d, off, qdot) -> ConstraintRows | None:
        """The braking-aware rows (module doc): ``−d_Sᵀq̇ ≥ −b`` for every family within d_safe."""
        sd = self.distance
        radial = (off @ qdot).tolist()
        on, hit, b = [], [], []
        for k, (i, dk) in enumerate(zip(idx.tolist(), d.tolist(), strict=True)):
            if dk <= ON_SINGULARITY:
                on.append(sd.names[i])
                continue
            dS = off[k] / dk
            bk = self.braking_speed(dk, self.radial_deceleration(dS))
            v = radial[k] / dk
            if v > 0.0 or dk < self.d_circ:  # (11) holds (or inside d_circ): the paper's target too
                bk = min(bk, self._target_scalar(dk, v))
            if math.isfinite(bk):
                hit.append(k)
                b.append(bk)
        self.on_singularity = tuple(on)
        if not hit:
            return None
        A = -(off[hit] / d[hit][:, None])  # −d_Sᵀq̇ ≥ −b ⇔ d_Sᵀq̇ ≤ b
        rhs = -np.array(b)
        labels = tuple(f"sphere:{sd.names[idx[k]]}" for k in hit)
        if self.slide_speed is not None:
            cap = self._speed_cap(float(d[hit].min()), np.any(off[hit] != 0.0, axis=0))
            if cap is not None:
                A = np.vstack([A, cap[0]])
                rhs = np.concatenate([rhs, cap[1]])
                labels = labels + cap[2]
        return ConstraintRows(A=A, b=rhs, urgency=np.zeros(len(rhs)), labels=labels, inequality=True)

    def speed_cap(self, d: float, n: int, a: float) -> float:
        """V(d) [rad/s]: the cap on ‖q̇‖ over the n joints of the map at distance d (module doc)."""
        room = d - self.d_circ
        v = self.braking_speed(d, a) if room > 0.0 else 2.0 * math.sqrt(n) * self.k_out * (-room)
        return v if self.slide_speed is None else max(self.slide_speed, v)

    def _speed_cap(self, d: float, joints: np.ndarray):
        """Rows ``|q̇_j| ≤ V(d)/√n`` for the n joints of the map (module doc), or None."""
        sel = np.flatnonzero(joints)
        n = len(sel)
        if not n:
            return None
        if self.braking is None or self.acceleration is None:
            raise InputError("the speed cap is defined for the braking-aware sphere only (braking=κ)")
        a = self.braking * float(np.min(self.acceleration[sel]))
        c = self.speed_cap(d, n, a) / math.sqrt(n)
        if not math.isfinite(c):
            return None
        A = np.zeros((2 * n, self.distance.nq))
        A[np.arange(n), sel] = -1.0
        A[n + np.arange(n), sel] = 1.0
        names = self.distance.joint_names
        labels = tuple(f"sphere_speed:{names[j] if names else j}:{side}" for side in ("upper", "lower") for j in sel)
        return A, np.full(2 * n, -c), labels

    #: Rows whose directions d_S meet at |cos| above this are one approach, not two:
    #: nested manifolds (A3 ⊂ W0) give nearly parallel d_S, and two such rows would
    #: amplify t by 1/sin(angle). Only the nearest of them (smallest d) is kept.
    PARALLEL_COS = 0.9

    def _independent(self, hit: np.ndarray, d: np.ndarray, dS: np.ndarray) -> np.ndarray:
        """The rows of ``hit``, nearest first, without near-parallel repeats."""
        order = hit[np.argsort(d[hit], kind="stable")]
        kept: list[int] = []
        for i in order.tolist():
            if all(abs(float(dS[i] @ dS[j])) < self.PARALLEL_COS for j in kept):
                kept.append(i)
        return np.array(sorted(kept), dtype=int)

    def __repr__(self) -> str:
        extra = "" if self.braking is None else f", braking={self.braking}"
        return f"SafetySphere(d_safe={self.d_safe}, d_circ={self.d_circ}{extra}, manifolds={len(self.distance.names)})"
