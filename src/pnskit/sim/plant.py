"""The MuJoCo plant: the planner's set-points executed on a dynamic arm.

:class:`MujocoPlant` implements :class:`pnskit.control.plant.Plant`. Each
control period of length ``dt`` (a whole number ``n`` of MuJoCo steps of
length ``h``) it runs ``n`` substeps; in substep ``j`` (time ``t_j = j h``
into the period) the servos of :mod:`pnskit.sim.servo` track

    q_ref = q_cmd − q̇_cmd (dt − t_j),     q̇_ref = q̇_cmd,

the set-point line that reaches ``q_cmd`` at the end of the period. It
returns the measured ``q`` and ``q̇`` at the end of the period, the actuator
effort of the last substep (servo + gravity compensation, after the clamp at
the effort limit) and which joints saturated in any substep.

A simulation that blows up (MuJoCo's "bad qacc" warning, or a non-finite
state) raises :class:`SimulationError` instead of MuJoCo's silent reset.
"""

from __future__ import annotations

import inspect

import numpy as np

from ..control.plant import PlantState
from ..errors import InputError, InputTypeError, SimulationError
from ..validation import as_real, as_vector
from .model import SimModel

#: The keyword arguments :class:`MujocoPlant` passes on to :class:`~pnskit.sim.model.SimModel`.
_SIM_OPTIONS = frozenset(inspect.signature(SimModel.__init__).parameters) - {"self", "arm"}

__all__ = ["MujocoPlant", "SimulationError"]


#: The longest control period [s] :meth:`MujocoPlant.step` takes (60 000 MuJoCo steps at 1 ms, about a second).
MAX_PERIOD = 60.0
#: |set-point|, |velocity| above this [rad, m, /s] are refused: MuJoCo's own control limit (it resets
#: the simulation beyond it, with a warning only).
MAX_COMMAND = 1e10
#: The most MuJoCo steps one control period takes (60 s at the default 0.5 ms: 120 000).
MAX_SUBSTEPS = 200_000


def _bounded(value, n: int, name: str, labels) -> np.ndarray:
    v = as_vector(value, n, name, labels)
    big = np.abs(v) > MAX_COMMAND
    if big.any():
        bad = ", ".join(f"{labels[i]}={v[i]:g}" for i in np.flatnonzero(big))
        raise InputError(f"{name} has entries beyond {MAX_COMMAND:g} (MuJoCo would reset the simulation): {bad}")
    return v


class MujocoPlant:
    """A :class:`~pnskit.control.plant.Plant` simulated in MuJoCo.

    Args:
        arm: the :class:`~pnskit.arm.Arm`.
        sim: an already built :class:`~pnskit.sim.model.SimModel` of ``arm`` to reuse.
        **kwargs: otherwise passed to :class:`~pnskit.sim.model.SimModel` (``urdf``, ``gains``,
            ``effort_limit``, ``gravity`` (default on), ``gravity_compensation``,
            ``damping_compensation`` (default on), ``timestep``, ``damping``, ``armature``).

    Attributes:
        sim: the :class:`SimModel`; model, data: MuJoCo's ``MjModel`` and ``MjData``.
        effort_limit: (nq,) τ_max [N·m | N]; gains: the servo gains.
        time: simulated time since the last :meth:`reset` [s].
        saturated_time: (nq,) time each joint's actuator spent at its effort limit since
            the last :meth:`reset` [s], counted per MuJoCo step (finer than the
            per-period ``PlantState.saturated``).
    """

    def __init__(self, arm, sim: SimModel | None = None, **kwargs) -> None:
        if sim is not None and (kwargs or sim.arm is not arm):
            raise InputError("pass either sim= (a SimModel of this arm) or SimModel keyword arguments, not both")
        unknown = sorted(set(kwargs) - _SIM_OPTIONS)
        if unknown:
            raise InputTypeError(f"MujocoPlant got unknown option(s) {unknown}; its SimModel options are "
                                 f"{sorted(_SIM_OPTIONS)}")
        self.arm = arm
        self.sim = sim if sim is not None else SimModel(arm, **kwargs)
        self.model = self.sim.model
        self.data = self.sim.make_data()
        self.nq = arm.nq
        self.effort_limit = self.sim.effort_limit.copy()
        self.gains = self.sim.gains
        self._damping = self.sim.joint_damping if self.sim.damping_compensation else np.zeros(self.nq)
        self.time = 0.0
        self.saturated_time = np.zeros(self.nq)
        self._ready = False
        from ._mujoco import require_mujoco as _require_mujoco

        self._mj = _require_mujoco()
        w = self._mj.mjtWarning
        # MuJoCo resets the state on each of these and only prints a warning: each is a divergence here
        self._diverged_on = tuple(int(k) for k in (w.mjWARN_BADQACC, w.mjWARN_BADQVEL, w.mjWARN_BADQPOS,
                                                   w.mjWARN_BADCTRL))

    def __repr__(self) -> str:
        return (f"MujocoPlant({self.arm.model.name!r}, {self.gains.mode} servo, "
                f"h={self.model.opt.timestep:g} s, gravity={'on' if self.sim.gravity else 'off'})")

    # ----------------------------------------------------------- protocol
    def reset(self, q0, qdot0=None) -> PlantState:
        """Place the arm at ``q0`` [rad | m] with velocity ``qdot0`` (default 0), servos holding ``q0``.

        Raises:
            InputError: ``q0`` of the wrong shape, not finite or outside the joint limits (each
                joint named, beyond the arm's rounding tolerance); ``qdot0`` of the wrong shape or not finite.
        """
        mj, sim = self._mj, self.sim
        q0 = self.arm.check_within_limits(q0, "q0")  # MuJoCo would place it there and push it back hard
        qdot0 = np.zeros(self.nq) if qdot0 is None else _bounded(qdot0, self.nq, "qdot0", self.arm.joint_names)
        mj.mj_resetData(self.model, self.data)
        sim.set_state(self.data, q0, qdot0)
        self._set_ctrl(q0, qdot0)
        mj.mj_forward(self.model, self.data)
        self.time = 0.0
        self.saturated_time = np.zeros(self.nq)
        self._warnings = self._warning_counts()
        self._ready = True
        return self._state(self._saturated_now())

    def step(self, q_cmd, qdot_cmd, dt: float) -> PlantState:
        """Advance ``dt`` [s] tracking ``q_cmd`` (end-of-period set-point) and ``qdot_cmd``.

        Raises:
            RuntimeError: :meth:`reset` was not called.
            InputError: wrong shapes or non-finite set-points (naming the argument), or
                ``dt`` not a positive multiple of the MuJoCo timestep (within 1e-9 s).
            SimulationError: the simulation diverged.
        """
        if not self._ready:
            raise SimulationError("call reset(q0) before step()")
        q_cmd = _bounded(q_cmd, self.nq, "q_cmd", self.arm.joint_names)
        qdot_cmd = _bounded(qdot_cmd, self.nq, "qdot_cmd", self.arm.joint_names)
        n = self.substeps(dt)
        mj, m, d = self._mj, self.model, self.data
        h = m.opt.timestep
        saturated = np.zeros(self.nq, dtype=bool)
        substeps_saturated = np.zeros(self.nq)
        for j in range(n):
            self._set_ctrl(q_cmd - qdot_cmd * (dt - j * h), qdot_cmd)
            mj.mj_step(m, d)
            now = self._saturated_now()  # forces of this substep (computed at its start)
            saturated |= now
            substeps_saturated += now
        self.time += n * h
        self.saturated_time += substeps_saturated * h
        if self._warning_counts() != self._warnings or not (
                np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            self._ready = False
            raise SimulationError(f"the simulation diverged at t = {self.time:.4f} s (MuJoCo reset a bad "
                                  "acceleration, velocity, position or control); lower the gains or the timestep")
        return self._state(saturated)

    def _warning_counts(self) -> tuple[int, ...]:
        return tuple(int(self.data.warning[k].number) for k in self._diverged_on)

    def substeps(self, dt: float) -> int:
        """Number of MuJoCo steps in a control period ``dt`` [s] (InputError unless a whole number)."""
        dt = as_real(dt, "dt", 0.0, low_open=True)  # a string, a bool (True ran 1 s) or NaN is no period
        h = self.model.opt.timestep
        if dt > MAX_PERIOD:  # 1e9 s ran 1e12 MuJoCo steps: a hang, not a control period
            raise InputError(f"dt = {dt!r} s is longer than a control period can be here (≤ {MAX_PERIOD:g} s)")
        n = int(round(dt / h))
        if n > MAX_SUBSTEPS:  # a 1 µs timestep with a 60 s period: 6e7 steps, minutes in one call
            raise InputError(f"dt = {dt!r} s is {n} MuJoCo timesteps of {h!r} s; a period takes at most "
                             f"{MAX_SUBSTEPS}")
        if n < 1 or abs(n * h - dt) > 1e-9:
            raise InputError(f"dt = {dt!r} s is not a whole multiple of the MuJoCo timestep {h!r} s "
                             "(within 1e-9 s); choose the planner rate or SimModel(timestep=...) to match")
        return n

    # ------------------------------------------------------- measurements
    def end_position(self, frame: str | None = None) -> np.ndarray:
        """(3,) world position [m] of the arm's end frame (or ``frame``) in the simulator, now."""
        self._mj.mj_kinematics(self.model, self.data)
        return self.sim.frame_placement(self.data, frame).translation.copy()

    @property
    def effort(self) -> np.ndarray:
        """(nq,) actuator effort of the last substep [N·m | N] (after the clamp)."""
        return self.data.qfrc_actuator[self.sim.dof_adr].copy()

    # ------------------------------------------------------------ helpers
    def _set_ctrl(self, q_ref: np.ndarray, qdot_ref: np.ndarray) -> None:
        sim = self.sim
        ctrl = self.data.ctrl
        ctrl[sim.position_actuators] = q_ref
        ctrl[sim.velocity_actuators] = qdot_ref
        ctrl[sim.feedforward_actuators] = self._damping * qdot_ref  # b q̇_cmd (pnskit.sim.servo)

    def _saturated_now(self) -> np.ndarray:
        """Joints whose unclamped actuator force (servo + damping feed-forward + gravity compensation) exceeds τ_max."""
        d, sim = self.data, self.sim
        total = (d.actuator_force[sim.position_actuators] + d.actuator_force[sim.velocity_actuators]
                 + d.actuator_force[sim.feedforward_actuators])
        if sim.gravity_compensation:
            total = total + d.qfrc_gravcomp[sim.dof_adr]
        return np.abs(total) > self.effort_limit

    def _state(self, saturated: np.ndarray) -> PlantState:
        sim, d = self.sim, self.data
        return PlantState(q=sim.q(d), qdot=sim.qdot(d), effort=self.effort, saturated=saturated)
