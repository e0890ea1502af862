"""Table 1 of the paper: the ten published singular manifolds L1–L4, A1–A6.

L1–L4 (Case 1, section 3): the positioning block ``[d_0 … d_4]`` at the wrist
centre C loses rank — C has no radial motion reserve. A1–A6 (Case 2): the
wrist is singular (WT ∈ {0, ±π}, LA ∥ WP) and no replacement joint exists
(eq. 4).

L4's elbow angle is computed from the model's lengths d3 = |OA| and d4 = |AB|
(Fig. 9: O, B and C collinear), never typed in.
"""

from __future__ import annotations

import math

import numpy as np

from ..arm import Arm
from ..errors import ModelError
from .manifolds import PLUS_MINUS_HALF_PI, ZERO_OR_PI, Condition, Manifold

__all__ = ["published_manifolds", "arm_lengths"]


def arm_lengths(arm: Arm) -> dict[str, float]:
    """The lengths d3 = |OA|, d4 = |AB|, d5 = |BC|, d8 = |CE| [m], read off the model at q = 0."""
    q0 = np.zeros(arm.nq)
    p = {f: arm.position(q0, f) for f in "OABCE"}
    return {
        "d3": float(np.linalg.norm(p["A"] - p["O"])),
        "d4": float(np.linalg.norm(p["B"] - p["A"])),
        "d5": float(np.linalg.norm(p["C"] - p["B"])),
        "d8": float(np.linalg.norm(p["E"] - p["C"])),
    }


def _pin(joint: str, values) -> tuple[tuple[Condition, ...], ...]:
    """A factor: ``joint`` takes one of ``values``."""
    return tuple((Condition(((joint, 1.0),), float(v)),) for v in values)


def _free_range(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """Revolute joints over the whole circle (Table 1 ignores joint limits), prismatic within limits."""
    lo = np.where(np.array(arm.joint_types) == "prismatic", arm.lower, -math.pi)
    hi = np.where(np.array(arm.joint_types) == "prismatic", arm.upper, math.pi)
    return lo, hi


def published_manifolds(arm: Arm) -> tuple[Manifold, ...]:
    """Build L1–L4, A1–A6 of Table 1 for an arm with the RTR⁶ joint names."""
    missing = {"SH", "UA", "EL", "LA", "WT"} - set(arm.joint_names)
    if missing:
        raise ModelError(f"Table 1 needs the RTR6 joints; this arm lacks {sorted(missing)}")
    d = arm_lengths(arm)
    alpha = math.atan(abs(d["d3"] / d["d4"]))  # Fig. 9: EL = ∓atan|d3/d4| for UA = ±π/2
    names, rng = arm.joint_names, _free_range(arm)
    pi = math.pi

    def el_ua_pairs(*pairs):
        return tuple(
            (Condition((("UA", 1.0),), ua), Condition((("EL", 1.0),), el)) for ua, el in pairs
        )

    def roll_relation():
        # EL = 0: UA and LA are coaxial and add; EL = π: antiparallel and subtract.
        return tuple(
            (Condition((("EL", 1.0),), el), Condition((("UA", 1.0), ("LA", s)), v))
            for el, s in ((0.0, 1.0), (pi, -1.0))
            for v in ZERO_OR_PI
        )

    rows = [
        ("L1", "positioning", [_pin("SH", ZERO_OR_PI), _pin("UA", PLUS_MINUS_HALF_PI), _pin("EL", PLUS_MINUS_HALF_PI)],
         "SH∈{0,±π}, UA=±π/2, EL=±π/2", "Fig. 6"),
        ("L2", "positioning", [_pin("SH", ZERO_OR_PI), _pin("UA", ZERO_OR_PI), _pin("EL", ZERO_OR_PI)],
         "SH∈{0,±π}, UA∈{0,±π}, EL∈{0,±π}", "Fig. 7"),
        ("L3", "positioning", [_pin("SH", PLUS_MINUS_HALF_PI), _pin("UA", ZERO_OR_PI), _pin("EL", ZERO_OR_PI)],
         "SH=±π/2, UA∈{0,±π}, EL∈{0,±π}", "Fig. 8"),
        ("L4", "positioning",
         [_pin("SH", PLUS_MINUS_HALF_PI),
          el_ua_pairs((pi / 2, -alpha), (pi / 2, -alpha + pi), (-pi / 2, alpha), (-pi / 2, alpha + pi))],
         f"SH=±π/2, UA=+π/2 & EL=-atan|d3/d4|+{{0,π}} or UA=-π/2 & EL=+atan|d3/d4|+{{0,π}} "
         f"(atan|d3/d4| = {math.degrees(alpha):.4f}°)", "Fig. 9"),
        ("A1", "wrist",
         [_pin("UA", ZERO_OR_PI), _pin("EL", ZERO_OR_PI), _pin("LA", ZERO_OR_PI), _pin("WT", ZERO_OR_PI)],
         "UA∈{0,±π}, EL∈{0,±π}, LA∈{0,±π}, WT∈{0,±π}", ""),
        ("A2", "wrist",
         [_pin("SH", ZERO_OR_PI), _pin("EL", PLUS_MINUS_HALF_PI), _pin("LA", ZERO_OR_PI), _pin("WT", ZERO_OR_PI)],
         "SH∈{0,±π}, EL=±π/2, LA∈{0,±π}, WT∈{0,±π}", ""),
        ("A3", "wrist",
         [_pin("SH", ZERO_OR_PI), _pin("UA", PLUS_MINUS_HALF_PI), _pin("LA", PLUS_MINUS_HALF_PI),
          _pin("WT", ZERO_OR_PI)],
         "SH∈{0,±π}, UA=±π/2, LA=±π/2, WT∈{0,±π}", ""),
        ("A4", "wrist",
         [_pin("SH", PLUS_MINUS_HALF_PI), _pin("UA", PLUS_MINUS_HALF_PI), _pin("LA", PLUS_MINUS_HALF_PI),
          _pin("WT", ZERO_OR_PI)],
         "SH=±π/2, UA=±π/2, LA=±π/2, WT∈{0,±π}", ""),
        ("A5", "wrist", [_pin("SH", ZERO_OR_PI), roll_relation(), _pin("WT", ZERO_OR_PI)],
         "SH∈{0,±π}, EL=0 & UA+LA∈{0,±π} or EL=±π & UA-LA∈{0,±π}, WT∈{0,±π}", ""),
        ("A6", "wrist", [_pin("SH", PLUS_MINUS_HALF_PI), roll_relation(), _pin("WT", ZERO_OR_PI)],
         "SH=±π/2, EL=0 & UA+LA∈{0,±π} or EL=±π & UA-LA∈{0,±π}, WT∈{0,±π}", ""),
    ]
    return tuple(
        Manifold(name, kind, factors, names, rng, rule=rule, source="Table 1" + (f", {fig}" if fig else ""))
        for name, kind, factors, rule, fig in rows
    )
