"""Radial safety-sphere constraint around the singular manifolds (paper, eq. 11), braking-aware.

A (hyper)sphere of radius d_safe is drawn around the nearest singular point in the subspace S
of each manifold. Condition (11),

    (d < d_safe) ∧ (d_Sᵀ q̇ > 0),

is tested on the *unconstrained* PNS solution q̇_unc (as condition 8 is for the joint limits).

**The paper's row** (``braking=None``). When (11) holds, the radial approach speed is scaled
down on the linear combination of joint velocities weighted by d_S (one of the redundant DOF,
not |S| of them):

    d_Sᵀ q̇ ≤ b(d, v),   b = v − (1 − s(d))·h(v) − k_out·max(0, d_circ − d),   v = d_Sᵀq̇_unc,

with s(d) = x(2 − x), x = (d − d_circ)/(d_safe − d_circ) (:func:`~.profiles.radial_scaling`):
s = 1 with zero slope at d_safe, s = 0 at d_circ, so the radial speed dies out before the
"circumvention distance". ``h(v)`` is a C¹ ramp (``smooth_speed`` ε: h = 0 for v ≤ 0, h = v for
v ≥ ε), so the row also switches *off* without a jump of q̈ (the literal row, ε = 0, has a kink at
v = 0); the price is a creep of at most (4/27)·ε/k_out inside d_circ. Inside d_circ the
``−k_out (d_circ − d)`` term pushes outward. In the paper's step (no envelope) the row is eq. (7):
an equality at b, taken by urgency ``1 − x + urgency_offset`` (the default −1 puts every sphere
row below every joint-limit row) within the redundancy budget; in a control step it is the bound
``d_Sᵀq̇ ≤ b``. On a manifold (d ≤ ON_SINGULARITY) d_S is undefined: no row, and the manifold's
name is reported in the step's diagnostics (``"singularity_sphere.on"``).

**The braking-aware sphere** (``braking=κ``, the default of
:func:`~.defaults.singularity_avoidance` on every arm; beyond the paper). In a control loop the
envelope (speed, acceleration and position limits; :mod:`pnskit.pns.envelope`) outranks every
safety row, so a profile of d alone fails where the approach is too fast to be stopped at the
acceleration limits before d_circ. Two kinds of rows make the map distance *invariant* the way
the envelope makes the joint range invariant:

1. **Radial braking rows** (one per family within d_safe, inequalities of the step QP):

       d_Sᵀq̇ ≤ v_brake(d − d_circ; a_r)                    (safety),
       d_Sᵀq̇ ≤ b(d, v)   where b(d, v) < v_brake            (soft, ``sphere_profile:<family>``),
       v_brake(h; a) = a (√(dt² + 2h/a) − dt),    a_r = κ · min_i a_i/|d_S,i|,

   the first the discrete stopping bound of the envelope's position limits (:mod:`pnskit.pns.envelope`):
   from a radial speed below it, decelerations ≤ a_r stop the approach before d_circ, with the
   command held for dt. They let the arm slide around the map at speed. The second is the paper's
   profile, below the task as the paper's sphere rows take only the redundancy (eq. 7's budget): b is
   relative to the unconstrained command's radial speed v, and where the speed cap made the step differ
   from that command, a safety row of it outranked the task (a Panda path never nearer than 0.37 rad to
   the map was left by 19.7 mm; 0.023 mm as a soft row). The invariance argument needs the braking row
   and the cap only. Inside d_circ (a start
   there, e.g. the singular home pose) the outward push ``d_Sᵀq̇ ≤ −k_out (d_circ − d)`` is a
   *soft* row, below the task: the null space leaves the map while the task waits, and E is not
   pushed off its path to do it (near d = 0 the direction d_S is not even defined). From
   d ≥ f·d_circ on, ``d_Sᵀq̇ ≤ 0`` (no deeper) is a safety row: a ratchet, so that what slipped
   inside d_circ (a step's rounding, the nearest family changing) or what the push brought out
   past f·d_circ does not go back in.

2. **The speed cap** (box tightenings, no QP row): every joint j of the map's joints M (the union
   of the families' subspaces, n of them) is capped,

       |q̇_j| ≤ c(d) = max(v_esc, v_brake(d − d_f; a_c)) / √n,    a_c = κ_c √n · min_{j∈M} a_j,

   with d the distance to the nearest family, ``v_esc`` (``escape_speed``, 0.2 rad/s) the speed
   at which the null space may always move (so that a start on the map can leave it) and the
   braking target ``d_f = f·d_circ + v_esc²/(2 a_c) + v_esc·dt`` (f = ``floor``, 0.9). The
   argument is the envelope's: the distance to a set is 1-Lipschitz, ``|ḋ| ≤ ‖q̇_M‖ ≤ √n c(d)``.
   Above d_f, one step moves d by at most ``v_brake(h) dt ≤ h`` (h = d − d_f) and ``c`` falls by
   at most ``a_c dt/√n = κ_c min a_j dt``, a share κ_c of what the acceleration box grants every
   joint (the rest is left for the radial rows and for keeping the path while braking), so from
   a state that met the cap the next cap is reachable (braking toward 0 is in the box); the
   approach arrives at d_f at no more than v_esc and, braking at a_c, stops within
   ``v_esc²/(2 a_c) + v_esc dt`` of it: d ≥ f·d_circ, second order in the step — the escape
   speed's creep is accounted in d_f, none lets an approach through f·d_circ. The cap binds only
   where it is below the joints' own limits: it is emitted within ``d < d_f + ‖v_M‖²/(2 a_c) +
   ‖v_M‖ dt``. Unlike the radial rows it does not depend on d_S, so it also holds where the
   nearest point of the map jumps (another part of the singular set becomes the nearest;
   measured on xArm7, a tangential slide at 4 rad/s became a 1.6 rad/s radial approach in one
   step).

Caveat: the invariance argument holds for a true distance. The nonlinear families (the wrist
families of the complete map, a :class:`~pnskit.singularity.singular_map.SingularMap`'s rank
condition) report the distance to a Gauss–Newton foot point, an upper bound of the true one
(:mod:`.distance`): the guarantee is then on the reported distance.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..kernel.sphere_rows import ROW_SAFETY, sphere_step_into
from ..pns.constraint import SAFETY, SOFT, Constraint, Rows
from ..state import ArmState
from ..validation import as_vector, is_clean_vector
from .distance import ON_SINGULARITY, SingularityDistance, fast_configuration
from .profiles import braking_speed, check_radii, radial_scaling

__all__ = ["SafetySphere"]

#: The cap brakes at κ_c = CAP_SHARE·κ of the joints' acceleration limits: with the radial rows'
#: κ it leaves a share of the acceleration for keeping the path while both brake near d_circ.
CAP_SHARE = 0.5
#: The key of the step's diagnostics with the manifolds q lies on (d_S undefined there).
ON_KEY = "singularity_sphere.on"


class SafetySphere(Constraint):
    """Constraint (protocol :class:`~pnskit.pns.constraint.Constraint`) of eq. (11) (module doc).

    Args:
        distance: the map's :class:`~.distance.SingularityDistance`.
        d_safe: sphere radius [rad].
        d_circ: circumvention distance [rad], 0 < d_circ < d_safe.
        k_out: outward gain inside d_circ [1/s]: radial speed k_out·(d_circ − d).
        urgency_offset: added to the depth 1 − x of the paper's rows (eq. 7's budget).
        smooth_speed: ε of the C¹ switch-off blend [rad/s]; 0 for the literal row.
        braking: κ ∈ (0, 1] of the radial braking rows (module doc), or ``None`` for the paper's
            row (eq. 11) alone.
        acceleration: (nq,) joint acceleration limits [rad/s², m/s²] (``arm.acceleration_limit``);
            required with ``braking``. Non-finite entries are unbounded joints.
        speed_cap: with ``braking``, the speed cap of the module doc (the invariant).
        floor: f ∈ (0, 1): the cap keeps d ≥ f·d_circ.
        escape_speed: v_esc [rad/s], the speed over the map's joints the cap always allows.
    """

    name = "singularity_sphere"
    trusted = True  # rows built here, well formed by construction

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
        speed_cap: bool = True,
        floor: float = 0.9,
        escape_speed: float = 0.2,
    ) -> None:
        check_radii(d_safe, d_circ)
        if not (np.isfinite(k_out) and k_out >= 0):
            raise InputError(f"k_out must be a finite rate ≥ 0 [1/s], got {k_out!r}")
        if not np.isfinite(urgency_offset):
            raise InputError(f"urgency_offset must be finite, got {urgency_offset!r}")
        if not (np.isfinite(smooth_speed) and smooth_speed >= 0):
            raise InputError(f"smooth_speed must be a finite speed ≥ 0 [rad/s], got {smooth_speed!r}")
        if not (isinstance(floor, (int, float)) and 0.0 < float(floor) < 1.0):
            raise InputError(f"floor must be a fraction of d_circ in (0, 1), got {floor!r}")
        self.distance = distance if distance is not None else SingularityDistance()
        self.d_safe, self.d_circ = float(d_safe), float(d_circ)
        self.k_out = float(k_out)
        self.urgency_offset = float(urgency_offset)
        self.smooth_speed = float(smooth_speed)
        self.floor = float(floor)
        if not (isinstance(escape_speed, (int, float)) and math.isfinite(escape_speed) and escape_speed > 0):
            raise InputError(f"escape_speed must be a positive speed [rad/s], got {escape_speed!r}")
        self.escape_speed = float(escape_speed)
        self.braking: float | None = None
        self.acceleration: np.ndarray | None = None
        self.speed_cap = False
        if braking is not None:
            if not (isinstance(braking, (int, float, np.floating)) and 0.0 < float(braking) <= 1.0):
                raise InputError(f"braking must be a fraction in (0, 1] (or None), got {braking!r}")
            if acceleration is None:
                raise InputError("braking needs the joint acceleration limits (acceleration=arm.acceleration_limit)")
            acc = np.asarray(acceleration, dtype=float)
            if acc.shape != (self.distance.nq,) or np.any(np.isnan(acc)) or np.any(acc <= 0):
                raise InputError(f"acceleration must be ({self.distance.nq},) positive limits, got {acceleration!r}")
            self.braking = float(braking)
            self.acceleration = np.where(np.isfinite(acc), acc, np.inf)
            self._inv_acc = 1.0 / self.acceleration  # 0 for unbounded joints
            self.speed_cap = bool(speed_cap)
        self._map_joints = self._union_of_subspaces()
        # constants of the speed cap, computed once (the control loop reads them every step)
        M = self._map_joints
        self._cap_A = np.zeros((len(M), self.distance.nq))
        self._cap_A[np.arange(len(M)), M] = 1.0
        self._cap_A.flags.writeable = False
        names = self.distance.joint_names
        self._cap_labels = tuple(f"sphere_cap:{names[j]}" for j in M)
        self._cap_a = self.cap_deceleration() if self.speed_cap else math.inf
        self._map_joints_list = [int(j) for j in M]
        self._map_acc_list = [float(self.acceleration[j]) for j in M] if self.acceleration is not None else []
        self._radius_key = (id(self), "state_radius")
        self._row_labels = tuple(f"sphere:{n}" for n in self.distance.names)
        self._escape_labels = tuple(f"sphere_escape:{n}" for n in self.distance.names)
        self._profile_labels = tuple(f"sphere_profile:{n}" for n in self.distance.names)
        # the lower bound of every braking row (−inf), shared read-only by the rows of every step
        self._no_lower = np.full(2 * len(self.distance.names), -math.inf)
        self._no_lower.flags.writeable = False
        self._radius: dict[tuple[bytes, float | None], float] = {}  # cap_radius per (limits, dt): pure
        self._limits_memo: dict[tuple[bytes, float | None], tuple[float, list[float]]] = {}
        self._cap_targets: dict[float | None, float] = {}  # cap_target per dt: pure

    def _union_of_subspaces(self) -> np.ndarray:
        """Indices of the joints the map's distance depends on (M of the module doc)."""
        names = self.distance.joint_names
        involved: set[str] = set()
        for m in self.distance.manifolds:
            involved |= set(getattr(m, "subspace", names))
        return np.array([i for i, j in enumerate(names) if j in involved], dtype=int)

    # ------------------------------------------------------------------ profiles
    def radial_deceleration(self, dS: np.ndarray) -> float:
        """a_r = κ · min_i a_i/|d_S,i| [rad/s²]: the share κ of the largest deceleration along the unit
        d_S that the joint acceleration limits allow (inf where d_S only moves unbounded joints)."""
        if self.braking is None:
            raise InputError("radial_deceleration is defined for the braking-aware sphere only (braking=κ)")
        m = float(np.max(np.abs(dS) * self._inv_acc))
        return math.inf if m == 0.0 else self.braking / m

    def braking_speed(self, d: float, a: float, dt: float | None = None) -> float:
        """The radial bound v_brake(d − d_circ; a) [rad/s]; −k_out (d_circ − d) inside d_circ."""
        room = d - self.d_circ
        if room <= 0.0:
            return -self.k_out * (-room)
        return braking_speed(room, a, dt)

    def cap_deceleration(self) -> float:
        """a_c = κ_c √n · min_{j∈M} a_j [rad/s²] of the speed cap, κ_c = CAP_SHARE·κ (module doc)."""
        if self.acceleration is None or self.braking is None:
            raise InputError("the speed cap is defined for the braking-aware sphere only (braking=κ)")
        M = self._map_joints
        if not len(M):
            return math.inf
        return CAP_SHARE * self.braking * math.sqrt(len(M)) * float(np.min(self.acceleration[M]))

    def cap_target(self, dt: float | None = None) -> float:
        """d_f [rad]: where the cap has braked the approach down to the escape speed (module doc)."""
        v = self.escape_speed
        return self.floor * self.d_circ + v * v / (2.0 * self._cap_a) + v * (dt or 0.0)

    def _target(self, dt: float | None) -> float:
        """:meth:`cap_target`, kept per ``dt`` (a pure function of the sphere's constants)."""
        target = self._cap_targets.get(dt)
        if target is None:
            target = self._cap_targets[dt] = self.cap_target(dt)
        return target

    def joint_cap(self, d: float, dt: float | None = None) -> float:
        """c(d) [rad/s]: the cap on every joint of the map at distance d (module doc)."""
        n = max(len(self._map_joints), 1)
        brake = braking_speed(d - self._target(dt), self._cap_a, dt)
        return max(self.escape_speed, brake) / math.sqrt(n)

    def joint_speed_caps(self, Q, velocity_limit: np.ndarray, dt: float | None = None) -> np.ndarray:
        """The speed cap along configurations: (N, nq) [rad/s], ``c(d(q))`` (:meth:`joint_cap`) on the map's
        joints where the nearest family is within :meth:`cap_radius` (there the cap can bind), ``inf``
        elsewhere and on the other joints (all ``inf`` without the cap). For a planner to time a path
        inside what this sphere lets a step do (``pnskit.plan.plan_motion``'s ``speed_cap``).

        Args:
            Q: (N, nq) configurations.
            velocity_limit: (nq,) the joints' speed limits (the cap's zone depends on them).
            dt: the control period [s] the cap is evaluated at (None: continuous time).
        """
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.distance.nq:
            raise InputError(f"Q must have shape (N, {self.distance.nq}), got {Q.shape}")
        caps = np.full(Q.shape, np.inf)
        if not self.speed_cap or not len(self._map_joints):
            return caps
        radius = self.cap_radius(velocity_limit, dt)
        for i, q in enumerate(Q):
            _, d, _ = self.distance.query(q, radius)
            if len(d):
                caps[i, self._map_joints] = self.joint_cap(float(np.min(d)), dt)
        return caps

    def cap_radius(self, velocity_limit: np.ndarray | None, dt: float | None) -> float:
        """Distance below which the cap can bind [rad]: where c(d)·√n falls below ‖v_M‖."""
        if not self.speed_cap:
            return 0.0
        if velocity_limit is None:
            return math.inf
        key = (np.asarray(velocity_limit, dtype=float).tobytes(), dt)
        radius = self._radius.get(key)
        if radius is None:
            radius = self._radius[key] = self._cap_radius(np.asarray(velocity_limit, dtype=float), dt)
        return radius

    def _cap_radius(self, velocity_limit: np.ndarray, dt: float | None) -> float:
        v = velocity_limit[self._map_joints]
        vm = float(np.sqrt(np.sum(np.where(np.isfinite(v), v, 1e3) ** 2)))
        a = self.cap_deceleration()
        return self.cap_target(dt) + vm * vm / (2.0 * a) + vm * (dt or 0.0)

    def _state_limits(self, velocity_limit: np.ndarray, dt: float | None) -> tuple[float, list[float]]:
        """``(cap_radius(velocity_limit, dt), the map joints' speed limits as floats)`` for
        :meth:`_state_radius`, kept per (limits, dt) (pure functions of them)."""
        vl = np.asarray(velocity_limit, dtype=float)
        key = (vl.tobytes(), dt)
        hit = self._limits_memo.get(key)
        if hit is None:
            v = vl.tolist()
            hit = self._limits_memo[key] = (self.cap_radius(vl, dt), [v[j] for j in self._map_joints_list])
        return hit

    def query_radius(self, velocity_limit: np.ndarray | None, dt: float | None = None) -> float:
        """The radius the distance is queried with for any state [rad]: d_safe, or the speed cap's
        whole zone."""
        return max(self.d_safe, self.cap_radius(velocity_limit, dt))

    def state_radius(self, state: ArmState) -> float:
        """The radius this step's query needs [rad]: d_safe, or where the cap could bind for the
        fastest the map's joints can move in this step (``|q̇_prev| + a dt``, within their speed
        limits): ``d_f + v²/(2 a_c) + v dt``. A function of the state alone, so the force and the
        sphere ask the same radius and share one evaluation."""
        memo = state.memo
        radius = memo.get(self._radius_key)
        if radius is None:
            radius = memo[self._radius_key] = self._state_radius(state)
        return radius

    def _state_radius(self, state: ArmState) -> float:
        dt = state.dt
        vmax, v_lim = self._state_limits(state.arm.velocity_limit, dt)
        if not self.speed_cap or dt is None or self.acceleration is None:
            return max(self.d_safe, vmax if self.speed_cap else 0.0)
        prev = None if state.qdot_prev is None else state.qdot_prev.tolist()
        v2 = 0.0
        for j, a, lim in zip(self._map_joints_list, self._map_acc_list, v_lim, strict=True):  # plain floats
            reach = a * dt + (abs(prev[j]) if prev is not None else 0.0)
            c = reach if reach < lim else lim
            v2 += c * c  # correctly rounded (x ** 2 is libm's pow), as the one-call step computes it
        v = math.sqrt(v2)
        need = self._target(dt) + v2 / (2.0 * self._cap_a) + v * dt
        return max(self.d_safe, min(need, vmax))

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
        """The paper's bound b(d, v) on d_Sᵀq̇ [rad/s] (module doc); = s(d)·v for v ≥ smooth_speed, d ≥ d_circ."""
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

    # ------------------------------------------------------------------ rows
    def rows(self, q: np.ndarray, qdot_unconstrained: np.ndarray, dt: float | None = None,
             velocity_limit: np.ndarray | None = None) -> Rows | list[Rows] | None:
        """The rows at ``q`` for the unconstrained solution (module doc), or ``None``; ``dt`` [s] is
        the control period of the braking bounds (``None``: their continuous form)."""
        sd = self.distance
        q = fast_configuration(q, sd.nq, sd.joint_names)
        qdot = qdot_unconstrained
        if not is_clean_vector(qdot, (sd.nq,)):
            qdot = as_vector(qdot_unconstrained, sd.nq, "qdot_unconstrained", sd.joint_names)
        rows, _ = self._rows(qdot, dt, *sd.query(q, self.query_radius(velocity_limit, dt)))
        return rows

    def evaluate(self, state: ArmState, qdot_unconstrained: np.ndarray) -> Rows | list[Rows] | None:
        """:meth:`rows` at the step's state (its ``dt``); the distance query is shared through
        ``state.memo``, the manifolds q lies on go to ``state.diagnostics``."""
        rows, on = self._rows(qdot_unconstrained, state.dt, *self.distance.query(state, self.state_radius(state)))
        if on:
            state.diagnostics[ON_KEY] = on
        return rows

    def _rows(self, qdot: np.ndarray, dt: float | None, idx: np.ndarray, d: np.ndarray, off: np.ndarray
              ) -> tuple[Rows | list[Rows] | None, tuple[str, ...]]:
        """The rows of a query within the zone, and the manifolds q lies on."""
        if not idx.size:
            return None, ()
        names = self.distance.names
        on = tuple([names[i] for i, dk in zip(idx.tolist(), d.tolist(), strict=True) if dk <= ON_SINGULARITY])
        if self.braking is None:
            return self._paper_rows(qdot, idx, d, off), on
        parts, c = self._braking_rows(qdot, dt, idx, d, off)
        cap = self._cap_of(c) if self.speed_cap else None
        if cap is not None:
            parts.append(cap)
        return (parts or None), on

    def _paper_rows(self, qdot: np.ndarray, idx: np.ndarray, d: np.ndarray, off: np.ndarray) -> Rows | None:
        """The rows of eq. (11) where it holds (or d < d_circ), with the paper's urgency."""
        names = self.distance.names
        radial = (off @ qdot).tolist()  # (q_sing − q)ᵀ q̇ = d · (d_Sᵀ q̇)
        hit, b, urg = [], [], []
        span = self.d_safe - self.d_circ
        for k, dk in enumerate(d.tolist()):
            if dk <= ON_SINGULARITY or dk >= self.d_safe:
                continue
            v = radial[k] / dk  # radial speed toward the singularity
            if not (v > 0.0 or dk < self.d_circ):  # (11), or inside d_circ: always (outward push)
                continue
            x = (dk - self.d_circ) / span
            x = 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)
            hit.append(k)
            b.append(self._target_scalar(dk, v))
            urg.append((1.0 - x) + self.urgency_offset)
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
        return Rows.at_most(A, np.array(b), tuple(f"sphere:{names[idx[k]]}" for k in hit), SAFETY, np.array(urg))

    def _braking_rows(self, qdot: np.ndarray, dt: float | None, idx, d, off) -> tuple[list[Rows], float]:
        """``d_Sᵀq̇ ≤ min(v_brake, b_paper)`` for every family within d_safe; inside d_circ the soft
        outward push, and ``d_Sᵀq̇ ≤ 0`` from f·d_circ on (module doc) — and the speed cap c(d_min)
        of :meth:`joint_cap` (NaN without the cap): one compiled pass,
        :func:`pnskit.kernel.sphere_rows.sphere_step_into`."""
        k, n = off.shape
        A, b = np.empty((2 * k, n)), np.empty(2 * k)
        kind, family = np.empty(2 * k, np.int64), np.empty(2 * k, np.int64)
        cap = np.empty(1)
        n_cap = len(self._map_joints) if self.speed_cap else 0
        r = sphere_step_into(d, off, qdot, self._inv_acc, ON_SINGULARITY, self.d_safe, self.d_circ, self.floor,
                             self.k_out, self.braking, self.smooth_speed, -1.0 if dt is None else float(dt),
                             self._target(dt) if n_cap else 0.0, self._cap_a, self.escape_speed, n_cap,
                             A, b, kind, family, cap)
        return self._grouped(r, idx, A, b, kind, family), float(cap[0])

    def _grouped(self, r: int, idx: np.ndarray, A: np.ndarray, b: np.ndarray, kind: np.ndarray,
                 family: np.ndarray) -> list[Rows]:
        """The kernel's ``r`` radial rows as :class:`Rows`, one per level (safety, then soft)."""
        if r == 0:
            return []
        fam = idx[family[:r]].tolist()
        kinds = kind[:r].tolist()
        lower = self._no_lower[:r] if r <= len(self._no_lower) else np.full(r, -math.inf)
        names = (self._row_labels, self._escape_labels, self._profile_labels)  # by kind (ROW_SAFETY, …)
        first = kinds[0]
        if kinds.count(first) == r:  # one kind (the common case): the kernel's rows as they are
            return [Rows(A[:r], lower, b[:r], tuple([names[first][f] for f in fam]),
                         SAFETY if first == ROW_SAFETY else SOFT)]
        out = []
        for safety, level in ((True, SAFETY), (False, SOFT)):  # the soft kinds in the kernel's order
            rows = [i for i in range(r) if (kinds[i] == ROW_SAFETY) == safety]
            if rows:
                out.append(Rows(A[rows], lower[: len(rows)], b[rows], tuple([names[kinds[i]][fam[i]] for i in rows]),
                                level))
        return out

    def _cap_of(self, c: float) -> Rows | None:
        """``−c ≤ q̇_j ≤ c`` for the joints of the map (box tightenings; module doc), c = c(d_min) of
        :meth:`joint_cap`; ``None`` for no joints or a non-finite c."""
        n = len(self._map_joints)
        if not (n and math.isfinite(c)):
            return None
        upper = np.empty(n)
        upper.fill(c)
        return Rows(self._cap_A, -upper, upper, self._cap_labels, SAFETY)

    #: Rows whose directions d_S meet at |cos| above this are one approach, not two:
    #: nested manifolds (A3 ⊂ W0) give nearly parallel d_S, and two such rows would
    #: amplify t by 1/sin(angle). Only the nearest of them (smallest d) is kept (paper's rows).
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
        extra = "" if self.braking is None else f", braking={self.braking}, speed_cap={self.speed_cap}"
        return f"SafetySphere(d_safe={self.d_safe}, d_circ={self.d_circ}{extra}, manifolds={len(self.distance.names)})"
