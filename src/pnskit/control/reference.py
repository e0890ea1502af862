"""Task-space references for the end frame E: straight lines, circles, pose targets.

Every reference gives a feed-forward twist of E (eq. 1's ẋ: ``[v; ω]``, world-
aligned axes, m/s and rad/s) and, for closed-loop IK, the desired placement;
:meth:`Reference.command` adds the feedback term

    ẋ_cmd = ẋ_ff(t) + K · [p_d − p ; log(R_d Rᵀ)],

with the orientation error expressed in world axes. With ``gain=0`` the
command is pure feed-forward (open-loop resolved-rate motion).

Timing uses the quintic profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ = t/T, whose
velocity and acceleration vanish at both ends, so a planner that starts and
ends at rest sees continuous joint accelerations.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..kernel import ChainKernel
from ..kernel.joint_path import joint_path_sample_into, joint_path_state_sample_into, sample_layout
from ..kernel.rotation import log3_row_major
from ..validation import as_real, as_vector, check_rigid

if TYPE_CHECKING:
    from ..arm import Arm
    from ..state import ArmState

__all__ = ["Reference", "StraightLine", "Circle", "PoseTarget", "JointPath", "ConstantTwist", "PosesOnly", "quintic",
           "pose_error"]

#: A desired position of E [m]: a (3,) array, or three floats (the straight line's hot path).
Point = np.ndarray | tuple[float, float, float]


def quintic(t: float, duration: float) -> tuple[float, float]:
    """Quintic time scaling: (s, ṡ) at time t for a motion of ``duration`` seconds."""
    if duration <= 0:
        raise InputError(f"duration must be positive, got {duration}")
    tau = min(max(t / duration, 0.0), 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2 / duration
    return s, ds


def as_placement(value, name: str) -> pin.SE3:
    """``value`` if it is a placement E can take: a :class:`pinocchio.SE3` that passes
    ``pnskit.validation.check_rigid``; else an :class:`~pnskit.errors.InputError` naming it."""
    if not isinstance(value, pin.SE3):
        raise InputError(f"{name} must be a pinocchio.SE3 placement (e.g. arm.placement(q0)), "
                         f"got {type(value).__name__}")
    check_rigid(value.translation, value.rotation, name)
    return value


def pose_error(desired: pin.SE3, current: pin.SE3) -> np.ndarray:
    """``[p_d − p ; log3(R_d Rᵀ)]`` (6,), world axes [m, rad]."""
    return np.concatenate([
        desired.translation - current.translation,
        pin.log3(desired.rotation @ current.rotation.T),
    ])


@dataclass
class Reference:
    """Base class: a desired placement of E over time plus its feed-forward twist.

    Subclasses implement :meth:`target` (position and rotation, cheap) and
    ``twist``; :meth:`pose` and :meth:`command` derive from them.
    """

    duration: float
    gain: float = 0.0

    def __post_init__(self) -> None:
        self._check_timing()

    def _check_timing(self) -> None:
        """``duration`` a positive, finite number of seconds and ``gain`` a finite K ≥ 0 [1/s] (a negative
        gain is positive feedback), as floats; an :class:`~pnskit.errors.InputError` naming the field
        otherwise, where the reference is made rather than at its first tick."""
        kind = type(self).__name__
        self.duration = as_real(self.duration, f"{kind}: duration [s]", 0.0, low_open=True)
        self.gain = as_real(self.gain, f"{kind}: gain [1/s]", 0.0)

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        """Desired ``(position (3,), rotation (3, 3))`` of E at time t."""
        raise NotImplementedError

    def twist(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def pose(self, t: float) -> pin.SE3:
        """Desired placement of E at time t."""
        p, R = self.target(t)
        return pin.SE3(R, p)

    def command(self, t: float, current: pin.SE3) -> np.ndarray:
        """Feed-forward twist plus ``gain`` × pose error (closed-loop IK) [m/s, rad/s]."""
        return self.command_at(t, current.translation, current.rotation)[0]

    def command_at(self, t: float, position: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, Point]:
        """``(ẋ_cmd, p_d)`` for E at ``position``/``rotation`` (the planner's hot path).

        ``p_d`` is the desired position (3,), an array or a tuple of floats (:data:`Point`).
        """
        xdot = self.twist(t)
        p_d, R_d = self.target(t)
        if self.gain:
            xdot = xdot + self.gain * np.concatenate((p_d - position, pin.log3(R_d @ rotation.T)))
        return xdot, p_d

    def joint_preference(self, t: float, q: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The joint path the controller should track at the reference's time t, or ``None`` (a
        task-space reference knows none). References that do (a joint path, a planned trajectory)
        return ``(q̇_ref(t), K (q_ref(t) − q))`` [rad/s]: the feed-forward at full speed (the
        controller scales it with the task) and a feedback toward the path."""
        return None

    def preview_scale(self, t: float, velocity_limit: np.ndarray, acceleration_limit: np.ndarray) -> float:
        """The largest path speed s ∈ [0, 1] (reference seconds per second) at reference time t from
        which the path ahead can still be followed within the joint limits: a preview for the
        planner, so that E slows down before the limits would force it off the path. ``1.0`` (no
        preview) for references that know no joint path."""
        return 1.0

    def preview_reader(self, velocity_limit: np.ndarray, acceleration_limit: np.ndarray) -> Callable[[float], float]:
        """:meth:`preview_scale` for these limits as a function of t alone (the planner reads it every
        tick): the same values; a reference that tabulates its preview reads the table directly."""
        preview = self.preview_scale
        return lambda t: preview(t, velocity_limit, acceleration_limit)

    def __call__(self, t: float) -> np.ndarray:
        return self.twist(t)


@dataclass
class StraightLine(Reference):
    """E moves on a straight line from ``start`` to ``end`` keeping its orientation.

    Args:
        start: initial placement of E (e.g. ``arm.placement(q0)``).
        end: final position [m], (3,).
        duration: T [s].
        gain: feedback gain K [1/s] (0: open loop).
        profile: ``"quintic"`` (rest to rest, continuous acceleration) or
            ``"constant"`` (constant speed |end − start|/T throughout).
    """

    start: pin.SE3 = field(default_factory=pin.SE3.Identity)
    end: np.ndarray = field(default_factory=lambda: np.zeros(3))
    profile: str = "quintic"

    def __post_init__(self) -> None:
        self._check_timing()
        self.start = as_placement(self.start, "StraightLine: start")
        self.end = as_vector(self.end, 3, "end")
        if self.profile not in ("quintic", "constant"):
            raise InputError(f"profile must be 'quintic' or 'constant', got {self.profile!r}")
        self._p0 = self.start.translation.copy()
        self._R0 = self.start.rotation.copy()
        self._delta = self.end - self._p0
        self._zero3 = np.zeros(3)
        self._p0_l, self._delta_l = tuple(self._p0.tolist()), tuple(self._delta.tolist())

    def _s(self, t: float) -> tuple[float, float]:
        if self.profile == "constant":
            return min(max(t / self.duration, 0.0), 1.0), (1.0 / self.duration if 0.0 <= t <= self.duration else 0.0)
        return quintic(t, self.duration)

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        s, _ = self._s(t)
        return self._p0 + s * self._delta, self._R0

    def twist(self, t: float) -> np.ndarray:
        _, ds = self._s(t)
        return np.concatenate((ds * self._delta, self._zero3))

    def command_at(self, t: float, position: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, Point]:
        # Scalar arithmetic on 3-vectors in plain Python: cheaper than NumPy calls at this size.
        s, ds = self._s(t)
        (x0, y0, z0), (dx, dy, dz) = self._p0_l, self._delta_l
        p_d = (x0 + s * dx, y0 + s * dy, z0 + s * dz)
        K = self.gain
        if not K:
            return np.array((ds * dx, ds * dy, ds * dz, 0.0, 0.0, 0.0)), p_d
        px, py, pz = position.tolist()
        wx, wy, wz = pin.log3(self._R0 @ rotation.T).tolist()
        return np.array((ds * dx + K * (p_d[0] - px), ds * dy + K * (p_d[1] - py), ds * dz + K * (p_d[2] - pz),
                         K * wx, K * wy, K * wz)), p_d


@dataclass
class ConstantTwist(Reference):
    """E moves with a constant twist ``[v; ω]`` (world-aligned axes) for ``duration`` seconds.

    The desired placement is ``p(t) = p₀ + v t``, ``R(t) = exp(ω t) R₀`` (screw about world
    axes through the moving point), so the reference is also a *path* the planner can slow
    down along (unlike a bare twist callable, which is wall-clock).

    Args:
        start: initial placement of E.
        twist: (6,) ``[v (m/s); ω (rad/s)]``.
        duration: T [s]; the twist is zero after it.
        gain: feedback gain K [1/s].
    """

    start: pin.SE3 = field(default_factory=pin.SE3.Identity)
    twist_value: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        self._check_timing()  # a constant twist for no time (or forever) is no path: refused here, not at the run
        self.start = as_placement(self.start, "ConstantTwist: start")
        self.twist_value = as_vector(self.twist_value, 6, "twist_value")
        self._zero = np.zeros(6)

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        tc = min(max(t, 0.0), self.duration)
        v, w = self.twist_value[:3], self.twist_value[3:]
        return self.start.translation + v * tc, pin.exp3(w * tc) @ self.start.rotation

    def twist(self, t: float) -> np.ndarray:
        return self.twist_value.copy() if 0.0 <= t <= self.duration else self._zero.copy()


@dataclass
class Circle(Reference):
    """E runs once around a circle through its start position, orientation fixed.

    Args:
        start: initial placement of E; the circle passes through its position.
        centre: circle centre [m], (3,).
        normal: axis of the circle (right-hand rule gives the direction), (3,).
        duration: T [s] for one revolution, quintic timing.
    """

    start: pin.SE3 = field(default_factory=pin.SE3.Identity)
    centre: np.ndarray = field(default_factory=lambda: np.zeros(3))
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    turns: float = 1.0

    def __post_init__(self) -> None:
        self._check_timing()
        self.start = as_placement(self.start, "Circle: start")
        self.turns = as_real(self.turns, "Circle: turns")
        self.centre = as_vector(self.centre, 3, "centre")
        n = as_vector(self.normal, 3, "normal")
        if np.linalg.norm(n) == 0:
            raise InputError("normal must be a non-zero vector")
        self.normal = n / np.linalg.norm(n)
        r = self.start.translation - self.centre
        r = r - self.normal * (self.normal @ r)
        if np.linalg.norm(r) < 1e-9:
            raise InputError("the start position lies on the circle's axis: radius is zero")
        self._r = r
        self._offset = self.start.translation - self.centre - r  # component along the normal

    def _point(self, angle: float) -> np.ndarray:
        R = pin.AngleAxis(angle, self.normal).matrix()
        return self.centre + self._offset + R @ self._r

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        s, _ = quintic(t, self.duration)
        return self._point(2 * math.pi * self.turns * s), self.start.rotation

    def twist(self, t: float) -> np.ndarray:
        s, ds = quintic(t, self.duration)
        angle = 2 * math.pi * self.turns * s
        R = pin.AngleAxis(angle, self.normal).matrix()
        v = np.cross(self.normal, R @ self._r) * 2 * math.pi * self.turns * ds
        return np.concatenate([v, np.zeros(3)])


@dataclass
class PoseTarget(Reference):
    """Closed-loop IK toward a fixed placement: ẋ = K · error, saturated.

    Args:
        goal: desired placement of E.
        gain: K [1/s] (default 2).
        max_linear, max_angular: saturation of the command [m/s], [rad/s].
    """

    goal: pin.SE3 = field(default_factory=pin.SE3.Identity)
    max_linear: float = 0.25
    max_angular: float = 1.0

    def __post_init__(self) -> None:
        self._check_timing()
        if not self.gain:
            self.gain = 2.0
        self.goal = as_placement(self.goal, "PoseTarget: goal")
        self.max_linear = as_real(self.max_linear, "PoseTarget: max_linear [m/s]", 0.0, low_open=True)
        self.max_angular = as_real(self.max_angular, "PoseTarget: max_angular [rad/s]", 0.0, low_open=True)

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.goal.translation, self.goal.rotation

    def twist(self, t: float) -> np.ndarray:
        return np.zeros(6)

    def command_at(self, t: float, position: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, Point]:
        p_d, R_d = self.target(t)
        xdot = self.gain * np.concatenate((p_d - position, pin.log3(R_d @ rotation.T)))
        for sl, cap in ((slice(0, 3), self.max_linear), (slice(3, 6), self.max_angular)):
            n = np.linalg.norm(xdot[sl])
            if n > cap:
                xdot[sl] *= cap / n
        return xdot, p_d


@dataclass
class PosesOnly(Reference):
    """Another reference seen through E's target pose and twist only: no joint path, no preview
    of its own (what a reference from outside pnskit gives). Build with :meth:`of`."""

    inner: Reference | None = None

    @classmethod
    def of(cls, reference: Reference) -> PosesOnly:
        """``reference`` with its duration and gain, the rest hidden."""
        return cls(duration=reference.duration, gain=reference.gain, inner=reference)

    def _inner(self) -> Reference:
        if self.inner is None:
            raise InputError("PosesOnly needs the reference it shows (PosesOnly.of(reference))")
        return self.inner

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self._inner().target(t)

    def twist(self, t: float) -> np.ndarray:
        return self._inner().twist(t)


@dataclass
class JointPath(Reference):
    """The motion of E produced by a straight joint-space path ``q(t) = q_a + s(t)(q_b − q_a)``.

    Useful to command a task path that provably passes through a given
    configuration (e.g. a singular one at ``t = T/2`` when q_a, q_b are
    symmetric about it): ``pose(t) = FK(q(t))``, ``twist(t) = J(q(t)) q̇(t)``.
    """

    arm: Arm | None = None
    q_start: np.ndarray = field(default_factory=lambda: np.zeros(0))
    q_end: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        self._check_timing()
        if self.arm is None:
            raise InputError("JointPath needs the arm")
        self._arm: Arm = self.arm
        self.q_start = self._arm.check_q(self.q_start)
        self.q_end = self._arm.check_q(self.q_end)
        for name, q in (("q_start", self.q_start), ("q_end", self.q_end)):  # then the whole path is (a box)
            self._arm.check_within_limits(q, f"the joint path's {name}")
        self._delta = self.q_end - self.q_start
        self._preview: dict[tuple[bytes, bytes], np.ndarray] = {}  # a pure function of τ and the limits
        fid = self._fid = self._arm.frame_id(self._arm.end_frame)
        self._chain: np.ndarray | None = None  # the compiled chain of E (None: Pinocchio)
        try:
            ck = ChainKernel.from_model(self._arm.model, fid)
            self._kinematics: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]] = ck.kinematics
            self._chain = ck.chain
        except ModelError:  # not a serial chain: Pinocchio
            self._kinematics = self._pinocchio_kinematics
        m = len(self.q_start)
        self._layout = sample_layout(m)
        self._size = self._layout["size"].start

    def _pinocchio_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        M = self._arm.placement(q)
        return self._arm.jacobian(q), M.translation, M.rotation

    def joint_position(self, t: float) -> np.ndarray:
        s, _ = quintic(t, self.duration)
        return self.q_start + s * self._delta

    #: Reference seconds the preview looks ahead, and its grid over the duration.
    PREVIEW_HORIZON = 1.0
    PREVIEW_SAMPLES = 400
    #: Share of the joint acceleration limits the preview grants to slowing the path down.
    PREVIEW_BRAKING = 0.5

    def preview_scale(self, t: float, velocity_limit: np.ndarray, acceleration_limit: np.ndarray) -> float:
        """The path speed s from which the joint path ahead stays within the speed and acceleration
        limits while slowing down at a share of the acceleration limits (the path's time-optimal
        scaling, computed ahead over :data:`PREVIEW_HORIZON`).

        Along the straight joint path q(τ) = q_a + u(τ) Δ the joint velocity at path speed s is
        ``s u̇(τ) Δ`` and its acceleration (at constant s) ``s² ü(τ) Δ``: the speed limits allow
        ``s ≤ c_v / u̇(τ)`` with ``c_v = min_i v_i/|Δ_i|``, the acceleration limits (the share
        1 − κ left by the slowing down) ``s ≤ √((1 − κ) c_a/|ü(τ)|)`` with ``c_a = min_i a_i/|Δ_i|``.
        Slowing the path (ṡ = −a_s, ``a_s = κ c_a / max u̇``) from s to s' takes the reference
        distance ``(s² − s'²)/(2 a_s)``. Hence, over τ' ahead, ``s ≤ min √(s_bound(τ')² + 2 a_s
        (τ' − τ))``. The bound depends on τ and the limits only: it is tabulated once per set of
        limits (``PREVIEW_SAMPLES`` intervals over the duration) and read at τ as the smaller
        of its two neighbours on the grid."""
        key = (velocity_limit.tobytes(), acceleration_limit.tobytes())
        table = self._preview.get(key)
        if table is None:
            table = self._preview[key] = self._preview_table(velocity_limit, acceleration_limit)
        n = len(table) - 1
        x = min(max(t / self.duration, 0.0), 1.0) * n
        k = min(int(x), n - 1)
        return float(min(table[k], table[k + 1]))

    def preview_reader(self, velocity_limit: np.ndarray, acceleration_limit: np.ndarray) -> Callable[[float], float]:
        """:meth:`preview_scale` at these limits as a function of t: its table, tabulated now, read as
        :meth:`preview_scale` reads it (the same floats; a subclass's own ``preview_scale`` is called)."""
        if type(self).preview_scale is not JointPath.preview_scale:
            return super().preview_reader(velocity_limit, acceleration_limit)
        self.preview_scale(0.0, velocity_limit, acceleration_limit)  # tabulated here, not in a tick
        table = self._preview[(velocity_limit.tobytes(), acceleration_limit.tobytes())].tolist()
        n = len(table) - 1
        duration = self.duration

        def read(t: float) -> float:
            x = min(max(t / duration, 0.0), 1.0) * n
            k = min(int(x), n - 1)
            a, b = table[k], table[k + 1]
            return b if b < a else a  # min(a, b) as numpy's floats compare

        return read

    def _preview_table(self, velocity_limit: np.ndarray, acceleration_limit: np.ndarray) -> np.ndarray:
        """:meth:`preview_scale` on the grid τ_k = k·T/n."""
        n = self.PREVIEW_SAMPLES
        moving = np.abs(self._delta) > 0.0
        if not moving.any():
            return np.ones(n + 1)
        c_v = float(np.min(velocity_limit[moving] / np.abs(self._delta[moving])))
        c_a = float(np.min(acceleration_limit[moving] / np.abs(self._delta[moving])))
        T = self.duration
        tau = np.linspace(0.0, T, n + 1)
        x = tau / T
        du = 30.0 * x * x * (1.0 - x) ** 2 / T  # quintic u̇(τ), ü(τ)
        ddu = np.abs(60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)) / (T * T)
        kappa = self.PREVIEW_BRAKING
        a_s = kappa * c_a / float(du.max())
        with np.errstate(divide="ignore"):
            s_v = np.where(du > 0.0, c_v / np.where(du > 0.0, du, 1.0), np.inf)
            s_a = np.where(ddu > 0.0, np.sqrt((1.0 - kappa) * c_a / np.where(ddu > 0.0, ddu, 1.0)), np.inf)
        s_b2 = np.minimum(s_v, s_a) ** 2
        span = int(np.ceil(self.PREVIEW_HORIZON / T * n))
        out = np.empty(n + 1)
        for k in range(n + 1):
            ahead = slice(k, min(k + span, n) + 1)
            with np.errstate(invalid="ignore"):
                room = 2.0 * a_s * (tau[ahead] - tau[k])
            room[0] = 0.0  # τ' = τ: no braking distance (∞ · 0 where no joint states an acceleration limit)
            out[k] = np.sqrt(np.min(s_b2[ahead] + room))
        return np.minimum(out, 1.0)

    def joint_preference(self, t: float, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q̇(t), K (q(t) − q))`` [rad/s] with K the reference's gain: the joint path for the
        controller to track (E's task follows from it, and the path is feasible along it)."""
        s, ds = quintic(t, self.duration)
        return ds * self._delta, self.gain * (self.q_start + s * self._delta - q)

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        _, p, R = self._kinematics(self.joint_position(t))
        return p, R

    def twist(self, t: float) -> np.ndarray:
        _, ds = quintic(t, self.duration)
        J = self._kinematics(self.joint_position(t))[0]
        return J @ (ds * self._delta)

    @property
    def fused(self) -> bool:
        """Whether :meth:`sample` is one compiled call: E's chain is compiled and neither
        :meth:`command_at` nor :meth:`joint_preference` is overridden (a subclass's own are called)."""
        cls = type(self)
        return (self._chain is not None and cls.command_at is JointPath.command_at
                and cls.joint_preference is JointPath.joint_preference)

    def sample(self, t: float, q: np.ndarray, position: np.ndarray, rotation: np.ndarray
               ) -> tuple[np.ndarray, Point, tuple[np.ndarray, np.ndarray]]:
        """A control tick's reference in one compiled call (:mod:`pnskit.kernel.joint_path`):
        ``(ẋ, p_d, (q̇(t), K (q(t) − q)))`` — :meth:`command_at` and :meth:`joint_preference` at ``t``,
        the same values bit for bit (Pinocchio's chain where the arm is not a serial one)."""
        if not self.fused:
            xdot, p_d = self.command_at(t, position, rotation)
            return xdot, p_d, self.joint_preference(t, q)
        s, ds = quintic(t, self.duration)
        out = np.empty(self._size)
        joint_path_sample_into(s, ds, self.q_start, self._delta, float(self.gain),
                               self._chain, q, np.ascontiguousarray(position), np.ascontiguousarray(rotation), out)
        return self._unpacked(out)

    def sample_state(self, t: float, state: ArmState) -> tuple[np.ndarray, Point, tuple[np.ndarray, np.ndarray]]:
        """:meth:`sample` at the configuration of ``state`` (its E placement); where the state's
        kinematics are not computed yet and its frame is E, they are computed in the same compiled
        call (as the state would compute them) and recorded on it."""
        if not (self.fused and state.frame_id == self._fid and not state.has_jacobian and state.arm is self._arm):
            return self.sample(t, state.q, state.translation, state.rotation)
        s, ds = quintic(t, self.duration)
        m = len(self.q_start)
        J, pos, rot = np.empty((6, m)), np.empty(3), np.empty((3, 3))
        out = np.empty(self._size)
        joint_path_state_sample_into(s, ds, self.q_start, self._delta, float(self.gain), self._chain, state.q, J, pos,
                                     rot, out)
        state.set_kinematics(J, pos, rot)
        return self._unpacked(out)

    def tick_arguments(self, t: float, state: ArmState) -> tuple | None:
        """The path's part of a control tick in one compiled call (:mod:`pnskit.kernel.control_tick`) at τ = ``t``
        from ``state``: ``(u(τ), u̇(τ), q_a, Δ, K, E's chain)``, or ``None`` where :meth:`sample_state` would
        not compute E's kinematics itself (the path is not :attr:`fused`, or the state's frame, arm or
        kinematics differ). Its sample is then read with :meth:`unpack_tick`."""
        if not (self.fused and state.frame_id == self._fid and not state.has_jacobian and state.arm is self._arm):
            return None
        s, ds = quintic(t, self.duration)
        return (s, ds, self.q_start, self._delta, float(self.gain), self._chain)

    @property
    def sample_size(self) -> int:
        """The length of a sample's buffer (:func:`pnskit.kernel.joint_path.sample_layout`)."""
        return self._size

    def unpack_tick(self, out: np.ndarray) -> tuple[np.ndarray, Point, tuple[np.ndarray, np.ndarray]]:
        """:meth:`sample`'s result from a tick's buffer whose twist has its orientation feedback already
        (:func:`pnskit.kernel.control_tick.joint_path_tick_into`)."""
        lay = self._layout
        return out[lay["xdot"]], out[lay["p_d"]], (out[lay["qdot_ref"]], out[lay["correction"]])

    def _unpacked(self, out: np.ndarray) -> tuple[np.ndarray, Point, tuple[np.ndarray, np.ndarray]]:
        """:meth:`sample`'s result from the kernel's buffer (the orientation feedback added here, as
        :func:`pnskit.kernel.control_tick.joint_path_tick_into` adds it)."""
        lay = self._layout
        xdot = out[lay["xdot"]]
        g = self.gain
        if g:  # on Python floats, as the compiled tick's ``x + g * w`` computes them
            w0, w1, w2 = log3_row_major(out[lay["rotation_error"]])
            x3, x4, x5 = xdot[3:].tolist()
            xdot[3], xdot[4], xdot[5] = x3 + g * w0, x4 + g * w1, x5 + g * w2
        return xdot, out[lay["p_d"]], (out[lay["qdot_ref"]], out[lay["correction"]])

    def command_at(self, t: float, position: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, Point]:
        s, ds = quintic(t, self.duration)
        J, p_d, R_d = self._kinematics(self.q_start + s * self._delta)
        xdot = J @ (ds * self._delta)
        if self.gain:  # log(R_d Rᵀ) as the compiled tick computes it
            w = np.array(log3_row_major(np.ascontiguousarray(R_d @ rotation.T).reshape(9)))
            xdot = xdot + self.gain * np.concatenate((p_d - position, w))
        return xdot, p_d

