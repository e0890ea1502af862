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

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pinocchio as pin

from ._lazy import LazyModule
from .errors import ModelError, UnknownFrameError, URDFError
from .validation import as_configuration, as_vector

lapack = LazyModule("scipy.linalg.lapack")  # scipy costs ~0.3 s to import: on first use only
resources = LazyModule("importlib.resources")  # only default_urdf_path needs it

__all__ = ["Arm", "Decomposition", "load_arm", "default_urdf_path"]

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
                raise ValueError(f"acceleration_limit must be positive; not for {bad}")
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

    # ------------------------------------------------------------------ build
    @classmethod
    def from_model(cls, model: pin.Model, **kwargs) -> "Arm":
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

    def check_q(self, q) -> np.ndarray:
        """Validate a configuration: shape ``(nq,)``, finite; returns a float array."""
        return as_configuration(q, self.nq, self.joint_names)

    def neutral(self) -> np.ndarray:
        """The zero pose (all joints at 0; TL at its lower limit clipped into range)."""
        return np.clip(np.zeros(self.nq), self.lower, self.upper)

    def random_configuration(self, rng: np.random.Generator | int | None = None, n: int | None = None) -> np.ndarray:
        """Uniform random configuration(s) within the joint limits."""
        rng = np.random.default_rng(rng)
        shape = (self.nq,) if n is None else (n, self.nq)
        return rng.uniform(self.lower, self.upper, size=shape)

    def joint_index(self, name: str) -> int:
        """Index of a joint in ``q`` by name."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise ValueError(f"unknown joint {name!r}; valid joints: {', '.join(self.joint_names)}") from None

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

    def _jacobian_unchecked(self, q: np.ndarray, fid: int) -> np.ndarray:
        """Hot-path Jacobian: ``q`` must already be validated, ``fid`` a frame index."""
        return pin.computeFrameJacobian(self.model, self.data, q, fid, self._ref)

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


def load_arm(
    urdf_path: str | Path | None = None,
    *,
    locked_joints: Sequence[str] = (),
    wrist_centre: str | None = None,
    end_frame: str | None = None,
    acceleration_limit: Sequence[float] | None = None,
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

    Raises:
        FileNotFoundError: the file does not exist (the message names it).
        URDFError: the file is not a valid URDF (the message names it).
        ModelError: the model is not a serial chain of 1-DOF joints.
    """
    path = default_urdf_path() if urdf_path is None else Path(urdf_path)
    if not path.is_file():
        raise FileNotFoundError(f"URDF file not found: {path}")
    try:
        model = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError from C++
        raise URDFError(f"could not parse URDF {path}: {exc}") from exc
    if model.njoints <= 1:
        raise URDFError(f"URDF {path} defines no movable joint")
    if locked_joints:
        ids = []
        for name in locked_joints:
            if not model.existJointName(name):
                raise ValueError(f"unknown joint {name!r} in locked_joints; valid: {', '.join(model.names[1:])}")
            ids.append(model.getJointId(name))
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    if acceleration_limit is None and not locked_joints and _is_bundled(path):
        acceleration_limit = RTR6_ACCELERATION_LIMIT
    return Arm(model, source=str(path), wrist_centre=wrist_centre, end_frame=end_frame,
               acceleration_limit=acceleration_limit)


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
            )
        if model.parents[i] != i - 1:
            children = [model.names[j] for j in range(1, model.njoints) if model.parents[j] == model.parents[i]]
            raise ModelError(
                f"model{where} is not a serial chain: joint {model.names[model.parents[i]]!r} "
                f"has several child joints ({', '.join(children)}); lock the extra joints with "
                "load_arm(..., locked_joints=[...])"
            )
