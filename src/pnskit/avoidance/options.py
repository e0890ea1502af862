"""The options of the singularity-distance layer, typed: :class:`AvoidanceOptions`.

One frozen record holds what :func:`~pnskit.avoidance.defaults.terms` needs to build the layer's
preferences and rows (paper, section 4: the repulsive force of eq. 10, the safety-sphere rows of
eq. 11, and pnskit's conditioning guard), validated when it is made, so a wrong value is refused
where it is written, not deep inside a step. ``PNS(arm, avoid_singularities=True,
avoidance_options=AvoidanceOptions(d_safe=0.25))`` uses it; a plain dict of the same keys is
read through :meth:`AvoidanceOptions.from_mapping` (unknown keys are named, with the valid ones).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

from ..errors import InputError
from .guard import DEFAULT_RATIO_MIN
from .profiles import check_radii

__all__ = ["AvoidanceOptions", "MODES", "DEFAULT_D_SAFE", "DEFAULT_D_CIRC", "DEFAULT_GAIN", "DEFAULT_BRAKING"]

#: [rad] Zone radius where the force and the sphere act (module doc of :mod:`.defaults`).
DEFAULT_D_SAFE = 0.3
#: [rad] Circumvention distance the sphere rows keep.
DEFAULT_D_CIRC = 0.1
#: [rad/s] f(0) of the repulsion (eq. 10).
DEFAULT_GAIN = 0.5
#: κ of the braking-aware sphere and of the conditioning guard's braking bound (every arm).
DEFAULT_BRAKING = 0.5
#: What the layer adds: the repulsive preference, the radial sphere rows, or both.
MODES = ("force", "sphere", "both")


@dataclass(frozen=True)
class AvoidanceOptions:
    """How the singularity-distance layer is built (paper, eqs. 9–11, and the conditioning guard).

    Attributes:
        mode: ``"force"`` (repulsive preference, eq. 10), ``"sphere"`` (radial safety-sphere rows,
            eq. 11) or ``"both"``.
        d_safe, d_circ: zone radius and circumvention distance [rad], 0 < d_circ < d_safe.
        gain: f(0) of the repulsion [rad/s].
        manifolds: the map (default: the arm's own, :func:`~.defaults.map_for_arm`).
        k_out: outward rate inside d_circ [1/s] (:class:`~.sphere.SafetySphere`).
        smooth_speed: ε of the sphere's C¹ switch-off blend [rad/s] (0: the literal row).
        urgency_offset: the sphere rows' urgency offset (−1: joint limits first).
        sigma_safe: activation threshold of the manipulability fallback (units of J).
        frame: task frame of the fallback and the guard (default the arm's end frame).
        ratio_min: bound on σ_min/σ_max kept by the :class:`~.guard.ConditioningGuard` (on every
            arm, with or without a map); ``None`` leaves the guard out.
        braking: κ ∈ (0, 1] of the braking-aware sphere and guard (the share of the joint
            acceleration limits granted to the radial stop); ``None`` for the paper's row (eq. 11)
            and the guard's first-order barrier.
        speed_cap: with ``braking``, the sphere's speed cap (the invariant d ≥ floor·d_circ).
        floor: the fraction of d_circ the speed cap keeps, in (0, 1).

    The control period is not an option: it reaches every term through the step (``state.dt``).
    """

    mode: str = "both"
    d_safe: float = DEFAULT_D_SAFE
    d_circ: float = DEFAULT_D_CIRC
    gain: float = DEFAULT_GAIN
    manifolds: Sequence | None = None
    k_out: float = 5.0
    smooth_speed: float = 0.05
    urgency_offset: float = -1.0
    sigma_safe: float = 0.05
    frame: str | None = None
    ratio_min: float | None = DEFAULT_RATIO_MIN
    braking: float | None = DEFAULT_BRAKING
    speed_cap: bool = True
    floor: float = 0.9

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InputError(f"mode must be 'force', 'sphere' or 'both', got {self.mode!r}")
        check_radii(self.d_safe, self.d_circ)
        if not (_is_number(self.gain) and self.gain > 0):
            raise InputError(f"gain must be a positive finite speed [rad/s], got {self.gain!r}")
        if self.braking is not None and not (_is_number(self.braking) and 0.0 < float(self.braking) <= 1.0):
            raise InputError(f"braking must be a fraction in (0, 1] or None, got {self.braking!r}")
        if self.ratio_min is not None and not (_is_number(self.ratio_min) and 0.0 < self.ratio_min < 1.0):
            raise InputError(f"ratio_min must be in (0, 1) or None, got {self.ratio_min!r}")
        if not (_is_number(self.k_out) and self.k_out >= 0):
            raise InputError(f"k_out must be a finite rate ≥ 0 [1/s], got {self.k_out!r}")
        if not (_is_number(self.sigma_safe) and self.sigma_safe > 0):
            raise InputError(f"sigma_safe must be positive, got {self.sigma_safe!r}")
        if not (_is_number(self.smooth_speed) and self.smooth_speed >= 0):
            raise InputError(f"smooth_speed must be a finite speed ≥ 0 [rad/s], got {self.smooth_speed!r}")
        if not (_is_number(self.floor) and 0.0 < self.floor < 1.0):
            raise InputError(f"floor must be a fraction of d_circ in (0, 1), got {self.floor!r}")

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The option names, in declaration order (the valid keys of a dict of options)."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, options: Mapping[str, Any] | AvoidanceOptions | None) -> AvoidanceOptions:
        """``options`` as a record: a record as it is, ``None`` as the defaults, a dict by its keys.

        Raises:
            InputError: not a mapping, or a key that is not an option (named, with the valid ones).
        """
        if options is None:
            return cls()
        if isinstance(options, AvoidanceOptions):
            return options
        if not isinstance(options, Mapping):
            raise InputError(f"avoidance_options must be an AvoidanceOptions or a dict of options, got "
                             f"{type(options).__name__}; valid keys: {', '.join(cls.names())}")
        valid = cls.names()
        unknown = [str(k) for k in options if k not in valid]
        if unknown:
            raise InputError(f"unknown avoidance option{'s' if len(unknown) > 1 else ''} "
                             f"{', '.join(repr(k) for k in unknown)}; valid keys: {', '.join(valid)}")
        return cls(**dict(options))

    @classmethod
    def paper(cls, options: Mapping[str, Any] | AvoidanceOptions | None = None) -> AvoidanceOptions:
        """The paper's own layer (eqs. 10–11): the defaults without pnskit's braking rows, speed cap and
        conditioning guard (``braking=None``, ``ratio_min=None``), unless ``options`` sets them. A record
        passed in is taken as it is: its fields were chosen."""
        if options is not None and not isinstance(options, Mapping):
            return cls.from_mapping(options)  # a record as it is; anything else is refused, by its type
        return cls.from_mapping({"braking": None, "ratio_min": None, **(options or {})})


def _is_number(x: Any) -> bool:
    """A finite real number (numpy's scalars included; not a bool, not a string)."""
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x)
