"""Diagnostics of URDF files: what is wrong with one, said before any C++ parser sees it (model layer).

:func:`pnskit.load_arm` hands a URDF to Pinocchio's parser (urdfdom). urdfdom rejects most
broken files with a message on the process's stderr, but some broken *trees* crash the
interpreter (a segmentation fault, nothing on stderr): e.g. a link that is the child of two
joints while the others close a cycle through the root. So ``load_arm`` first runs
:func:`check_structure` on the XML (``xml.etree``, a few milliseconds; no yourdfpy), which
refuses, with one :class:`~pnskit.errors.URDFError` naming the file and the links and joints:

* a root that is not a named ``<robot>``, no ``<link>``, unnamed or duplicate link/joint names;
* a joint of a type outside :data:`URDF_JOINT_TYPES`, without a parent or child link, or whose
  parent or child link is not defined; a ``<mimic>`` naming no joint of the file;
* a link that is the child of two joints, more than one root link, a cycle.

:func:`check_urdf` adds what only a full read finds (yourdfpy: numbers that do not parse,
``<limit>`` without ``effort``/``velocity``); ``load_arm`` runs it only when urdfdom fails.
:func:`mimic_joints` and :func:`branch_joints` say which joints a ``<mimic>`` couples and which
lie below the first branching of the tree (a gripper's fingers); :func:`mimics_to_lock` applies
``load_arm``'s mimic rule with them. :func:`captured_stderr` keeps urdfdom's words off the terminal
and returns them; :func:`urdfdom_failure` and :func:`warn_urdfdom_complaints` turn them into the
error of a file urdfdom refused and the warning about one it accepted.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from .errors import ModelError, URDFError, URDFNotFoundError, URDFWarning

__all__ = ["URDF_JOINT_TYPES", "Captured", "Mimic", "check_structure", "check_urdf", "structure_problems",
           "mimic_joints", "branch_joints", "mimics_to_lock", "captured_stderr", "urdfdom_messages", "urdfdom_failure",
           "warn_urdfdom_complaints"]

#: Joint types of the URDF specification (urdfdom rejects any other).
URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


@dataclass(frozen=True)
class Mimic:
    """A ``<mimic>`` joint: ``q[joint] = multiplier · q[leader] + offset`` [rad or m]."""

    joint: str
    leader: str
    multiplier: float = 1.0
    offset: float = 0.0

    def __str__(self) -> str:
        return f"{self.joint} = {self.multiplier:g}·{self.leader} + {self.offset:g}"


# ------------------------------------------------------------------ the XML
def read_xml(path: str | Path) -> ET.Element:
    """The ``<robot>`` element of ``path`` (URDFNotFoundError / URDFError: not well-formed, not a named robot)."""
    path = Path(path)
    if not path.is_file():
        raise URDFNotFoundError(f"URDF file not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise URDFError(f"URDF {path} is not well-formed XML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise URDFError(f"URDF {path} cannot be read: {exc}") from None
    if root.tag != "robot":
        raise URDFError(f"URDF {path}: the root element is <{root.tag}>, not <robot>")
    if not root.get("name"):
        raise URDFError(f"URDF {path}: the <robot> element has no name attribute")
    return root


def check_structure(path: str | Path) -> ET.Element:
    """The parsed ``<robot>`` of ``path`` once its tree is sound (module doc); else one URDFError."""
    root = read_xml(path)
    problems = structure_problems(root)
    if problems:
        raise URDFError(f"URDF {path} is not valid: " + "; ".join(problems))
    return root


def _joints(root: ET.Element) -> list[ET.Element]:
    return root.findall("joint")  # the robot's own: a <transmission>'s <joint> is not one


def _link_of(joint: ET.Element, role: str) -> str | None:
    el = joint.find(role)
    return None if el is None else el.get("link")


def structure_problems(root: ET.Element) -> list[str]:
    """What is wrong with the links and joints of a ``<robot>`` element (module doc), in words."""
    links = [lk.get("name") or "" for lk in root.findall("link")]
    joints = _joints(root)
    names = [j.get("name") or "" for j in joints]
    problems = [] if links else ["no <link>"]
    for kind, found in (("link", links), ("joint", names)):
        if any(not n for n in found):
            problems.append(f"a <{kind}> has no name")
        dup = sorted({n for n in found if n and found.count(n) > 1})
        if dup:
            problems.append(f"{kind} names used more than once: {', '.join(dup)}")
    known = set(links)
    parent_of: dict[str, str] = {}  # link -> the joint whose child it is
    for j, name in zip(joints, names, strict=True):
        jtype = j.get("type")
        if jtype not in URDF_JOINT_TYPES:
            problems.append(f"joint {name!r} has type {jtype!r}, not one of {', '.join(URDF_JOINT_TYPES)}")
        for role in ("parent", "child"):
            link = _link_of(j, role)
            if not link:
                problems.append(f"joint {name!r} has no <{role} link=...>")
            elif link not in known:
                problems.append(f"joint {name!r}: {role} link {link!r} is not defined")
        if jtype in ("revolute", "prismatic"):
            limit = j.find("limit")
            if limit is None:
                problems.append(f"{jtype} joint {name!r} has no <limit>")
            else:
                missing = [a for a in ("effort", "velocity") if limit.get(a) is None]
                if missing:
                    problems.append(f"the <limit> of joint {name!r} lacks {' and '.join(missing)}")
        problems += _axis_problems(j, name, jtype)
        mimic = j.find("mimic")
        if mimic is not None and mimic.get("joint") not in names:
            problems.append(f"joint {name!r} mimics {mimic.get('joint')!r}, which is not a joint of the file")
        child = _link_of(j, "child")
        if child in known:
            if child in parent_of:
                problems.append(f"link {child!r} is the child of two joints ({parent_of[child]!r}, {name!r})")
            else:
                parent_of[child] = name
    return problems or _topology_problems(root, links, parent_of)


def _axis_problems(joint: ET.Element, name: str, jtype: str | None) -> list[str]:
    """A moving joint's ``<axis xyz>``: three finite numbers, not all zero (Pinocchio takes a zero axis: a joint
    that moves nothing, a zero column of J)."""
    axis = joint.find("axis")
    if jtype not in ("revolute", "prismatic", "continuous") or axis is None or axis.get("xyz") is None:
        return []
    text = str(axis.get("xyz"))
    try:
        xyz = [float(x) for x in text.split()]
    except ValueError:
        xyz = []
    if len(xyz) != 3 or not all(math.isfinite(x) for x in xyz):
        return [f"joint {name!r} has <axis xyz={text!r}>, not three finite numbers"]
    return [f"joint {name!r} has a zero axis (<axis xyz={text!r}>)"] if math.hypot(*xyz) == 0.0 else []


def _topology_problems(root: ET.Element, links: list[str], parent_of: dict[str, str]) -> list[str]:
    """One root link, and every link reaches it through its parents (no cycle)."""
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        return [f"{len(roots)} root links ({', '.join(roots)}); a URDF is one tree with one root"
                if roots else "no root link: the joints form a cycle"]
    parent_link = {_link_of(j, "child"): _link_of(j, "parent") for j in _joints(root)}
    for link in links:
        seen = {link}
        while link in parent_link:
            link = parent_link[link]  # type: ignore[assignment]
            if link in seen:
                return [f"the joints form a cycle through link {link!r}"]
            seen.add(link)
    return []


# ----------------------------------------------------------------- mimic joints
def mimic_joints(root: ET.Element, path: str | Path = "") -> tuple[Mimic, ...]:
    """The ``<mimic joint= multiplier= offset=>`` joints of a checked ``<robot>`` (URDF defaults 1 and 0).

    A ``fixed`` joint's ``<mimic>`` is no coupling (nothing moves; Pinocchio drops the joint) and is
    not listed (MotionBenchMaker's spherized Panda has one)."""
    out = []
    for j in _joints(root):
        el = j.find("mimic")
        if el is None or j.get("type") == "fixed":
            continue
        values = []
        for key, default in (("multiplier", 1.0), ("offset", 0.0)):
            text = el.get(key)
            try:
                values.append(default if text is None else float(text))
            except ValueError:
                raise URDFError(f"URDF {path}: <mimic {key}={text!r}> of joint {j.get('name')!r} "
                                "is not a number") from None
        out.append(Mimic(j.get("name") or "", el.get("joint") or "", values[0], values[1]))
    return tuple(out)


def branch_joints(root: ET.Element) -> frozenset[str]:
    """Joints below the first link with two or more child joints that move something (the tree's
    first branching: a hand's fingers, a second arm); the joints above it form the trunk.

    A child joint "moves something" when it, or a joint under it, is not ``fixed``."""
    children: dict[str, list[ET.Element]] = {}
    for j in _joints(root):
        children.setdefault(_link_of(j, "parent") or "", []).append(j)
    moves: dict[str, bool] = {}

    def moving(j: ET.Element) -> bool:  # the tree is checked: no cycle, so this ends
        name = j.get("name") or ""
        if name not in moves:
            below = children.get(_link_of(j, "child") or "", [])
            moves[name] = j.get("type") != "fixed" or any(moving(k) for k in below)
        return moves[name]

    child_links = {_link_of(j, "child") for j in _joints(root)}
    link = next(lk.get("name") for lk in root.findall("link") if lk.get("name") not in child_links)
    trunk: set[str] = set()
    while True:
        below = children.get(link or "", [])
        active = [j for j in below if moving(j)]
        trunk.update(j.get("name") or "" for j in below if not moving(j))
        if len(active) != 1:
            break
        trunk.add(active[0].get("name") or "")
        link = _link_of(active[0], "child")
    return frozenset(j.get("name") or "" for j in _joints(root)) - trunk


def mimics_to_lock(path: str | Path, root: ET.Element, locked: Sequence[str]) -> list[Mimic]:
    """The mimic joints below the tree's first branching that ``locked`` leaves free, for
    :func:`~pnskit.arm.load_arm` to lock (each with a :class:`~pnskit.errors.URDFWarning`).

    Raises:
        ModelError: a free mimic joint on the trunk (above the first branching, where an arm's
            joints are): pnskit does not couple joints; the message names ``locked_joints``.
    """
    mimics = [m for m in mimic_joints(root, path) if m.joint not in locked]
    if not mimics:
        return []
    branch = branch_joints(root)
    for m in mimics:
        if m.joint not in branch:
            raise ModelError(
                f"URDF {path}: joint {m.joint!r} mimics {m.leader!r} ({m}) and is in the arm's chain; "
                "pnskit moves each joint on its own and does not couple them: lock it with "
                f"load_arm(..., locked_joints=[{m.joint!r}]) (held at 0), or remove its <mimic> to move it freely")
    for m in mimics:
        free = "" if m.leader in locked else (f"; its leader {m.leader!r} stays free (add it to locked_joints "
                                              "if it is not one of the arm's joints)")
        warnings.warn(f"URDF {path}: joint {m.joint!r} mimics {m.leader!r} ({m}) below the arm's chain "
                      f"(a gripper's finger): locked at 0, as in locked_joints{free}", URDFWarning, stacklevel=3)
    return mimics


# -------------------------------------------------------------- the full check
def check_urdf(path: str | Path) -> None:
    """Check that ``path`` holds a URDF that Pinocchio's parser (urdfdom) accepts.

    Checks, in order, each failure raising :class:`URDFError` naming the file and the
    problem: the file exists (:class:`URDFNotFoundError`); it is well-formed XML (with
    the line and column of the first error); its root is a named ``<robot>``; the structure
    of :func:`check_structure` (names, joint types, links, limits, one tree); every number
    parses (yourdfpy reads the file). Meshes are neither resolved nor loaded.

    A valid URDF need not be a serial chain; that is :class:`~pnskit.arm.Arm`'s check
    (:class:`~pnskit.errors.ModelError`), since ``load_arm(..., locked_joints=...)`` can make it one.
    """
    path = Path(path)
    root = check_structure(path)
    _parse_with_yourdfpy(path, root)


def _parse_with_yourdfpy(path: Path, root: ET.Element) -> object:
    """yourdfpy's model of the already parsed XML (no scene graph, no meshes)."""
    import io

    import yourdfpy  # 0.6 s to import: only when a file failed or check_urdf is called

    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(ET.tostring(root)),
            build_scene_graph=False, load_meshes=False,
            build_collision_scene_graph=False, load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy reads untrusted text: any error is the file's
        # yourdfpy converts every number as it reads: locate the element it stopped at.
        where = _first_bad_number(root) or "yourdfpy cannot read it"
        raise URDFError(f"URDF {path}: {where}: {type(exc).__name__}: {exc}") from None
    return urdf.robot


def _first_bad_number(root: ET.Element) -> str:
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


# ------------------------------------------------------------ urdfdom's words
class Captured:
    """What was written to file descriptor 2 inside :func:`captured_stderr` (``text``)."""

    text = ""


@contextmanager
def captured_stderr() -> Iterator[Captured]:
    """Redirect the process's stderr (file descriptor 2, where C++ code writes) to a
    temporary file for the block; the text is in the yielded object's ``text`` after it.

    The redirection is process-wide: what another thread writes to stderr during the
    block (a Pinocchio parse: well under a millisecond) is captured too. Without a
    file descriptor 2 (closed), nothing is redirected."""
    import tempfile  # only when a URDF is parsed

    captured = Captured()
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


def urdfdom_messages(text: str) -> str:
    """urdfdom's error lines without their C++ source locations, joined by a semicolon."""
    lines = [ln.strip() for ln in text.splitlines()]
    keep = [ln.removeprefix("Error:").strip() for ln in lines if ln and not ln.startswith("at line ")]
    return "; ".join(keep)


def urdfdom_failure(path: str | Path, text: str, failure: Exception) -> URDFError:
    """The error of a file urdfdom refused (``text``: what it wrote to stderr, ``failure``: what
    Pinocchio raised): :func:`check_urdf` raises its own :class:`URDFError` where yourdfpy sees the
    problem; else the one returned quotes urdfdom's words (or the exception's, when it wrote none)."""
    check_urdf(path)
    detail = urdfdom_messages(text) or str(failure)
    return URDFError(f"could not parse URDF {path}: {detail}")


def warn_urdfdom_complaints(path: str | Path, text: str) -> None:
    """A :class:`~pnskit.errors.URDFWarning` (at the caller of :func:`~pnskit.arm.load_arm`) quoting
    what urdfdom wrote about a file it still accepted (e.g. an ``<inertial>`` without mass); none
    when it wrote nothing."""
    if text.strip():
        warnings.warn(f"URDF {path}: urdfdom reported (the model was built regardless): "
                      f"{urdfdom_messages(text)}", URDFWarning, stacklevel=3)
