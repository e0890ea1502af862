"""Virtual joint limits that keep a singular manifold out of reach (paper, section 4, first option).

"One can set virtual joint limits so that the partition of the configuration
space enclosed is free of singularities. These new limits can be protected by
a safety zone and handled by the application of constraints as described
before" — i.e. by the joint-limit rows of eq. (8) (:class:`pnskit.pns.JointLimits`).

Rule. Every branch of a manifold of the map is a conjunction of conditions
(Table 1), so a box of joint values avoids the manifold as soon as, for one
joint j that is *pinned in every branch* (a single-joint condition
``q_j ≡ v``: SH, UA, EL of L2; SH, EL, WT of A5, …), the interval of q_j
contains none of its singular values modulo 2π. For such a candidate joint,
with q_j strictly between the two consecutive singular values
``v_below < q_j < v_above`` (lifted to the real line), the virtual limits are

    [v_below + margin,  v_above − margin]  ∩  [current lower, current upper],

all other joints keep their limits. Among the candidates the one with the
most room on the tighter side, ``min(q_j − lower_j, upper_j − q_j)`` after
the cut, is chosen (so the start is as deep inside the new box as possible);
``joint=`` overrides the choice. Inside the box the distance (eq. 9) to the
manifold is at least ``margin`` (the residual of the pinned joint alone is).
Example: around SH = UA = 0, EL = 0.5 with the default margin the rule gives
EL ∈ [0.1, 150°] for L2 (EL's singular values are 0 and π).

Relations among joints (UA ± LA of A5/A6) are not boxes; they are never
chosen — A5/A6 are excluded through their pinned joints (SH, EL or WT).

The price (the paper says it): the box removes a large part of the
configuration space, so this suits confined tasks only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..arm import Arm
from ..errors import InputError, UnknownNameError
from ..singularity.manifolds import Manifold
from ..validation import as_configuration

__all__ = ["VirtualLimits", "virtual_joint_limits", "pinned_values"]


def pinned_values(manifold: Manifold) -> dict[str, np.ndarray]:
    """Joints pinned in *every* branch of ``manifold`` → their singular values in [−π, π).

    These are the joints whose range can be cut to exclude the manifold.
    """
    common: dict[str, set] | None = None
    for br in manifold.branches:
        here: dict[str, set] = {}
        for c in br.conditions:
            if len(c.coeffs) == 1:
                j, a = c.coeffs[0]
                v = float(((c.value / a) + math.pi) % (2 * math.pi) - math.pi)
                here.setdefault(j, set()).add(round(v, 12))
        if common is None:
            common = here
        else:
            common = {j: common[j] | here[j] for j in common.keys() & here.keys()}
    return {j: np.array(sorted(v)) for j, v in (common or {}).items()}


@dataclass(frozen=True)
class VirtualLimits:
    """Result of :func:`virtual_joint_limits`.

    Attributes:
        lower, upper: the virtual limits, shape ``(nq,)`` [rad, m for TL].
        cuts: manifold name → (joint name, interval) of the cut applied.
        margin: distance kept from the singular values [rad].
    """

    lower: np.ndarray
    upper: np.ndarray
    cuts: dict[str, tuple[str, tuple[float, float]]] = field(default_factory=dict)
    margin: float = 0.1

    def as_tuple(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)``."""
        return self.lower, self.upper

    def constraint(self, arm: Arm, zone: float | Sequence[float] = 0.1):
        """The joint-limit constraint of eq. (8) on these limits (:class:`pnskit.pns.JointLimits`)."""
        from ..pns.joint_limits import JointLimits

        return JointLimits(arm, zone=zone, lower=self.lower, upper=self.upper)


def _cut(qj: float, values: np.ndarray, margin: float) -> tuple[float, float] | None:
    """Interval between the singular values (mod 2π) that bracket q_j, shrunk by margin."""
    lifted = values[None, :] + 2 * math.pi * np.arange(-3, 4)[:, None]
    lifted = np.sort(lifted.ravel())
    if np.any(np.abs(lifted - qj) <= 1e-12):
        return None  # q_j sits on a singular value: this joint cannot exclude the manifold
    below = lifted[lifted < qj]
    above = lifted[lifted > qj]
    if not below.size or not above.size:
        return None
    lo, hi = below.max() + margin, above.min() - margin
    return (float(lo), float(hi)) if lo < hi else None


def virtual_joint_limits(
    arm: Arm,
    q,
    manifolds: Sequence[str | Manifold] = ("L2",),
    margin: float = 0.1,
    joint: str | None = None,
    lower=None,
    upper=None,
    catalogue: Sequence[Manifold] | None = None,
) -> VirtualLimits:
    """Per-joint virtual limits around ``q`` that exclude the given manifolds (rule in the module doc).

    Args:
        arm: the arm (its limits are the starting box).
        q: the configuration the box must contain, shape ``(nq,)``.
        manifolds: names (looked up in ``catalogue``) or :class:`Manifold` objects.
        margin: distance kept from each excluded singular value [rad] (> 0).
        joint: force the cut onto this joint (must be pinned in every branch).
        lower, upper: starting limits (default ``arm.lower``, ``arm.upper``).
        catalogue: where names are looked up (default :data:`pnskit.singularity.PUBLISHED`).

    Returns:
        :class:`VirtualLimits`; ``.as_tuple()`` gives ``(lower, upper)`` for
        ``JointLimits(arm, lower=..., upper=...)``.

    Raises:
        InputError: bad q/margin, unknown manifold or joint, q on the manifold,
            or no cut keeps q inside the limits with this margin.
    """
    q = as_configuration(q, arm.nq, arm.joint_names)
    if not (isinstance(margin, (int, float)) and math.isfinite(margin) and 0 < margin < math.pi / 2):
        raise InputError(f"margin must be a number in (0, π/2) rad, got {margin!r}")
    lo = np.array(arm.lower if lower is None else lower, dtype=float)
    hi = np.array(arm.upper if upper is None else upper, dtype=float)
    if lo.shape != (arm.nq,) or hi.shape != (arm.nq,) or not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise InputError(f"lower/upper must be finite arrays of shape ({arm.nq},)")
    if catalogue is None:
        from ..singularity import PUBLISHED

        catalogue = PUBLISHED
    by_name = {m.name: m for m in catalogue}
    cuts: dict[str, tuple[str, tuple[float, float]]] = {}
    for item in manifolds:
        if isinstance(item, str):
            if item not in by_name:
                raise UnknownNameError(item, by_name, kind="manifold")
            m = by_name[item]
        else:
            m = item
        pinned = pinned_values(m)
        if joint is not None:
            if joint not in pinned:
                raise InputError(
                    f"joint {joint!r} is not pinned in every branch of {m.name}; candidates: {sorted(pinned)}"
                )
            pinned = {joint: pinned[joint]}
        best: tuple[float, str, float, float] | None = None
        for j, vals in pinned.items():
            i = arm.joint_index(j)
            cut = _cut(float(q[i]), vals, margin)
            if cut is None:
                continue
            a, b = max(cut[0], lo[i]), min(cut[1], hi[i])
            if not a <= q[i] <= b:
                continue
            room = min(q[i] - a, b - q[i])
            if best is None or room > best[0]:
                best = (room, j, a, b)
        if best is None:
            raise InputError(
                f"no single-joint cut excludes {m.name} around q with margin {margin} rad "
                f"(candidates {sorted(pinned)}; q is on or within the margin of their singular values)"
            )
        _, j, a, b = best
        i = arm.joint_index(j)
        lo[i], hi[i] = a, b
        cuts[m.name] = (j, (float(a), float(b)))
    return VirtualLimits(lo, hi, cuts, float(margin))
