"""A MuJoCo model of an arm, built from its URDF, and its kinematics in Pinocchio's terms.

MuJoCo loads a URDF directly. :func:`mujoco_urdf` prepares the text it is
given:

* a ``<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>``
  element, so every URDF link stays a body (fixed frames such as ``C`` and
  ``E`` keep their names) and no visual is loaded;
* no ``<visual>`` and no ``<collision>`` elements (meshes behind
  ``package://`` paths need not load): the simulated arm has its links'
  masses and inertias and **no contacts**;
* the movable joints the :class:`~pnskit.arm.Arm` does not have (e.g. the
  Panda's fingers, locked by ``load_robot``) turned into fixed joints, which
  weld their links at joint value 0 (checked against Pinocchio).

:class:`SimModel` then adds one position, one velocity and one feed-forward
actuator per joint (:mod:`pnskit.sim.servo`), gravity compensation through the
actuators, and clamps each joint's total actuator force at its effort
limit. It maps MuJoCo's joint order and ``qpos``/``qvel`` addresses to the
arm's (Pinocchio's) joint order by name and evaluates any Pinocchio frame
in the simulator: a frame's parent joint ``j`` moves MuJoCo's body carrying
the joint of the same name, whose frame is Pinocchio's joint frame, so the
frame is that body's placement composed with Pinocchio's
``frame.placement``.

Units: metres, radians, seconds, kilograms; Jacobians linear rows first in
world-aligned axes, as :meth:`pnskit.Arm.jacobian`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..arm import Arm
from ..errors import InputError, InputTypeError, ModelError, URDFError
from ..urdf_check import read_xml
from ..validation import as_flag, as_real, as_vector
from .servo import ServoGains, effort_limits

__all__ = ["SimModel", "mujoco_urdf", "urdf_path"]

_MOVABLE = ("revolute", "continuous", "prismatic", "floating", "planar")


def _mujoco():
    from ._mujoco import require_mujoco as _require_mujoco

    return _require_mujoco()


def urdf_path(arm) -> Path:
    """The URDF file an arm was loaded from.

    ``load_arm`` arms carry the path in ``arm.source``; ``load_robot("ur5" | "panda")``
    arms carry ``"example-robot-data:<name>"``, resolved through example-robot-data's loader.

    Raises:
        InputError: the arm has no URDF source (pass ``urdf=`` to :class:`SimModel`).
    """
    source = getattr(arm, "source", None)
    if source and str(source).startswith("example-robot-data:"):
        name = str(source).split(":", 1)[1]
        from ..robots import _example_robot_data

        loaders = _example_robot_data().robots_loader
        loader = loaders.ROBOTS.get(name)
        if loader is None or not getattr(loader, "urdf_filename", None):
            raise InputError(f"example-robot-data has no URDF loader named {name!r}")
        sub = str(Path(loader.path) / loader.urdf_subpath / loader.urdf_filename)
        return Path(loaders.getModelPath(sub)) / sub
    if source and Path(source).is_file():
        return Path(source)
    raise InputError(f"arm {getattr(arm, 'model', None) and arm.model.name!r} has no URDF file as its source "
                     f"(source={source!r}); pass urdf=path/to/arm.urdf")


def mujoco_urdf(path: str | Path, keep_joints) -> str:
    """The URDF text MuJoCo is given (module docstring): compiler element, no geometry,
    movable joints outside ``keep_joints`` fixed.

    Raises:
        URDFError: the file is missing (``URDFNotFoundError``, also a ``FileNotFoundError``) or not a URDF
            (the checks and words of ``load_arm``).
        ModelError: a joint of ``keep_joints`` is not a movable joint of the URDF.
    """
    root = read_xml(path)  # the same checks and words as load_arm's
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    keep = set(keep_joints)
    movable = set()
    for joint in root.iter("joint"):
        if joint.get("type") in _MOVABLE:
            if joint.get("name") in keep:
                movable.add(joint.get("name"))
            else:
                joint.set("type", "fixed")
    missing = [j for j in keep_joints if j not in movable]
    if missing:
        raise ModelError(f"joints {missing} of the arm are not movable joints of {path}")
    for old in root.findall("mujoco"):
        root.remove(old)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", fusestatic="false", discardvisual="true")
    return ET.tostring(root, encoding="unicode")


def _set_scalar(element, name: str, value: float) -> None:
    """Set a scalar attribute of a spec element; MuJoCo ≥ 4 stores some (damping,
    stiffness) as polynomial coefficients, of which the first is the linear term."""
    current = getattr(element, name)
    if np.ndim(current) == 0:
        setattr(element, name, value)
    else:
        coeffs = np.zeros(np.shape(current))
        coeffs[0] = value
        setattr(element, name, coeffs)


#: [s] The MuJoCo timesteps a SimModel takes: from 1 µs (a control period of 1 ms is then 1,000 steps) to 10 ms.
MIN_TIMESTEP, MAX_TIMESTEP = 1e-6, 1e-2

class SimModel:
    """MuJoCo model of an arm with joint servos, indexed in the arm's joint order.

    Args:
        arm: the :class:`~pnskit.arm.Arm` (its URDF, joint names, effort limits).
        urdf: the URDF file (default :func:`urdf_path` of the arm).
        gains: :class:`~pnskit.sim.servo.ServoGains` (default
            ``ServoGains.from_bandwidth(arm)``: position servo, 30 Hz, ζ = 1).
        effort_limit: (nq,) effort limits τ_max [N·m | N] (default the URDF's).
        gravity: simulate gravity (the Pinocchio model's, −9.81 m/s² along world z by default).
        gravity_compensation: add g(q) to the servo torque, inside the effort clamp.
        timestep: MuJoCo's integration step h [s] (implicit-in-velocity integrator), in
            [``MIN_TIMESTEP``, ``MAX_TIMESTEP``] = [1e-6, 1e-2] s.
        damping, armature: (nq,) joint damping [N·m·s/rad | N·s/m] and armature
            (reflected rotor inertia) [kg·m² | kg]; defaults: the Pinocchio model's, i.e. the
            URDF's ``<dynamics damping>`` (zero for the bundled arm and UR5/UR10, 10–2 N·m·s/rad
            on the xArm7, 1–2 on the Z1) and zero armature. Joint friction is the URDF's
            ``<dynamics friction>`` as MuJoCo imports it (dry friction, 1–2 N·m on the xArm7
            and the Z1); the URDF's joint ranges are MuJoCo limit constraints.
        damping_compensation: add the torque of the joint's own damping at the commanded
            velocity, b q̇_cmd, to the servo torque, inside the effort clamp (:mod:`pnskit.sim.servo`).

    Attributes:
        model: the compiled ``mujoco.MjModel``; spec: the ``mujoco.MjSpec`` it came from.
        qpos_adr, dof_adr: (nq,) indices into ``qpos`` / ``qvel`` of the arm's joints.
        position_actuators, velocity_actuators, feedforward_actuators: (nq,) actuator ids per joint.
        joint_damping: (nq,) the compiled model's joint damping b [N·m·s/rad | N·s/m] (``dof_damping``).
        effort_limit: (nq,) τ_max; gains: the servo gains.
    """

    def __init__(
        self,
        arm,
        urdf: str | Path | None = None,
        *,
        gains: ServoGains | None = None,
        effort_limit=None,
        gravity: bool = True,
        gravity_compensation: bool = True,
        timestep: float = 5e-4,
        damping=None,
        armature=None,
        damping_compensation: bool = True,
    ) -> None:
        mujoco = _mujoco()
        # a bool or a string is no timestep (True ran 1 s steps); below 1 µs a control period is millions of steps
        timestep = as_real(timestep, "timestep", MIN_TIMESTEP, MAX_TIMESTEP)
        if not isinstance(arm, Arm):
            raise InputTypeError(f"arm must be a pnskit Arm, got {type(arm).__name__}")
        self.arm = arm
        names = tuple(arm.joint_names)
        self.joint_names = names
        self.nq = arm.nq
        self.urdf = Path(urdf) if urdf is not None else urdf_path(arm)
        self.gains = gains if gains is not None else ServoGains.from_bandwidth(arm)
        if not isinstance(self.gains, ServoGains) or self.gains.nq != arm.nq:
            raise InputError(f"gains must be ServoGains for {arm.nq} joints, got {self.gains!r}")
        self.effort_limit = effort_limits(arm, effort_limit)
        self.damping = (np.array(arm.model.damping, dtype=float) if damping is None
                        else as_vector(damping, arm.nq, "damping", names))
        self.armature = (np.array(arm.model.armature, dtype=float) if armature is None
                         else as_vector(armature, arm.nq, "armature", names))
        for label, v in (("damping", self.damping), ("armature", self.armature)):
            if (v < 0).any():
                raise InputError(f"{label} must be ≥ 0, got {v}")
        self.gravity = as_flag(gravity, "gravity")
        self.gravity_compensation = as_flag(gravity_compensation, "gravity_compensation")
        self.damping_compensation = as_flag(damping_compensation, "damping_compensation")
        self.timestep = float(timestep)

        text = mujoco_urdf(self.urdf, names)
        try:
            spec = mujoco.MjSpec.from_string(text)
        except ValueError as exc:
            raise URDFError(f"MuJoCo could not load {self.urdf}: {exc}") from exc
        spec.option.timestep = self.timestep
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        g = np.array(arm.model.gravity.linear, dtype=float)  # Pinocchio's: (0, 0, −9.81) m/s²
        spec.option.gravity = g if self.gravity else np.zeros(3)
        if self.gravity_compensation:
            for body in spec.bodies:  # spec.bodies excludes the world body
                body.gravcomp = 1.0
        joints = {j.name: j for j in spec.joints}
        for i, name in enumerate(names):
            j = joints[name]
            _set_scalar(j, "damping", float(self.damping[i]))
            j.armature = float(self.armature[i])
            j.actgravcomp = self.gravity_compensation  # g(q) counts as actuator force: clamped too
            j.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            j.actfrcrange = [-float(self.effort_limit[i]), float(self.effort_limit[i])]
        kp, kv = self.gains.kp, self.gains.kv
        for i, name in enumerate(names):
            a = spec.add_actuator(name=f"{name}_position", target=name,
                                  trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            a.gainprm[0] = kp[i]          # force = kp·ctrl − kp·q
            a.biasprm[:3] = [0.0, -kp[i], 0.0]
            v = spec.add_actuator(name=f"{name}_velocity", target=name,
                                  trntype=mujoco.mjtTrn.mjTRN_JOINT)
            v.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            v.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            v.gainprm[0] = kv[i]          # force = kv·ctrl − kv·q̇
            v.biasprm[:3] = [0.0, 0.0, -kv[i]]
            f = spec.add_actuator(name=f"{name}_feedforward", target=name,
                                  trntype=mujoco.mjtTrn.mjTRN_JOINT)
            f.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            f.biastype = mujoco.mjtBias.mjBIAS_NONE
            f.gainprm[0] = 1.0            # force = ctrl: the damping's torque at q̇_cmd
        try:
            self.model = spec.compile()
        except ValueError as exc:
            raise ModelError(f"MuJoCo could not compile the model of {self.urdf}: {exc}") from exc
        self.spec = spec
        m = self.model

        mj_names = [m.joint(k).name for k in range(m.njnt)]
        if sorted(mj_names) != sorted(names):
            raise ModelError(f"MuJoCo's joints {mj_names} are not the arm's joints {list(names)}")
        jid = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names])
        kinds = m.jnt_type[jid]
        if (kinds == mujoco.mjtJoint.mjJNT_FREE).any() or (kinds == mujoco.mjtJoint.mjJNT_BALL).any():
            raise ModelError("pnskit.sim handles 1-DOF revolute/prismatic joints only")
        self.joint_ids = jid
        self.qpos_adr = m.jnt_qposadr[jid].copy()
        self.dof_adr = m.jnt_dofadr[jid].copy()
        self.joint_body = m.jnt_bodyid[jid].copy()
        self.position_actuators = np.array([m.actuator(f"{n}_position").id for n in names])
        self.velocity_actuators = np.array([m.actuator(f"{n}_velocity").id for n in names])
        self.feedforward_actuators = np.array([m.actuator(f"{n}_feedforward").id for n in names])
        self.joint_damping = m.dof_damping[self.dof_adr].copy()
        self._check_against_pinocchio()

    # ------------------------------------------------------------ state
    def make_data(self):
        """A fresh ``mujoco.MjData`` of the model."""
        return _mujoco().MjData(self.model)

    def set_state(self, data, q, qdot=None) -> None:
        """Write ``q`` (and ``qdot``, default 0) in the arm's joint order into ``data``."""
        data.qpos[self.qpos_adr] = as_vector(q, self.nq, "q", self.joint_names)
        data.qvel[self.dof_adr] = 0.0 if qdot is None else as_vector(qdot, self.nq, "qdot", self.joint_names)

    def q(self, data) -> np.ndarray:
        """Joint positions in the arm's joint order, (nq,) [rad | m]."""
        return data.qpos[self.qpos_adr].copy()

    def qdot(self, data) -> np.ndarray:
        """Joint velocities in the arm's joint order, (nq,) [rad/s | m/s]."""
        return data.qvel[self.dof_adr].copy()

    # ------------------------------------------------------ kinematics
    def _frame(self, frame: str | None):
        f = self.arm.model.frames[self.arm.frame_id(frame or self.arm.end_frame)]
        j = f.parentJoint if hasattr(f, "parentJoint") else f.parent
        body = 0 if j == 0 else int(self.joint_body[j - 1])
        return body, f.placement

    def frame_placement(self, data, frame: str | None = None) -> pin.SE3:
        """World placement of a Pinocchio frame in the simulator (``data`` after kinematics)."""
        body, M = self._frame(frame)
        oMb = pin.SE3(data.xmat[body].reshape(3, 3).copy(), data.xpos[body].copy())
        return oMb * M

    def frame_jacobian(self, data, frame: str | None = None) -> np.ndarray:
        """(6, nq) Jacobian of a frame in the simulator, linear rows first, world-aligned,
        columns in the arm's joint order (``data`` after ``mj_kinematics`` and ``mj_comPos``)."""
        mujoco = _mujoco()
        body, _ = self._frame(frame)
        point = self.frame_placement(data, frame).translation
        jacp = np.zeros((3, self.model.nv))
        jacr = np.zeros((3, self.model.nv))
        mujoco.mj_jac(self.model, data, jacp, jacr, point, body)
        return np.vstack([jacp, jacr])[:, self.dof_adr]

    def mass_matrix(self, data) -> np.ndarray:
        """(nq, nq) joint-space mass matrix ``M(q)`` in the arm's joint order [kg·m² | kg]
        (``mj_fullM``; ``data`` after ``mj_forward``)."""
        mujoco = _mujoco()
        M = np.zeros((self.model.nv, self.model.nv))
        if hasattr(data, "qM"):  # MuJoCo 3: mj_fullM(m, dst, qM)
            mujoco.mj_fullM(self.model, M, data.qM)
        else:  # MuJoCo ≥ 4: mj_fullM(m, d, dst)
            mujoco.mj_fullM(self.model, data, M)
        return M[np.ix_(self.dof_adr, self.dof_adr)]

    def evaluate(self, q, data=None):
        """Run MuJoCo's forward pass at ``q`` (zero velocity) and return ``data``."""
        mujoco = _mujoco()
        data = self.make_data() if data is None else data
        self.set_state(data, q)
        mujoco.mj_forward(self.model, data)
        return data

    def _check_against_pinocchio(self, tol: float = 1e-6) -> None:
        """The end frame at a fixed configuration agrees with Pinocchio (catches a locked
        joint welded away from 0, or a URDF that is not the arm's)."""
        q = self.arm.random_configuration(12345)
        data = self.evaluate(q)
        p_mj = self.frame_placement(data).translation
        p_pin = self.arm.position(q)
        err = float(np.linalg.norm(p_mj - p_pin))
        if not err <= tol:
            raise ModelError(
                f"the MuJoCo model of {self.urdf} puts {self.arm.end_frame} {err:.3g} m away from Pinocchio's "
                "(a locked joint not at 0, or a URDF that is not the arm's?)")
