"""Checks of option values shared by the sub-commands: each refuses a bad value with one line
naming what is wrong and what is valid (exit code 2, ``pnskit.cli.app.fail``)."""

from __future__ import annotations

import math
from collections.abc import Iterable

from .app import fail

__all__ = ["check_choice", "check_rate", "load_robot_option", "check_frame"]


def check_choice(value: str, valid: Iterable[str], kind: str) -> str:
    """``value`` if it is one of ``valid``; else refused with the valid ones listed."""
    valid = tuple(valid)
    if value not in valid:
        fail(f"unknown {kind} {value!r}; valid {kind}s: {', '.join(valid)}")
    return value


def check_rate(rate: float) -> float:
    """The control rate [Hz], refused unless positive and finite."""
    if not (math.isfinite(rate) and rate > 0):
        fail(f"--rate must be a positive control rate in Hz, got {rate:g}")
    return rate


def load_robot_option(robot: str):
    """The arm named by ``--robot``: a known name or the path of a URDF file.

    Refused (exit 2): an unknown name (the known ones are listed), a missing file, a
    file that is not a usable URDF (the file and urdfdom's complaint are named).
    """
    from ..errors import URDFError, URDFNotFoundError
    from ..robots import ROBOTS, load_robot

    try:
        return load_robot(robot)
    except URDFNotFoundError as exc:
        fail(f"{exc}; --robot takes a robot name ({', '.join(ROBOTS)}) or the path of an existing .urdf file")
    except URDFError as exc:  # names the file and the problem (not well-formed XML, no movable joint, ...)
        fail(str(exc))


def check_frame(arm, frame: str) -> str:
    """``frame`` if the arm has it; else refused with the arm's frames listed."""
    arm.frame_id(frame)  # UnknownFrameError (an InputError) lists the valid frames: one line, exit 2
    return frame
