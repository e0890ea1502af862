"""The scenarios of the issue tracker and the solver of each method, as code.

This module sits above the planner and the avoidance layer (it builds references
and solvers from both); nothing in the library below it imports it.

Scenarios (``pnskit run SCENARIO --method METHOD``):

* ``line_through_L2`` (a): a straight line of E whose pseudo-inverse solution
  runs through L2 (Fig. 7) at mid-time.
* ``line_through_wrist`` (b): a straight line of E whose pseudo-inverse
  solution runs through A3 (SH = 0, UA = LA = π/2, WT = 0: a singular wrist
  with no replacement joint) at mid-time.
* ``joint_limit`` (c): E moves straight down 0.3 m; the tower lift TL is
  driven into its lower limit (Fig. 13).
* ``avoid_L2`` (d): path (a), to be executed exactly while avoiding L2
  (methods ``pns+force`` and ``pns+sphere``).

Paths (a) and (b) are built, not tuned: from a configuration ``q_sing`` on
the manifold and a twist in the range of ``J(q_sing)``, the pseudo-inverse
ODE ``q̇ = J⁺ẋ`` is integrated *backwards* for half the duration (scipy RK45),
which gives the start ``q0``; run forwards, the pseudo-inverse therefore
reaches the singular configuration at ``t = T/2``.

All references are tracked in closed loop, ``ẋ = ẋ_ff + K e`` with
K = :data:`TRACKING_GAIN` (the pose error e in world axes).

Methods: ``pinv``, ``dls``, ``gp`` (gradient projection, eq. 5), ``pns``
(PNS with joint-limit rows, eq. 8), ``pns+force`` (plus the repulsive force,
eq. 10), ``pns+sphere`` (plus the radial safety-sphere rows, eq. 11, and the
conditioning guard). The null-space methods share one posture preference:
configuration control toward q0 (Fig. 10, gain 0.2 1/s). The PNS methods run
inside the envelope (speed, acceleration, position limits) in the planner;
``paper`` and ``paper+sphere`` are ``pns`` and ``pns+sphere`` as the paper
states them, without the envelope (:meth:`pnskit.PNS.paper`).

The L2 path (:func:`straight_line_through_L2`, Fig. 7), a straight line of E whose
pseudo-inverse solution runs through L2. Construction (no tuning by hand): pick a configuration ``q_sing`` on L2
(SH = UA = EL = 0, Fig. 7: upper arm and forearm stretched upwards) with the
wrist well away from its own singularity (WT = 1 rad), and a constant twist of
E that lies in the range of J(q_sing) — a pure translation along world y at
``speed`` (at L2 only the radial direction x of the wrist centre is lost, see
the left singular vector u_min ≈ −e_x). Integrating the pseudo-inverse
solution q̇ = J⁺ẋ *backwards* in time from q_sing for ``duration/2`` (scipy's
RK45, rtol 1e-10) gives the start ``q0``. Run forwards from ``q0`` with the
same twist, the pseudo-inverse therefore reaches L2 at ``t = duration/2``
(with explicit Euler at dt = 1e-3 its distance to L2 drops below 1e-4 rad,
σ_min/σ_max ≈ 2e-5) with bounded joint speeds — the task stays feasible
everywhere, only the minimum-norm solution is led into the singularity. The
start lies ≈ 0.35 rad from L2 (outside the default safety sphere of 0.3 rad).

The line is exactly straight with constant orientation: E(t) = E(q0) +
t·(0, speed, 0); the construction is :func:`straight_line_through`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .arm import Arm
from .control.reference import Reference, StraightLine
from .errors import InputError, ModelError, UnknownNameError
from .validation import as_vector

__all__ = ["Scenario", "SCENARIOS", "METHODS", "TRACKING_GAIN", "L2_CROSSING", "make_scenario", "make_solver",
           "straight_line_through", "straight_line_through_L2"]

METHODS = ("pinv", "dls", "gp", "pns", "pns+force", "pns+sphere", "paper", "paper+sphere")

#: Feedback gain K [1/s] of the scenarios' closed-loop references (ẋ = ẋ_ff + K e).
TRACKING_GAIN = 100.0


@dataclass
class Scenario:
    """A start configuration and a reference for E."""

    name: str
    description: str
    q0: np.ndarray
    reference: Reference
    singular_configuration: np.ndarray | None = None
    methods: tuple[str, ...] = METHODS

    @property
    def duration(self) -> float:
        return self.reference.duration


class _StepCollapse(Exception):
    """The backward integration's step size collapsed (internal)."""


def straight_line_through(
    arm: Arm, q_sing, direction, speed: float = 0.1, duration: float = 4.0, frame: str = "E"
) -> tuple[np.ndarray, StraightLine]:
    """Start ``q0`` and a straight line of E whose pseudo-inverse solution passes ``q_sing`` at T/2.

    E moves with constant speed along ``direction`` (3,), keeping its
    orientation; the direction must lie in the range of ``J(q_sing)`` (it is
    checked: the component along the lost direction must vanish), otherwise
    no bounded solution passes ``q_sing``.
    """
    from scipy.integrate import solve_ivp

    qs = arm.check_q(q_sing)
    u = as_vector(direction, 3, "direction")
    if np.linalg.norm(u) == 0:
        raise InputError("direction must be non-zero")
    xdot = np.concatenate([speed * u / np.linalg.norm(u), np.zeros(3)])
    fid = arm.frame_id(frame)
    U, s, _ = np.linalg.svd(arm.jacobian(qs, frame))
    lost = U[:, s < 1e-9 * s[0]] if s.size == 6 else U[:, s.size:]
    if lost.size and np.abs(lost.T @ xdot).max() > 1e-9 * np.linalg.norm(xdot):
        raise InputError("direction is not in the range of J(q_sing): no bounded solution passes q_sing")

    evaluations = [0]

    def backwards(_t, q):
        evaluations[0] += 1
        if evaluations[0] > 20_000:  # the step size collapsed: a singular set is in the way
            raise _StepCollapse
        return -(np.linalg.pinv(arm.frame_jacobian(q, fid), rcond=1e-10) @ xdot)

    def meets_another_singularity(t, q):  # terminal event: J⁺ẋ would blow up beyond here
        if t < 1e-3:
            return 1.0
        sv = np.linalg.svd(arm.frame_jacobian(q, fid), compute_uv=False)
        return sv[-1] / sv[0] - 1e-5

    meets_another_singularity.terminal = True  # type: ignore[attr-defined]
    try:
        sol = solve_ivp(backwards, (0.0, duration / 2), qs, rtol=1e-10, atol=1e-12, events=meets_another_singularity)
    except _StepCollapse:
        raise InputError("the backward pseudo-inverse path from q_sing does not leave the singular set "
                         "(20,000 evaluations); choose another direction") from None
    if sol.status == 1:
        raise InputError(f"the backward pseudo-inverse path from q_sing meets another singularity after "
                         f"{sol.t[-1]:.3g} s (σ_min/σ_max < 1e-5); choose a shorter duration or another direction")
    if not sol.success:  # the backward path met another singularity (the step size collapses)
        raise InputError(f"the backward pseudo-inverse path from q_sing meets another singularity "
                         f"within {duration / 2:g} s ({sol.message}); choose a shorter duration or another direction")
    q0 = sol.y[:, -1].copy()
    if np.any(q0 < arm.lower) or np.any(q0 > arm.upper):
        raise InputError("the constructed start lies outside the joint limits; choose a shorter duration")
    start = arm.placement(q0, frame)
    return q0, StraightLine(duration=duration, start=start, end=start.translation + duration * xdot[:3],
                            profile="constant")


#: The configuration on L2 the pseudo-inverse path runs through (joint order TR TL SH UA EL LA WT WP).
L2_CROSSING = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.4, 1.0, 0.2])


def straight_line_through_L2(
    arm: Arm, speed: float = 0.1, duration: float = 4.0, q_sing=None, frame: str = "E"
):
    """Straight line of E along +y whose pseudo-inverse solution passes L2 at t = duration/2.

    Args:
        arm: the RTR⁶ arm (joint names TR TL SH UA EL LA WT WP).
        speed: speed of E along world y [m/s].
        duration: length of the trajectory [s].
        q_sing: the L2 configuration to pass (default :data:`L2_CROSSING`);
            must have SH, UA, EL ∈ {0, π}.
        frame: task frame (default ``"E"``).

    Returns:
        ``(q0, line, duration)``: start configuration (nq,), the reference
        (a constant-speed :class:`~pnskit.control.StraightLine`: ``line(t)`` is the
        twist, ``line.pose(t)`` the desired placement), and the duration [s].
    """
    missing = {"SH", "UA", "EL"} - set(arm.joint_names)
    if missing:
        raise ModelError(f"straight_line_through_L2 needs the RTR6 joints; this arm lacks {sorted(missing)}")
    if not (np.isfinite(speed) and speed > 0) or not (np.isfinite(duration) and duration > 0):
        raise InputError(f"speed and duration must be positive and finite, got {speed!r}, {duration!r}")
    qs = L2_CROSSING.copy() if q_sing is None else as_vector(q_sing, arm.nq, "q_sing", arm.joint_names)
    for j in ("SH", "UA", "EL"):
        v = qs[arm.joint_index(j)]
        if abs(np.sin(v)) > 1e-9:
            raise InputError(f"q_sing is not on L2: {j} = {v} ∉ {{0, ±π}}")
    q0, line = straight_line_through(arm, qs, (0.0, 1.0, 0.0), speed=speed, duration=duration, frame=frame)
    return q0, line, float(duration)


def _line_through_L2(arm: Arm) -> Scenario:
    q0, ref, _ = straight_line_through_L2(arm, speed=0.1, duration=4.0)
    ref.gain = TRACKING_GAIN
    q_sing = L2_CROSSING.copy()
    return Scenario("line_through_L2", "straight line of E (+y, 0.1 m/s) whose pinv solution crosses L2 at t=2 s",
                    q0, ref, q_sing)


def _line_through_wrist(arm: Arm) -> Scenario:
    q_sing = np.array([0.0, 0.3, 0.0, np.pi / 2, 0.8, np.pi / 2, 0.0, 0.2])
    q0, ref = straight_line_through(arm, q_sing, (0.0, 1.0, 0.0), speed=0.05, duration=4.0)
    ref.gain = TRACKING_GAIN
    return Scenario("line_through_wrist", "straight line of E (+y, 0.05 m/s) whose pinv solution crosses A3 "
                    "(singular wrist, no replacement joint) at t=2 s", q0, ref, q_sing)


def _joint_limit(arm: Arm) -> Scenario:
    q0 = np.array([0.0, 0.12, 0.5, 0.3, 1.2, 0.2, 0.6, 0.0])
    start = arm.placement(q0)
    ref = StraightLine(duration=4.0, start=start, end=start.translation + np.array([0.0, 0.0, -0.3]),
                       gain=TRACKING_GAIN)
    return Scenario("joint_limit", "E moves 0.3 m down in 4 s; TL (at 0.12 m) is driven into its lower limit",
                    q0, ref)


def _avoid_L2(arm: Arm) -> Scenario:
    s = _line_through_L2(arm)
    s.name, s.description = "avoid_L2", "path (a), executed exactly while avoiding L2"
    s.methods = ("pinv", "pns", "pns+force", "pns+sphere")
    return s


SCENARIOS: dict[str, Callable[[Arm], Scenario]] = {
    "line_through_L2": _line_through_L2,
    "line_through_wrist": _line_through_wrist,
    "joint_limit": _joint_limit,
    "avoid_L2": _avoid_L2,
}


def make_scenario(name: str, arm: Arm) -> Scenario:
    """Build a scenario by name (see :data:`SCENARIOS`)."""
    if name not in SCENARIOS:
        raise UnknownNameError(name, SCENARIOS, kind="scenario")
    return SCENARIOS[name](arm)


def make_solver(method: str, arm: Arm, q_pref=None):
    """The solver of a method (see :data:`METHODS`), with the shared posture preference toward ``q_pref``.

    The ``paper…`` methods are the paper's (no envelope; the sphere row of eq. 11); the others run
    inside the envelope with the braking-aware sphere. The control period reaches the terms
    through each step (``state.dt``).
    """
    from .avoidance.defaults import DEFAULT_BRAKING, singularity_avoidance
    from .pns import PNS, ConfigurationControl, DampedLeastSquares, GradientProjection, JointLimits, PseudoInverse

    if method not in METHODS:
        raise UnknownNameError(method, METHODS, kind="method")
    posture = () if q_pref is None else (ConfigurationControl(arm, q_pref=q_pref, gain=0.2),)
    if method == "pinv":
        return PseudoInverse(arm)
    if method == "dls":
        return DampedLeastSquares(arm)
    if method == "gp":
        return GradientProjection(arm, preferences=posture)
    limits = (JointLimits(arm, zone=0.1),)
    paper = method.startswith("paper")
    make = PNS.paper if paper else PNS
    if method in ("pns", "paper"):
        return make(arm, constraints=limits, preferences=posture)
    mode = "force" if method == "pns+force" else "sphere"
    # what PNS(arm, avoid_singularities=True, avoidance_options=…) adds, composed here (above both layers)
    prefs, cons = singularity_avoidance(arm, mode=mode, braking=None if paper else DEFAULT_BRAKING)
    return make(arm, constraints=limits + tuple(cons), preferences=posture + tuple(prefs))
