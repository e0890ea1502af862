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
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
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
    URDFNotFoundError,
    URDFWarning,
)
from .validation import as_configuration, as_vector

lapack = LazyModule("scipy.linalg.lapack")  # scipy costs ~0.3 s to import: on first use only
resources = LazyModule("importlib.resources")  # only default_urdf_path needs it
kernel = LazyModule("pnskit.kernel")  # numba: on the first compiled kinematics only (import pnskit.arm stays light)

__all__ = ["Arm", "Decomposition", "load_arm", "check_urdf", "default_urdf_path"]

#: Joint names of the paper's RTR⁶ arm, in chain order (Fig. 1).
RTR6_JOINTS = ("TR", "TL", "SH", "UA", "EL", "LA", "WT", "WP")

#: Acceleration limits of the bundled arm [rad/s², m/s² for TL], the "max acceleration"
#: column of robot-spec.md (a URDF has no acceleration limits), in RTR6_JOINTS order.
RTR6_ACCELERATION_LIMIT = (2.0, 0.5, 4.0, 4.0, 4.0, 4.0, 8.0, 8.0)

#: Default acceleration limit of an arm that states none: ``a = factor · v`` [1/s],
#: i.e. full speed is reached from rest in 1/factor = 0.5 s — deliberately gentle; pass
#: the arm's datasheet values through ``acceleration_limit`` where they are known.
DEFAULT_ACCELERATION_FACTOR = 2.0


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
        self.model = model
        self.data = model.createData()
        self.source = source
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self.nq: int = model.nq
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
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
        self.end_frame = end_frame or ("E" if "E" in self._frame_ids else model.frames[-1].name)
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
        return pin.computeFrameJacobian(self.model, self.data, q, fid, self._ref)

    def frame_jacobian(self, q: np.ndarray, frame_id: int) -> np.ndarray:
        """Hot-path Jacobian of eq. (1), ``(6, nq)``, world-aligned, linear rows first.

        No validation: ``q`` must be a finite float64 ``(nq,)`` array (e.g. from
        :meth:`check_q`) and ``frame_id`` an index from :meth:`frame_id`. Also leaves
        the frame's placement in ``data.oMf[frame_id]`` (see :class:`pnskit.state.ArmState`).
        """
        return pin.computeFrameJacobian(self.model, self.data, q, frame_id, self._ref)

    def frame_kinematics(self, q: np.ndarray, frame_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hot-path ``(J (6, nq), position (3,), rotation (3, 3))`` of a frame, world-aligned: one
        compiled call when the arm is a serial chain of 1-DOF joints
        (:class:`pnskit.kernel.ChainKernel`, equal to Pinocchio's to rounding), Pinocchio otherwise.
        No validation (as :meth:`frame_jacobian`)."""
        chain = self._chains.get(frame_id, False)
        if chain is False:
            try:
                chain = kernel.ChainKernel.from_model(self.model, frame_id)
            except ModelError:
                chain = None
            self._chains[frame_id] = chain
        if chain is not None:
            return chain.kinematics(q)  # type: ignore[attr-defined]
        J = pin.computeFrameJacobian(self.model, self.data, q, frame_id, self._ref)
        oMf = self.data.oMf[frame_id]
        return J, oMf.translation.copy(), oMf.rotation.copy()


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
            else the last frame).
        acceleration_limit: (nq,) [rad/s², m/s²]. Default: for the bundled arm
            the spec's column (:data:`RTR6_ACCELERATION_LIMIT`), for any other
            :data:`DEFAULT_ACCELERATION_FACTOR` × the URDF's velocity limits.
        continuous_range: [rad] the range ``[−r, r]`` given to ``continuous`` joints. Pinocchio
            models an unbounded joint by (cos θ, sin θ) (nq = 2, nv = 1); pnskit's joint
            coordinates are angles, so such a joint is loaded as a revolute joint with this range
            (default 2π: a full turn either way from zero). Its speed and effort limits are the
            URDF's; the range is a software limit that the envelope then keeps.

    A broken file gives one :class:`URDFError` naming the file and the problem, and
    nothing on stderr: urdfdom (the C++ parser under Pinocchio) writes its errors to
    the process's stderr, which is captured while it parses; when it fails,
    :func:`check_urdf` (yourdfpy) names the problem, else urdfdom's own words are
    quoted in the message. A file that parses costs no yourdfpy import (0.6 s); what
    urdfdom says about a file it still accepts (e.g. an ``<inertial>`` without mass)
    becomes a :class:`URDFWarning`.

    Raises:
        URDFNotFoundError: the file does not exist (a ``FileNotFoundError``; the message names it).
        URDFError: the file is not a valid URDF (the message names it and the problem).
        ModelError: the model is not a serial chain of 1-DOF joints.
        UnknownJointError: a name in ``locked_joints`` is not a joint of the model.
    """
    path = default_urdf_path() if urdf_path is None else Path(urdf_path)
    if not path.is_file():
        raise URDFNotFoundError(f"URDF file not found: {path}")
    failure: Exception | None = None
    with _captured_stderr() as urdfdom:
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError from C++
            failure = exc
    if failure is not None:
        check_urdf(path)  # names the problem (URDFError) where yourdfpy sees it
        detail = _urdfdom_messages(urdfdom.text) or str(failure)
        raise URDFError(f"could not parse URDF {path}: {detail}") from failure
    if _has_continuous(model):
        if not (math.isfinite(continuous_range) and continuous_range > 0):
            raise InputError(f"continuous_range must be a positive number of radians, got {continuous_range!r}")
        with _captured_stderr():
            model = pin.buildModelFromXML(_continuous_as_revolute(path, float(continuous_range)))
    if urdfdom.text.strip():  # complaints about a file urdfdom still accepted
        warnings.warn(f"URDF {path}: urdfdom reported (the model was built regardless): "
                      f"{_urdfdom_messages(urdfdom.text)}", URDFWarning, stacklevel=2)
    if model.njoints <= 1:
        raise URDFError(f"URDF {path} defines no movable joint")
    if locked_joints:
        ids = []
        for name in locked_joints:
            if not model.existJointName(name):
                raise UnknownJointError(name, model.names[1:], "in locked_joints")
            ids.append(model.getJointId(name))
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    if acceleration_limit is None and not locked_joints and _is_bundled(path):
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
    for joint in root.iter("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit", {"effort": "0", "velocity": "0"})
        limit.set("lower", repr(-half_range))
        limit.set("upper", repr(half_range))
    return ET.tostring(root, encoding="unicode")


# ------------------------------------------------------------- URDF check
#: Joint types of the URDF specification (urdfdom rejects any other).
URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


def check_urdf(path: str | Path) -> None:
    """Check that ``path`` holds a URDF that Pinocchio's parser (urdfdom) accepts.

    Checks, in order, each failure raising :class:`URDFError` naming the file and the
    problem: the file exists (:class:`URDFNotFoundError`); it is well-formed XML (with
    the line and column of the first error); its root is a named ``<robot>``; link and
    joint names are unique; every joint has a known type and a parent and child link
    that exist; revolute and prismatic joints have a ``<limit>`` with ``effort`` and
    ``velocity``; every number parses; the links form one tree (one root link, no link
    with two parent joints, no cycle). Meshes are neither resolved nor loaded.

    A valid URDF need not be a serial chain; that is :class:`Arm`'s check
    (:class:`ModelError`), since ``load_arm(..., locked_joints=...)`` can make it one.
    """
    from lxml import etree  # yourdfpy's XML library, imported only here (load time)

    path = Path(path)
    if not path.is_file():
        raise URDFNotFoundError(f"URDF file not found: {path}")
    try:
        root = etree.parse(str(path), parser=etree.XMLParser(remove_blank_text=True)).getroot()
    except etree.XMLSyntaxError as exc:
        raise URDFError(f"URDF {path} is not well-formed XML: {exc.msg}") from None
    except OSError as exc:
        raise URDFError(f"URDF {path} cannot be read: {exc}") from None
    if root.tag != "robot":
        raise URDFError(f"URDF {path}: the root element is <{root.tag}>, not <robot>")
    if not root.get("name"):
        raise URDFError(f"URDF {path}: the <robot> element has no name attribute")
    robot = _parse_with_yourdfpy(path, root)
    problems = _tree_problems(robot)
    if problems:
        raise URDFError(f"URDF {path} is not valid: " + "; ".join(problems))


def _parse_with_yourdfpy(path: Path, root) -> object:
    """yourdfpy's model of the already parsed XML (no scene graph, no meshes)."""
    import io

    import yourdfpy
    from lxml import etree

    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(etree.tostring(root)),
            build_scene_graph=False, load_meshes=False,
            build_collision_scene_graph=False, load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy reads untrusted text: any error is the file's
        # yourdfpy converts every number as it reads: locate the element it stopped at.
        where = _first_bad_number(root) or "yourdfpy cannot read it"
        raise URDFError(f"URDF {path}: {where}: {type(exc).__name__}: {exc}") from None
    return urdf.robot


def _first_bad_number(root) -> str:
    """``"<tag> of <joint|link> NAME"`` for the first numeric attribute that does not parse."""
    numeric = {"xyz", "rpy", "lower", "upper", "effort", "velocity", "value", "damping",
               "friction", "radius", "length", "size", "scale", "multiplier", "offset",
               "ixx", "ixy", "ixz", "iyy", "iyz", "izz", "rising", "falling",
               "soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"}
    for owner in root:
        if owner.tag not in ("joint", "link"):
            continue
        for element in owner.iter():
            for key, text in element.attrib.items():
                if key not in numeric:
                    continue
                try:
                    [float(x) for x in text.split()]
                except ValueError:
                    return f"<{element.tag} {key}={text!r}> of {owner.tag} {owner.get('name')!r}"
    return ""


def _tree_problems(robot) -> list[str]:
    """What urdfdom would reject in the links and joints of a yourdfpy ``Robot``."""
    problems = _name_problems(robot)
    links = {link.name for link in robot.links}
    parent_of: dict[str, str] = {}  # link -> the joint whose child it is
    for j in robot.joints:
        problems += _joint_problems(j, links)
        if j.child in links:
            if j.child in parent_of:
                problems.append(f"link {j.child!r} is the child of two joints ({parent_of[j.child]!r}, {j.name!r})")
            else:
                parent_of[j.child] = j.name
    return problems or _topology_problems(robot, parent_of)


def _name_problems(robot) -> list[str]:
    problems = []
    if not robot.links:
        problems.append("no <link>")
    for kind, names in (("link", [lk.name for lk in robot.links]), ("joint", [j.name for j in robot.joints])):
        if any(not n for n in names):
            problems.append(f"a <{kind}> has no name")
        dup = sorted({n for n in names if n and names.count(n) > 1})
        if dup:
            problems.append(f"{kind} names used more than once: {', '.join(dup)}")
    return problems


def _joint_problems(j, links: set[str]) -> list[str]:
    problems = []
    if j.type not in URDF_JOINT_TYPES:
        problems.append(f"joint {j.name!r} has type {j.type!r}, not one of {', '.join(URDF_JOINT_TYPES)}")
    for role, link in (("parent", j.parent), ("child", j.child)):
        if not link:
            problems.append(f"joint {j.name!r} has no <{role} link=...>")
        elif link not in links:
            problems.append(f"joint {j.name!r}: {role} link {link!r} is not defined")
    if j.type in ("revolute", "prismatic"):
        if j.limit is None:
            problems.append(f"{j.type} joint {j.name!r} has no <limit>")
        else:
            missing = [a for a in ("effort", "velocity") if getattr(j.limit, a) is None]
            if missing:
                problems.append(f"the <limit> of joint {j.name!r} lacks {' and '.join(missing)}")
    return problems


def _topology_problems(robot, parent_of: dict[str, str]) -> list[str]:
    """One root link, and every link reaches it through its parents (no cycle)."""
    links = [lk.name for lk in robot.links]
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        return [f"{len(roots)} root links ({', '.join(roots)}); a URDF is one tree with one root"
                if roots else "no root link: the joints form a cycle"]
    parent_link = {j.child: j.parent for j in robot.joints}
    for link in links:
        seen = {link}
        while link in parent_link:
            link = parent_link[link]
            if link in seen:
                return [f"the joints form a cycle through link {link!r}"]
            seen.add(link)
    return []


class _Captured:
    """What was written to file descriptor 2 inside :func:`_captured_stderr` (``text``)."""

    text = ""


@contextmanager
def _captured_stderr() -> Iterator[_Captured]:
    """Redirect the process's stderr (file descriptor 2, where C++ code writes) to a
    temporary file for the block; the text is in the yielded object's ``text`` after it.

    The redirection is process-wide: what another thread writes to stderr during the
    block (a Pinocchio parse: well under a millisecond) is captured too. Without a
    file descriptor 2 (closed), nothing is redirected."""
    import tempfile  # only when a URDF is parsed (import time of pnskit.arm)

    captured = _Captured()
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:
        yield captured
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            captured.text = tmp.read().decode("utf-8", "replace")


def _urdfdom_messages(text: str) -> str:
    """urdfdom's error lines without their C++ source locations, joined by ``; ``."""
    lines = [ln.strip() for ln in text.splitlines()]
    keep = [ln.removeprefix("Error:").strip() for ln in lines if ln and not ln.startswith("at line ")]
    return "; ".join(keep)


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
