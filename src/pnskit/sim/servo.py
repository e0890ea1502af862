"""The joint servo of the simulated arm: its control law, gains and effort limits.

Each joint ``i`` is driven by a PD position servo with velocity feed-forward,
gravity compensation and compensation of the joint's own damping (mode ``"position"``)::

    τ_i = sat_i( kp_i (q_ref,i − q_i) + kv_i (q̇_cmd,i − q̇_i) + g_i(q) + b_i q̇_cmd,i )

or by a velocity servo (mode ``"velocity"``, ``kp = 0``)::

    τ_i = sat_i( kv_i (q̇_cmd,i − q̇_i) + g_i(q) + b_i q̇_cmd,i )

with ``b_i`` the joint's viscous damping (the URDF's ``<dynamics damping>``; the term is off with
``damping_compensation=False``). Without it a joint whose damping dwarfs its servo gains lags far
behind: the xArm7's last joint (M̄ ≈ 1.4·10⁻⁴ kg·m², so kp ≈ 5 N·m/rad and kv ≈ 0.05 N·m·s/rad at
30 Hz, against b = 2 N·m·s/rad) lagged a 0.5 rad/s ramp by 129 mrad after 0.4 s (8.8 mrad with it,
0.01 mrad with MuJoCo's friction removed) and a planned motion by 168 mrad (4.4 mrad). The URDF's
dry friction (``<dynamics friction>``, MuJoCo's ``frictionloss``) is not fed forward: MuJoCo makes
it a soft constraint whose force on so light a joint is far below f (0.06 of the xArm7's 1 N·m at
0.5 rad/s), so feeding f forward drove that joint 188 mrad ahead; what it leaves is a lag of
≈ 13 mrad there.

where ``q_ref`` is the set-point interpolated inside the control period
(``q_ref(t) = q_cmd − q̇_cmd (t_end − t)``), ``g(q)`` the gravity torque of
the model (MuJoCo's gravity compensation routed through the actuators, off
with ``gravity_compensation=False``) and ``sat_i`` the clamp at the joint's
effort limit ``±τ_max,i`` (URDF ``<limit effort>``), applied to the *sum*.

Default gains come from a bandwidth ``ω = 2π f`` and a damping ratio ``ζ``
per joint, with ``M̄_ii`` the largest diagonal entry of the joint-space mass
matrix over sampled configurations (the most inertia the joint ever drives
alone)::

    kp_i = M̄_ii ω²          [N·m/rad | N/m]
    kv_i = 2 ζ M̄_ii ω       [N·m·s/rad | N·s/m]      (position servo)
    kv_i = M̄_ii ω           (velocity servo: first-order bandwidth ω)

so every joint, decoupled, is a critically damped second-order system of
bandwidth ``f`` whatever its inertia (lighter configurations are faster and
more damped).

The default ``f = 30 Hz`` (ω = 188 rad/s) keeps the servo well faster than
the planner's outer loop on E (gain K = 100 1/s in the scenarios), as a
cascade needs: at 10 Hz the outer loop through the measured state
limit-cycles for PNS (its envelope scales the task to a crawl and the run
does not finish), at 20 Hz on the wrist path; at 30 Hz every scenario
completes (benchmarks/bench_sim.py). ω·h = 0.094 at h = 0.5 ms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelError
from ..validation import as_vector

__all__ = ["MODES", "ServoGains", "effort_limits"]

#: Servo modes.
MODES = ("position", "velocity")


@dataclass(frozen=True)
class ServoGains:
    """Gains of the joint servos (see the module docstring for the control law).

    Attributes:
        kp: (nq,) position gains [N·m/rad | N/m] (zeros for a velocity servo).
        kv: (nq,) velocity gains [N·m·s/rad | N·s/m].
        mode: ``"position"`` or ``"velocity"``.
        bandwidth: the bandwidth f [Hz] the gains were derived from (NaN when given directly).
        damping_ratio: ζ of the derivation (NaN when given directly or for a velocity servo).
    """

    kp: np.ndarray
    kv: np.ndarray
    mode: str = "position"
    bandwidth: float = float("nan")
    damping_ratio: float = float("nan")

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InputError(f"mode must be one of {MODES}, got {self.mode!r}")
        kp = np.asarray(self.kp, dtype=float)
        kv = np.asarray(self.kv, dtype=float)
        if kp.ndim != 1 or kv.shape != kp.shape:
            raise InputError(f"kp and kv must be vectors of one length, got shapes {kp.shape} and {kv.shape}")
        for name, k in (("kp", kp), ("kv", kv)):
            if not np.isfinite(k).all() or (k < 0).any():
                raise InputError(f"{name} must be finite and ≥ 0, got {k}")
        if self.mode == "velocity" and (kp != 0).any():
            raise InputError("a velocity servo has kp = 0")
        if not (kv > 0).all():
            raise InputError(f"kv must be > 0 for every joint (the servo needs damping), got {kv}")
        if self.mode == "position" and not (kp > 0).all():
            raise InputError(f"kp must be > 0 for every joint of a position servo, got {kp}")
        object.__setattr__(self, "kp", kp)
        object.__setattr__(self, "kv", kv)

    @property
    def nq(self) -> int:
        return len(self.kv)

    @classmethod
    def from_bandwidth(
        cls,
        arm,
        bandwidth: float = 30.0,
        damping_ratio: float = 1.0,
        mode: str = "position",
        samples: int = 64,
        seed: int = 0,
    ) -> ServoGains:
        """Gains from a bandwidth ``f`` [Hz] and damping ratio ``ζ`` (module docstring).

        ``M̄_ii`` is the largest ``M_ii(q)`` (Pinocchio's CRBA) over the neutral pose
        and ``samples`` seeded uniform configurations within the joint limits.
        """
        if not (np.isfinite(bandwidth) and bandwidth > 0):
            raise InputError(f"bandwidth must be a positive number of Hz, got {bandwidth!r}")
        if not (np.isfinite(damping_ratio) and damping_ratio > 0):
            raise InputError(f"damping_ratio must be a positive number, got {damping_ratio!r}")
        if mode not in MODES:
            raise InputError(f"mode must be one of {MODES}, got {mode!r}")
        m_bar = max_inertia_diagonal(arm, samples=samples, seed=seed)
        w = 2.0 * np.pi * float(bandwidth)
        if mode == "position":
            return cls(m_bar * w**2, 2.0 * damping_ratio * m_bar * w, mode, float(bandwidth), float(damping_ratio))
        return cls(np.zeros_like(m_bar), m_bar * w, mode, float(bandwidth))

    def describe(self, joint_names=None) -> str:
        """One line per joint: kp and kv with their units."""
        names = joint_names or [f"q{i + 1}" for i in range(self.nq)]
        head = f"{self.mode} servo"
        if np.isfinite(self.bandwidth):
            head += f", bandwidth {self.bandwidth:g} Hz"
        if np.isfinite(self.damping_ratio):
            head += f", ζ = {self.damping_ratio:g}"
        rows = [f"  {n:>6}: kp = {p:10.4g}  kv = {v:10.4g}" for n, p, v in zip(names, self.kp, self.kv, strict=True)]
        return "\n".join([head + " (kp [N·m/rad | N/m], kv [N·m·s/rad | N·s/m])", *rows])


def max_inertia_diagonal(arm, samples: int = 64, seed: int = 0) -> np.ndarray:
    """Largest diagonal entry of the joint-space mass matrix, per joint, shape ``(nq,)``.

    Units: kg·m² for revolute joints, kg for prismatic ones. Evaluated with
    :func:`pinocchio.crba` at the neutral pose and ``samples`` seeded uniform
    configurations within the limits (plus the model's armature, which CRBA includes).
    """
    if int(samples) != samples or samples < 0:
        raise InputError(f"samples must be an integer ≥ 0, got {samples!r}")
    data = arm.model.createData()
    Q = np.vstack([arm.neutral()[None, :], arm.random_configuration(seed, n=int(samples))])
    diag = np.zeros(arm.nq)
    for q in Q:
        diag = np.maximum(diag, np.diag(pin.crba(arm.model, data, q)))
    if not (diag > 0).all():
        bad = [arm.joint_names[i] for i in np.flatnonzero(diag <= 0)]
        raise ModelError(f"joints {bad} drive no inertia (massless links?); give ServoGains explicitly")
    return diag


def effort_limits(arm, effort_limit=None) -> np.ndarray:
    """The joints' effort limits ``τ_max`` [N·m | N], shape ``(nq,)``.

    Default: the URDF's ``<limit effort>`` as read by Pinocchio
    (``model.effortLimit``); ``effort_limit`` overrides them.

    Raises:
        InputError: a limit is not positive and finite (a URDF without
            ``effort``), naming the joints.
    """
    if effort_limit is None:
        tau = np.array(arm.model.effortLimit, dtype=float)
        name = "the URDF effort limits"
    else:
        tau = as_vector(effort_limit, arm.nq, "effort_limit", arm.joint_names)
        name = "effort_limit"
    bad = [arm.joint_names[i] for i in np.flatnonzero(~(np.isfinite(tau) & (tau > 0)))]
    if bad:
        raise InputError(f"{name} must be positive and finite for every joint; not for {', '.join(bad)} "
                         f"(values {tau.tolist()}); pass effort_limit=[...]")
    return tau
