"""Model and differential kinematics of a serial arm (paper, section 2).

:class:`Arm` wraps a Pinocchio model of a serial chain and exposes the
quantities the paper works with:

* the Jacobian of eq. (1), ``J = [[d_0 … d_{m-1}], [t_0 … t_{m-1}]]``, linear
  rows first, expressed in world-aligned axes at the origin of a frame
  (Pinocchio's ``LOCAL_WORLD_ALIGNED``), so ``J q̇ = [v; ω]`` with ``v`` the
  velocity of the frame origin in m/s and ``ω`` the angular velocity in rad/s;
* its singular values and Yoshikawa's manipulability ``S = √det(J Jᵀ)``
  (eq. 3);
* the arm/wrist decomposition of section 3: at the wrist centre C the linear
  block ``[d_0 … d_4]`` of the positioning joints and the angular block
  ``[t_5 … t_7]`` of the wrist.

Units: metres, radians, seconds. Joint vectors are in the model's joint order
(for the bundled arm ``TR TL SH UA EL LA WT WP``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ._lazy import LazyModule
from .errors import (
    InputError,
    ModelError,
    UnknownFrameError,
    UnknownJointError,
    URDFError,
)
from .urdf_check import (
    captured_stderr,
    check_structure,
    check_urdf,
    mimics_to_lock,
    urdfdom_failure,
    warn_urdfdom_complaints,
)
from .validation import as_configuration, as_vector

lapack = LazyModule("scipy.linalg.lapack")  # scipy costs ~0.3 s to import: on first use only
resources = LazyModule("importlib.resources")  # only default_urdf_path needs it
kernel = LazyModule("pnskit.kernel")  # numba: on the first compiled kinematics only (import pnskit.arm stays light)

__all__ = ["Arm", "Decomposition", "load_arm", "check_urdf", "default_urdf_path", "enforced_limit"]


def enforced_limit(limit) -> np.ndarray:
    """A speed or acceleration limit as the envelope enforces it: a value a URDF does not state
    (0, negative or not finite) is no limit, ``inf`` (:class:`~pnskit.pns.envelope.Envelope` reads
    them so); use it wherever a ratio |q̇|/v or a path speed is taken from the arm's limits."""
    v = np.asarray(limit, dtype=float)
    return np.where(np.isfinite(v) & (v > 0), v, np.inf)

#: Joint names of the paper's RTR⁶ arm, in chain order (Fig. 1).
RTR6_JOINTS = ("TR", "TL", "SH", "UA", "EL", "LA", "WT", "WP")

#: Acceleration limits of the bundled arm [rad/s², m/s² for TL], the "max acceleration"
#: column of robot-spec.md (a URDF has no acceleration limits), in RTR6_JOINTS order.
RTR6_ACCELERATION_LIMIT = (2.0, 0.5, 4.0, 4.0, 4.0, 4.0, 8.0, 8.0)

#: Default acceleration limit of an arm that states none: ``a = factor · v`` [1/s],
#: i.e. full speed is reached from rest in 1/factor = 0.5 s — deliberately gentle; pass
#: the arm's datasheet values through ``acceleration_limit`` where they are known.
DEFAULT_ACCELERATION_FACTOR = 2.0

#: [rad | m] Rounding accepted outside the joint limits by :meth:`Arm.check_within_limits`.
LIMIT_TOLERANCE = 1e-9


def default_urdf_path() -> Path:
    """Path of the bundled URDF of the paper's 8-DOF arm (``robot/rtr6.urdf``)."""
    packaged = resources.files("pnskit") / "data" / "rtr6.urdf"
    path = Path(str(packaged))
    if path.is_file():
        return path
    # Running from a source tree whose data link was not materialised.
    fallback = Path(__file__).resolve().parents[2] / "robot" / "rtr6.urdf"
    if fallback.is_file():
        return fallback
    raise FileNotFoundError(f"bundled URDF not found at {path} nor {fallback}")


@dataclass(frozen=True)
class Decomposition:
    """Arm/wrist split of the Jacobian at the wrist centre (paper, section 3).

    Attributes:
        positioning: ``[d_0 … d_{m-4}]``, the linear-velocity block of the
            positioning joints at the wrist centre, shape ``(3, m-3)`` [m/s per
            joint unit]. Rank < 3 ⇔ no linear motion reserve at C (Case 1,
            manifolds L1–L4).
        wrist: ``[t_{m-3} … t_{m-1}]``, the angular-velocity block of the last
            three joints, shape ``(3, 3)`` [rad/s per rad]. Rank < 3 ⇔ the
            wrist is singular (Case 2, WT ∈ {0, ±π}).
        positioning_joints, wrist_joints: the joint names of the columns.
        jacobian: the full ``(6, m)`` Jacobian at the wrist centre.
    """

    positioning: np.ndarray
    wrist: np.ndarray
    positioning_joints: tuple[str, ...]
    wrist_joints: tuple[str, ...]
    jacobian: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        """Access a block by the paper's names: ``"d0…d4"`` or ``"t5…t7"``."""
        aliases = {
            "positioning": self.positioning,
            "wrist": self.wrist,
            f"d0…d{len(self.positioning_joints) - 1}": self.positioning,
            f"d0...d{len(self.positioning_joints) - 1}": self.positioning,
        }
        m = len(self.positioning_joints) + len(self.wrist_joints)
        aliases[f"t{m - 3}…t{m - 1}"] = self.wrist
        aliases[f"t{m - 3}...t{m - 1}"] = self.wrist
        if name not in aliases:
            raise KeyError(f"unknown block {name!r}; valid: {sorted(aliases)}")
        return aliases[name]


class Arm:
    """A serial arm: Pinocchio model + data and the kinematic quantities of the paper.

    Build one with :func:`load_arm` (URDF) or :meth:`Arm.from_model`.

    Attributes:
        model, data: the Pinocchio model and its data (reused across calls, so
            an ``Arm`` is not thread-safe; use one per thread).
        joint_names: tuple of the actuated joint names in chain order.
        nq: number of joints ``m`` (the model must have ``nq == nv``).
        lower, upper: position limits [rad or m], arrays of shape ``(nq,)``.
        velocity_limit: speed limits [rad/s or m/s], shape ``(nq,)``.
        acceleration_limit: acceleration limits [rad/s² or m/s²], shape ``(nq,)``:
            the ``acceleration_limit`` argument, else
            :data:`DEFAULT_ACCELERATION_FACTOR` × ``velocity_limit`` (URDFs state none).
        wrist_centre: name of the frame used for :meth:`decomposition`.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        source: str | None = None,
        wrist_centre: str | None = None,
        end_frame: str | None = None,
        acceleration_limit: Sequence[float] | None = None,
    ) -> None:
        _check_serial(model, source)
        if model.nq == 0:
            raise ModelError(f"{source or model.name}: the model has no joint to move (nq = 0)")
        self.model = model
        self.data = model.createData()
        self.source = source
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self.nq: int = model.nq
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        if not np.all(self.lower <= self.upper):  # NaN too: no configuration would be inside the limits
            crossed = ", ".join(f"{self.joint_names[i]} [{self.lower[i]:g}, {self.upper[i]:g}]"
                                for i in np.flatnonzero(~(self.lower <= self.upper)))
            raise ModelError(f"{source or model.name}: joint limits with lower > upper: {crossed}")
        self.velocity_limit = np.array(model.velocityLimit, dtype=float)
        if acceleration_limit is None:
            v = self.velocity_limit
            stated = np.isfinite(v) & (v > 0) & (v < 1e300)  # URDFs without a limit give 0 or float max
            self.acceleration_limit = np.where(stated, DEFAULT_ACCELERATION_FACTOR * np.where(stated, v, 0.0), np.inf)
        else:
            acc = as_vector(acceleration_limit, self.nq, "acceleration_limit", self.joint_names)
            if np.any(acc <= 0):
                bad = [self.joint_names[i] for i in np.flatnonzero(acc <= 0)]
                raise InputError(f"acceleration_limit must be positive; not for {bad}")
            self.acceleration_limit = acc
        self.joint_types: tuple[str, ...] = tuple(
            _joint_kind(model.joints[i]) for i in range(1, model.njoints)
        )
        self._frame_ids: dict[str, int] = {}
        for fid, frame in enumerate(model.frames):
            self._frame_ids.setdefault(frame.name, fid)
        self.frame_names: tuple[str, ...] = tuple(self._frame_ids)
        # the default end frame hangs off the chain's last joint: the file's last frame need not
        # (Fetch's spherized URDF lists a torso collision link last, whose J has rank 1)
        tip = [f.name for f in model.frames if f.parentJoint == model.njoints - 1]
        for given, what in ((end_frame, "end_frame"), (wrist_centre, "wrist_centre")):
            if given is not None and given not in self._frame_ids:  # refused here, not at the first Jacobian
                raise UnknownFrameError(str(given), self.frame_names, f"as {what}")
        self.end_frame = end_frame or ("E" if "E" in self._frame_ids else (tip or [model.frames[-1].name])[-1])
        self.wrist_centre = wrist_centre or ("C" if "C" in self._frame_ids else None)
        self._ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._chains: dict[int, object] = {}  # frame id -> its compiled chain (or None: not a chain)

    # ------------------------------------------------------------------ build
    @classmethod
    def from_model(cls, model: pin.Model, **kwargs) -> Arm:
        """Wrap an existing Pinocchio model (e.g. from example-robot-data)."""
        return cls(model, **kwargs)

    def __repr__(self) -> str:
        return f"Arm({self.model.name!r}, joints={self.joint_names}, end_frame={self.end_frame!r})"

    # ------------------------------------------------------------- utilities
    def frame_id(self, frame: str) -> int:
        """Index of a frame by name; :class:`UnknownFrameError` lists the valid ones."""
        try:
            return self._frame_ids[frame]
        except (KeyError, TypeError):
            raise UnknownFrameError(frame, self.frame_names) from None

    def check_q(self, q, name: str = "q") -> np.ndarray:
        """Validate a configuration: shape ``(nq,)``, finite; returns a float array. Errors call it
        ``name`` (e.g. ``"q_goal"``)."""
        return as_configuration(q, self.nq, self.joint_names, name)

    def check_within_limits(self, q, name: str = "q", tolerance: float = LIMIT_TOLERANCE) -> np.ndarray:
        """:meth:`check_q`, then inside the joint limits to ``tolerance`` [rad | m]: the configuration
        clipped into them (rounding stays out of the limits). Errors call it ``name``.

        Raises:
            InputError: as :meth:`check_q`, or a joint outside its limits (each named, with its range).
        """
        q = self.check_q(q, name)
        out = (q < self.lower - tolerance) | (q > self.upper + tolerance)
        if out.any():
            bad = ", ".join(f"{self.joint_names[i]}={q[i]:.6g} not in [{self.lower[i]:.6g}, {self.upper[i]:.6g}]"
                            for i in np.flatnonzero(out))
            raise InputError(f"{name} is outside the joint limits: {bad}")
        return np.clip(q, self.lower, self.upper)

    def neutral(self) -> np.ndarray:
        """The zero pose (all joints at 0; TL at its lower limit clipped into range)."""
        return np.clip(np.zeros(self.nq), self.lower, self.upper)

    def random_configuration(self, rng: np.random.Generator | int | None = None, n: int | None = None) -> np.ndarray:
        """Uniform random configuration(s) within the joint limits."""
        rng = np.random.default_rng(rng)
        shape = (self.nq,) if n is None else (n, self.nq)
        return rng.uniform(self.lower, self.upper, size=shape)

    def joint_index(self, name: str) -> int:
        """Index of a joint in ``q`` by name; :class:`UnknownJointError` lists the valid ones."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise UnknownJointError(name, self.joint_names) from None

    # ------------------------------------------------------------ kinematics
    def placement(self, q, frame: str | None = None) -> pin.SE3:
        """World placement of a frame (forward kinematics)."""
        fid = self.frame_id(frame or self.end_frame)
        q = self.check_q(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[fid].copy()

    def position(self, q, frame: str | None = None) -> np.ndarray:
        """World position of a frame's origin [m], shape ``(3,)``."""
        return self.placement(q, frame).translation.copy()

    def jacobian(self, q, frame: str | None = None) -> np.ndarray:
        """Jacobian of eq. (1) at a frame, shape ``(6, nq)``.

        Rows: linear velocity of the frame origin (3, m/s) then angular velocity
        (3, rad/s), both in world-aligned axes (``LOCAL_WORLD_ALIGNED``).
        """
        fid = self.frame_id(frame or self.end_frame)
        q = self.check_q(q)
        # Pinocchio returns a 1-D (6,) array for a one-joint model: always (6, nv)
        return pin.computeFrameJacobian(self.model, self.data, q, fid, self._ref).reshape(6, -1)

    def frame_jacobian(self, q: np.ndarray, frame_id: int) -> np.ndarray:
        """Hot-path Jacobian of eq. (1), ``(6, nq)``, world-aligned, linear rows first.

        No validation: ``q`` must be a finite float64 ``(nq,)`` array (e.g. from
        :meth:`check_q`) and ``frame_id`` an index from :meth:`frame_id`. Also leaves
        the frame's placement in ``data.oMf[frame_id]`` (see :class:`pnskit.state.ArmState`).
        """
        return pin.computeFrameJacobian(self.model, self.data, q, frame_id, self._ref).reshape(6, -1)

    def frame_kinematics(self, q: np.ndarray, frame_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hot-path ``(J (6, nq), position (3,), rotation (3, 3))`` of a frame, world-aligned: one
        compiled call when the arm is a serial chain of 1-DOF joints
        (:class:`pnskit.kernel.ChainKernel`, equal to Pinocchio's to rounding), Pinocchio otherwise.
        No validation (as :meth:`frame_jacobian`)."""
        chain = self._chain(frame_id)
        if chain is not None:
            return chain.kinematics(q)
        J = pin.computeFrameJacobian(self.model, self.data, q, frame_id, self._ref).reshape(6, -1)
        oMf = self.data.oMf[frame_id]
        return J, oMf.translation.copy(), oMf.rotation.copy()


    def _chain(self, frame_id: int):
        """The compiled chain of a frame (read and checked once per arm), or None where the arm is not a chain."""
        chain = self._chains.get(frame_id, False)
        if chain is False:
            try:
                chain = kernel.ChainKernel.from_model(self.model, frame_id)
            except ModelError:
                chain = None
            self._chains[frame_id] = chain
        return chain

    def chain_kernel(self, frame: int | str | None = None):
        """The :class:`pnskit.kernel.ChainKernel` of a frame (its index or name; default the end frame),
        read from the model (and checked against Pinocchio) once per arm and kept: the planners build
        their checkers from it on every call. Raises :class:`~pnskit.errors.ModelError` where the arm is
        not a serial chain of 1-DOF joints, :class:`UnknownFrameError` for a frame the arm does not have."""
        if frame is None or isinstance(frame, str):
            frame_id = self.frame_id(self.end_frame if frame is None else frame)
        elif isinstance(frame, (int, np.integer)) and not isinstance(frame, bool) and 0 <= frame < self.model.nframes:
            frame_id = int(frame)
        else:
            raise UnknownFrameError(frame, self.frame_names)
        chain = self._chain(frame_id)
        if chain is None:
            return kernel.ChainKernel.from_model(self.model, frame_id)  # raises the ModelError saying why
        return chain

    def singular_values(self, q, frame: str | None = None) -> np.ndarray:
        """Singular values of the ``(6, nq)`` Jacobian, descending, shape ``(min(6, nq),)``."""
        return singular_values_of(self.jacobian(q, frame))

    def manipulability(self, q, frame: str | None = None) -> float:
        """Yoshikawa's measure S = √det(J Jᵀ) (eq. 3), computed as ∏σ_i."""
        return float(np.prod(self.singular_values(q, frame)))

    def decomposition(self, q) -> Decomposition:
        """Arm/wrist blocks of the Jacobian at the wrist centre (section 3)."""
        if self.wrist_centre is None:
            raise ModelError(
                "this arm has no wrist-centre frame; pass wrist_centre=... to Arm() "
                f"(frames: {', '.join(self.frame_names)})"
            )
        if self.nq < 4:
            raise ModelError(f"the decomposition needs at least 4 joints, this arm has {self.nq}")
        J = self.jacobian(q, self.wrist_centre)
        k = self.nq - 3
        return Decomposition(
            positioning=J[:3, :k].copy(),
            wrist=J[3:, k:].copy(),
            positioning_joints=self.joint_names[:k],
            wrist_joints=self.joint_names[k:],
            jacobian=J,
        )


#: Range [rad] given to a URDF ``continuous`` joint by :func:`load_arm` (± a full turn).
CONTINUOUS_RANGE = 2.0 * math.pi


def load_arm(
    urdf_path: str | Path | None = None,
    *,
    locked_joints: Sequence[str] = (),
    wrist_centre: str | None = None,
    end_frame: str | None = None,
    acceleration_limit: Sequence[float] | None = None,
    continuous_range: float = CONTINUOUS_RANGE,
) -> Arm:
    """Load a serial arm from a URDF file (default: the bundled RTR⁶ arm).

    Args:
        urdf_path: path to a URDF; ``None`` loads ``robot/rtr6.urdf``.
        locked_joints: joints to freeze at zero (e.g. a gripper's fingers, which
            would otherwise make the model a tree).
        wrist_centre, end_frame: frame names used by :meth:`Arm.decomposition`
            and as the default frame (defaults ``"C"`` and ``"E"`` when present,
            else the last frame attached to the chain's last joint).
        acceleration_limit: (nq,) [rad/s², m/s²]. Default: for the bundled arm
            the spec's column (:data:`RTR6_ACCELERATION_LIMIT`), for any other
            :data:`DEFAULT_ACCELERATION_FACTOR` × the URDF's velocity limits.
        continuous_range: [rad] the range ``[−r, r]`` given to ``continuous`` joints. Pinocchio
            models an unbounded joint by (cos θ, sin θ) (nq = 2, nv = 1); pnskit's joint
            coordinates are angles, so such a joint is loaded as a revolute joint with this range
            (default 2π: a full turn either way from zero). Its speed and effort limits are the
            URDF's; the range is a software limit that the envelope then keeps.

    A broken file gives one :class:`URDFError` naming the file and the problem, and
    nothing on stderr. Before Pinocchio sees the file, :func:`~pnskit.urdf_check.check_structure`
    checks its tree on the XML (one parent per link, one root, no cycle, known joint types,
    joints between links that exist): urdfdom, the C++ parser under Pinocchio, crashes the
    interpreter on some broken trees. urdfdom writes its errors to the process's stderr, which
    is captured while it parses; when it fails, :func:`check_urdf` (yourdfpy) names the
    problem, else urdfdom's own words are quoted in the message. A file that parses costs no
    yourdfpy import (0.6 s); what urdfdom says about a file it still accepts (e.g. an
    ``<inertial>`` without mass) becomes a :class:`~pnskit.errors.URDFWarning`.

    ``<mimic>`` joints (``q_j = multiplier · q_leader + offset``) are not coupled: pnskit moves
    every joint of the chain on its own. A mimic joint on the trunk of the tree (above its first
    branching, where an arm's joints are) is refused (:class:`ModelError` naming it and the way
    out: ``locked_joints=[...]``); one below it (a gripper's mimic fingers) is locked at 0 like a
    ``locked_joints`` entry, with a :class:`~pnskit.errors.URDFWarning` saying so.

    Raises:
        URDFNotFoundError: the file does not exist (a ``FileNotFoundError``; the message names it).
        URDFError: the file is not a valid URDF (the message names it and the problem).
        ModelError: the model is not a serial chain of 1-DOF joints, or a mimic joint is in it.
        UnknownJointError: a name in ``locked_joints`` is not a joint of the model.
    """
    path = default_urdf_path() if urdf_path is None else Path(urdf_path)
    root = check_structure(path)  # before urdfdom, which can crash on a broken tree
    locked = list(locked_joints)
    for mimic in mimics_to_lock(path, root, locked):
        locked.append(mimic.joint)
    failure: Exception | None = None
    with captured_stderr() as urdfdom:
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError from C++
            failure = exc
    if failure is not None:
        raise urdfdom_failure(path, urdfdom.text, failure) from failure
    if _has_continuous(model):
        if not (math.isfinite(continuous_range) and continuous_range > 0):
            raise InputError(f"continuous_range must be a positive number of radians, got {continuous_range!r}")
        with captured_stderr():
            model = pin.buildModelFromXML(_continuous_as_revolute(path, float(continuous_range)))
    warn_urdfdom_complaints(path, urdfdom.text)  # about a file urdfdom still accepted
    if model.njoints <= 1:
        raise URDFError(f"URDF {path} defines no movable joint")
    if locked:
        ids = []
        for name in locked:
            if not model.existJointName(name):
                raise UnknownJointError(name, model.names[1:], "in locked_joints")
            if model.getJointId(name) in ids:
                raise InputError(f"locked_joints names {name!r} twice: {list(locked_joints)}")
            ids.append(model.getJointId(name))
        if len(ids) >= model.njoints - 1:
            raise ModelError(f"URDF {path}: locked_joints {list(locked_joints)} lock every joint: no joint would move")
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    if acceleration_limit is None and not locked and _is_bundled(path):
        acceleration_limit = RTR6_ACCELERATION_LIMIT
    return Arm(model, source=str(path), wrist_centre=wrist_centre, end_frame=end_frame,
               acceleration_limit=acceleration_limit)


def _has_continuous(model: pin.Model) -> bool:
    """Whether a joint of ``model`` is an unbounded revolute one ((cos θ, sin θ): nq = 2, nv = 1)."""
    return any(model.joints[i].nq == 2 and model.joints[i].nv == 1 for i in range(1, model.njoints))


def _continuous_as_revolute(path: Path, half_range: float) -> str:
    """The URDF's XML with every ``continuous`` joint made ``revolute`` on ``[−half_range, half_range]``
    (its ``<limit>`` speed and effort kept; a joint without ``<limit>`` gets one with effort and
    velocity 0, i.e. not stated, as urdfdom reads a continuous joint without one)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    for joint in root.findall("joint"):  # the robot's joints (a <transmission> has <joint> elements too)
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit", {"effort": "0", "velocity": "0"})
        limit.set("lower", repr(-half_range))
        limit.set("upper", repr(half_range))
    return ET.tostring(root, encoding="unicode")


# ----------------------------------------------------------------- helpers
def _is_bundled(path: Path) -> bool:
    """Whether ``path`` holds the bundled URDF (same bytes), wherever it lies."""
    bundled = default_urdf_path()
    try:
        return path.resolve() == bundled.resolve() or path.read_bytes() == bundled.read_bytes()
    except OSError:
        return False


def singular_values_of(J: np.ndarray) -> np.ndarray:
    """Singular values of a finite matrix, descending (LAPACK dgesdd, no vectors).

    Calls LAPACK directly: the same routine numpy uses, without its wrapper
    overhead (about 2× faster on a 6×8 matrix).
    """
    _, s, _, info = lapack.dgesdd(J, compute_uv=0)
    if info != 0:  # only for non-finite input, which validation stops earlier
        raise np.linalg.LinAlgError(f"SVD did not converge (LAPACK info={info})")
    return s


def _joint_kind(joint) -> str:
    short = joint.shortname()
    if "Prismatic" in short or short.startswith("JointModelP"):
        return "prismatic"
    if "Revolute" in short or short.startswith("JointModelR"):
        return "revolute"
    return short


def _check_serial(model: pin.Model, source: str | None) -> None:
    where = f" ({source})" if source else ""
    for i in range(1, model.njoints):
        joint = model.joints[i]
        if joint.nq != 1 or joint.nv != 1:
            raise ModelError(
                f"joint {model.names[i]!r}{where} has nq={joint.nq}, nv={joint.nv}; "
                "pnskit handles serial chains of 1-DOF revolute/prismatic joints"
                + (" (a continuous joint: load_arm(urdf) loads it as revolute on ±continuous_range)"
                   if joint.nq == 2 and joint.nv == 1 else "")
            )
        if model.parents[i] != i - 1:
            children = [model.names[j] for j in range(1, model.njoints) if model.parents[j] == model.parents[i]]
            raise ModelError(
                f"model{where} is not a serial chain: joint {model.names[model.parents[i]]!r} "
                f"has several child joints ({', '.join(children)}); lock the extra joints with "
                "load_arm(..., locked_joints=[...])"
            )
