"""Generate robot/rtr6.urdf (and robot/rtr6.srdf) from ../shared/robot-spec.md's numbers.

The URDF in robot/ is the source of truth that ships; this script documents how
it was written and regenerates it byte-for-byte (a test checks that).

Collision geometry: every body's ``<collision>`` is its visual primitive grown by
:data:`COLLISION_MARGIN` (the cylinder's radius by the margin, its length by the margin
at each end; the tool box by the margin on every side), so a collision-free
configuration keeps the visual bodies at least 2 × 1 cm apart.

The SRDF lists the link pairs whose collision bodies are never checked
(``<disable_collisions>``, the format MoveIt and Pinocchio's ``removeCollisionPairs`` read):
bodies on adjacent joints (a joint's parent and child links, and links fixed to them),
which touch by construction at the joint, and the pairs listed in :data:`STRUCTURAL`,
which overlap by design through a zero-length link.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

H0, D3, D4, D5, D8 = 0.80, 0.30, 0.40, 0.25, 0.12
DEG = math.pi / 180.0

# name, type, parent link, child link, origin xyz (in parent), axis, lower, upper, vmax, effort
JOINTS = [
    ("TR", "revolute", "base_link", "tower_base", (0, 0, 0), (0, 0, 1), -170 * DEG, 170 * DEG, 1.0, 150.0),
    ("TL", "prismatic", "tower_base", "tower", (0, 0, 0), (0, 0, 1), 0.0, 0.60, 0.25, 800.0),
    ("SH", "revolute", "tower", "shoulder", (0, 0, H0), (1, 0, 0), -170 * DEG, 170 * DEG, 1.5, 150.0),
    ("UA", "revolute", "shoulder", "upper_arm", (D3, 0, 0), (0, 0, 1), -170 * DEG, 170 * DEG, 1.5, 100.0),
    ("EL", "revolute", "upper_arm", "elbow", (0, 0, D4), (-1, 0, 0), -150 * DEG, 150 * DEG, 1.5, 100.0),
    ("LA", "revolute", "elbow", "lower_arm", (0, 0, 0), (0, 0, 1), -170 * DEG, 170 * DEG, 1.5, 50.0),
    ("WT", "revolute", "lower_arm", "wrist", (0, 0, D5), (1, 0, 0), -120 * DEG, 120 * DEG, 2.0, 30.0),
    ("WP", "revolute", "wrist", "flange", (0, 0, 0), (0, 0, 1), -170 * DEG, 170 * DEG, 2.0, 30.0),
]

# Fixed frames of the paper's Fig. 2: name, parent link, offset in parent.
POINTS = [
    ("O", "tower", (0, 0, H0)),
    ("A", "shoulder", (D3, 0, 0)),
    ("B", "upper_arm", (0, 0, D4)),
    ("C", "flange", (0, 0, 0)),  # on the last link, so J_C and J_E share the rank (spherical wrist)
    ("E", "flange", (0, 0, D8)),
]

# Link bodies: name, mass [kg], cylinder (radius, length, axis 'x'|'z', start offset), colour.
BODIES = {
    "base_link": (20.0, (0.12, 0.05, "z", (0, 0, 0.0)), "grey"),
    "tower_base": (8.0, (0.06, H0, "z", (0, 0, 0.0)), "grey"),
    "tower": (4.0, (0.05, 0.62, "z", (0, 0, H0 - 0.60)), "blue"),
    "shoulder": (3.0, (0.045, D3, "x", (0, 0, 0)), "blue"),
    "upper_arm": (2.5, (0.04, D4, "z", (0, 0, 0)), "orange"),
    "elbow": (0.8, (0.05, 0.10, "x", (-0.05, 0, 0)), "blue"),
    "lower_arm": (1.5, (0.035, D5, "z", (0, 0, 0)), "orange"),
    "wrist": (0.5, (0.04, 0.08, "x", (-0.04, 0, 0)), "blue"),
    "flange": (0.3, (0.025, D8, "z", (0, 0, 0)), "grey"),
}
#: [m] Growth of the collision primitives over the visual ones (module doc).
COLLISION_MARGIN = 0.01

#: [m] The tool box at E (0.05 × 0.05 × 0.03 visual) grown by the margin on every side.
TOOL_BOX_COLLISION = (0.05 + 2 * COLLISION_MARGIN, 0.05 + 2 * COLLISION_MARGIN, 0.03 + 2 * COLLISION_MARGIN)

#: Pairs of links that are not adjacent but whose bodies overlap by design (never checked).
STRUCTURAL = [
    ("upper_arm", "lower_arm", "both end at the elbow point B (the elbow link between them has no length)"),
    ("lower_arm", "flange", "both end at the wrist centre C (the wrist link between them has no length)"),
    ("tower_base", "shoulder", "the shoulder housing sits on the top of the telescoping tower at low TL"),
]

COLOURS = {"grey": "0.6 0.6 0.62 1", "blue": "0.20 0.35 0.75 1", "orange": "0.95 0.55 0.15 1"}


def fmt(v) -> str:
    return " ".join(f"{x:.10g}" for x in v)


def cylinder_inertia(m: float, r: float, length: float, axis: str):
    ia = 0.5 * m * r * r
    it = m * (3 * r * r + length * length) / 12.0
    return (ia, it, it) if axis == "x" else (it, it, ia)


def link_xml(name: str) -> str:
    if name not in BODIES:
        return f'  <link name="{name}"/>\n'
    mass, (radius, length, axis, start), colour = BODIES[name]
    rpy = (0, math.pi / 2, 0) if axis == "x" else (0, 0, 0)
    centre = list(start)
    centre[0 if axis == "x" else 2] += length / 2
    ixx, iyy, izz = cylinder_inertia(mass, radius, length, axis)
    return (
        f'  <link name="{name}">\n'
        f"    <inertial>\n"
        f'      <origin xyz="{fmt(centre)}" rpy="0 0 0"/>\n'
        f'      <mass value="{mass:.10g}"/>\n'
        f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>\n'
        f"    </inertial>\n"
        f"    <visual>\n"
        f'      <origin xyz="{fmt(centre)}" rpy="{fmt(rpy)}"/>\n'
        f'      <geometry><cylinder radius="{radius:.10g}" length="{length:.10g}"/></geometry>\n'
        f'      <material name="{colour}"/>\n'
        f"    </visual>\n"
        f"    <collision>\n"
        f'      <origin xyz="{fmt(centre)}" rpy="{fmt(rpy)}"/>\n'
        f'      <geometry><cylinder radius="{radius + COLLISION_MARGIN:.10g}" '
        f'length="{length + 2 * COLLISION_MARGIN:.10g}"/></geometry>\n'
        f"    </collision>\n"
        f"  </link>\n"
    )


def urdf() -> str:
    out = ['<?xml version="1.0"?>\n',
           "<!-- pnskit: the 8-DOF RTR6 arm of the paper, geometry of shared/robot-spec.md.\n",
           "     Generated by tools/make_urdf.py; lengths in metres, angles in radians. -->\n",
           '<robot name="rtr6">\n']
    for colour, rgba in COLOURS.items():
        out.append(f'  <material name="{colour}"><color rgba="{rgba}"/></material>\n')
    out.append(link_xml("base_link"))
    for name, jtype, parent, child, xyz, axis, lo, hi, vmax, effort in JOINTS:
        out.append(link_xml(child))
        out.append(
            f'  <joint name="{name}" type="{jtype}">\n'
            f'    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n'
            f'    <origin xyz="{fmt(xyz)}" rpy="0 0 0"/>\n'
            f'    <axis xyz="{fmt(axis)}"/>\n'
            f'    <limit lower="{lo:.12g}" upper="{hi:.12g}" velocity="{vmax:.10g}" effort="{effort:.10g}"/>\n'
            f"  </joint>\n"
        )
    for name, parent, xyz in POINTS:
        extra = ""
        if name == "E":  # a small cone-like tool tip marker
            extra = (
                "    <visual>\n"
                '      <origin xyz="0 0 -0.015" rpy="0 0 0"/>\n'
                '      <geometry><box size="0.05 0.05 0.03"/></geometry>\n'
                '      <material name="orange"/>\n'
                "    </visual>\n"
                "    <collision>\n"
                '      <origin xyz="0 0 -0.015" rpy="0 0 0"/>\n'
                f'      <geometry><box size="{fmt(TOOL_BOX_COLLISION)}"/></geometry>\n'
                "    </collision>\n"
            )
        out.append(f'  <link name="{name}">\n{extra}  </link>\n' if extra else f'  <link name="{name}"/>\n')
        out.append(
            f'  <joint name="{name}_fixed" type="fixed">\n'
            f'    <parent link="{parent}"/>\n'
            f'    <child link="{name}"/>\n'
            f'    <origin xyz="{fmt(xyz)}" rpy="0 0 0"/>\n'
            f"  </joint>\n"
        )
    out.append("</robot>\n")
    return "".join(out)


def adjacent_pairs() -> list[tuple[str, str]]:
    """Link pairs on the same or on adjacent joints (the links with collision bodies only).

    A link's *joint* is the movable joint that carries it (fixed joints pass their
    parent's on); two links are adjacent when their joints are equal or one is the
    other's parent joint."""
    joint_of = {"base_link": "universe"}
    parent_joint = {}
    for name, _, parent, child, *_ in JOINTS:
        joint_of[child] = name
        parent_joint[name] = joint_of[parent]
    for name, parent, _ in POINTS:
        joint_of[name] = joint_of[parent]
    bodies = [link for link in joint_of if link in BODIES or link == "E"]
    pairs = []
    for i, a in enumerate(bodies):
        for b in bodies[i + 1:]:
            ja, jb = joint_of[a], joint_of[b]
            if ja == jb or parent_joint.get(ja) == jb or parent_joint.get(jb) == ja:
                pairs.append((a, b))
    return pairs


def srdf() -> str:
    """The ``<disable_collisions>`` list (module doc) as an SRDF document."""
    out = ['<?xml version="1.0"?>\n',
           "<!-- pnskit: collision pairs of the RTR6 arm that are never checked.\n",
           "     Generated by tools/make_urdf.py. -->\n",
           '<robot name="rtr6">\n']
    for a, b in adjacent_pairs():
        out.append(f'  <disable_collisions link1="{a}" link2="{b}" reason="Adjacent"/>\n')
    for a, b, why in STRUCTURAL:
        out.append(f'  <disable_collisions link1="{a}" link2="{b}" reason="Structural"/>  <!-- {why} -->\n')
    out.append("</robot>\n")
    return "".join(out)


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "robot" / "rtr6.urdf"
    target.write_text(urdf())
    target.with_suffix(".srdf").write_text(srdf())
    print(f"wrote {target} and {target.with_suffix('.srdf')}")
