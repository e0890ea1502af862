"""Arms to map: the bundled RTR⁶ arm, and UR5 / UR10 / Panda / xArm7 / Z1 from example-robot-data.

``load_robot("rtr6" | "ur5" | "ur10" | "panda" | "xarm7" | "z1" | path/to/arm.urdf)`` returns an
:class:`~pnskit.arm.Arm`. UR5 and Panda come from the ``example_robot_data``
module, which example-robot-data ≥ 5 ships in the separate
``example-robot-data-loaders`` package. The Panda's two finger joints make
the model a tree (both hang off the hand); they are locked at their neutral
value with :func:`pinocchio.buildReducedModel`, leaving the 7-joint arm; the
Z1's gripper joint (``jointGripper``, it moves only the gripper jaw) is locked
the same way, leaving its 6-joint arm with the task frame ``gripperStator``.
"""

from __future__ import annotations

from pathlib import Path

import pinocchio as pin

from .arm import Arm, load_arm
from .errors import InputError

__all__ = ["ROBOTS", "load_robot", "robot_end_frame"]

#: Robot name → (example-robot-data name, end frame, joints to lock).
ROBOTS: dict[str, tuple[str | None, str, tuple[str, ...]]] = {
    "rtr6": (None, "E", ()),
    "ur5": ("ur5", "tool0", ()),
    "panda": ("panda", "panda_hand_tcp", ("panda_finger_joint1", "panda_finger_joint2")),
    "ur10": ("ur10", "tool0", ()),
    "xarm7": ("xarm7", "link_eef", ()),
    "z1": ("z1", "gripperStator", ("jointGripper",)),
}


#: The source of an arm loaded from example-robot-data: this prefix and the robot's name there.
_ERD_SOURCE = "example-robot-data:"


def _example_robot_data():
    try:
        import example_robot_data
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "UR5 and Panda need the example_robot_data loader module; with example-robot-data ≥ 5 "
            "it is a separate package: pip install example-robot-data-loaders"
        ) from exc
    return example_robot_data


def load_robot(name: str, acceleration_limit=None) -> Arm:
    """Load ``"rtr6"`` (bundled), a name of :data:`ROBOTS` (example-robot-data) or a URDF path.

    ``acceleration_limit`` (nq,) [rad/s², m/s²] overrides the default
    (:attr:`Arm.acceleration_limit`: the spec's for the bundled arm, else 2 /s × speed limit).

    Raises:
        InputError: unknown name (the message lists the known ones).
        ImportError: example-robot-data's loader package is not installed.
    """
    key = str(name).lower()
    if key not in ROBOTS:
        path = Path(name)
        if path.suffix.lower() == ".urdf":
            return load_arm(path, acceleration_limit=acceleration_limit)
        raise InputError(f"unknown robot {name!r}; known: {', '.join(ROBOTS)} (or a path to a .urdf file)")
    erd_name, end, locked = ROBOTS[key]
    if erd_name is None:
        return load_arm(acceleration_limit=acceleration_limit)
    erd = _example_robot_data()
    model = erd.load(erd_name).model
    if locked:
        ids = [model.getJointId(j) for j in locked]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    return Arm.from_model(model, source=f"{_ERD_SOURCE}{erd_name}", end_frame=end,
                          acceleration_limit=acceleration_limit)


def visual_model(arm: Arm):
    """The visual :class:`pinocchio.GeometryModel` of an arm :func:`load_robot` built from example-robot-data
    (its source ``"example-robot-data:<name>"`` is no file a URDF parser can read), reduced as its model was;
    ``None`` for another arm."""
    source = str(arm.source or "")
    if not source.startswith(_ERD_SOURCE):
        return None
    erd_name = source[len(_ERD_SOURCE):]
    locked = next((lk for erd, _, lk in ROBOTS.values() if erd == erd_name), ())
    robot = _example_robot_data().load(erd_name)
    geometry = robot.visual_model
    if locked:
        ids = [robot.model.getJointId(j) for j in locked]
        _, geometry = pin.buildReducedModel(robot.model, robot.visual_model, ids, pin.neutral(robot.model))
    return geometry


def robot_end_frame(name: str) -> str:
    """Default end frame of a named robot (``E`` for RTR⁶, ``tool0`` UR5/UR10, ``panda_hand_tcp`` Panda,
    ``link_eef`` xArm7, ``gripperStator`` Z1); for a URDF path the arm's own end frame (the last frame
    on its last joint)."""
    key = str(name).lower()
    if key in ROBOTS:
        return ROBOTS[key][1]
    if Path(name).suffix.lower() == ".urdf":
        return load_arm(Path(name)).end_frame
    return "E"
