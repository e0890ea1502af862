"""What a planned configuration must satisfy: joint limits, no collision, away from the map.

The paper's global option (section 4): *"singularity manifolds are present as virtual
obstacles constraining the configuration space"*. A configuration is valid when

1. it is inside the joint limits;
2. no checked pair of :class:`~pnskit.collision.CollisionModel` (self-collision and the
   obstacles) is closer than ``clearance`` [m];
3. it is away from the singular map. The default criterion is the conditioning of the task
   Jacobian, ``r(q) = σ_min(J)/σ_max(J) ≥ r_min`` (5·10⁻³, the conditioning guard's bound):

   * it is defined on *any* arm, mapped or not (σ is computed, the map need not exist);
   * it bounds what a singularity costs: joint speeds ‖q̇‖ ≤ ‖ẋ‖/σ_min, whereas the joint-space
     distance d ≥ d_circ = 0.1 rad to the RTR⁶ map still allows σ_min/σ_max down to ≈ 10⁻³
     (``benchmarks/bench_conditioning.py``);
   * it is cheap (compiled Jacobian and SVD: µs), where the distance to the nonlinear wrist
     families costs ms per evaluation (a Gauss–Newton foot point);

   ``singular="map"`` uses the map distance d ≥ d_circ instead (eq. 9; the arm's map,
   :func:`~pnskit.avoidance.map_for_arm`) and ``"both"`` requires both. On the RTR⁶ arm's complete
   map a check then costs ≈ 6 ms instead of ≈ 30 µs (measured: a ``plan_motion`` of 20 s instead
   of < 1 s), so it is an option, not the default.

Discrete checks along a motion (the planners' *resolution*, :data:`MOTION_RESOLUTION`, in the
joint space's Euclidean norm) use a stricter floor, ``margin · r_min`` (:data:`RATIO_MARGIN`),
so that the ratio cannot dip below ``r_min`` between two checks at the rates it changes on
these arms; the planners verify the final trajectory at every control sample against
``r_min`` itself.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from enum import Enum

import numpy as np

from ..arm import Arm
from ..avoidance.defaults import DEFAULT_D_CIRC
from ..avoidance.guard import DEFAULT_RATIO_MIN
from ..collision import CollisionModel, Obstacle, as_obstacles
from ..errors import InputError
from ..kernel import singular_values, singular_values_batch
from ..singularity.manifolds import Manifold
from ..singularity.singular_map import MapFamily
from ._options import checked_number
from .joint_walls import ON_WALL, joint_walls

__all__ = ["ValidityChecker", "ValidityOptions", "SingularCriterion", "walls", "WALL_RATIO", "MOTION_RESOLUTION",
           "RATIO_MARGIN", "LIMIT", "SINGULARITY", "COLLISION", "SINGULAR_CRITERIA", "DEFAULT_CLEARANCE"]

#: [rad | m] Distance between two checked configurations along a motion (Euclidean in q).
MOTION_RESOLUTION = 0.01
#: Factor on r_min for the discrete checks of the planners (module doc).
RATIO_MARGIN = 1.2
#: Why a configuration is invalid.
LIMIT, SINGULARITY, COLLISION = "joint limit", "singularity", "collision"


class SingularCriterion(str, Enum):
    """What "away from the map" means (module doc, item 3); a string of the same value is accepted too."""

    #: σ_min/σ_max ≥ r_min (the default: any arm, µs a check).
    RATIO = "ratio"
    #: The map distance d ≥ d_circ (eq. 9): the arm's map, ms a check.
    MAP = "map"
    #: Both of them.
    BOTH = "both"
    #: No singularity criterion (limits and collisions only).
    NONE = "none"


#: Accepted values of ``singular``.
SINGULAR_CRITERIA: tuple[str, ...] = tuple(c.value for c in SingularCriterion)
#: [m] The planners' clearance (every checked pair at least this far apart).
DEFAULT_CLEARANCE = 0.005
#: σ_min/σ_max below which a wall's crossing point on the start–goal line counts as singular (the
#: numerical confirmation of a wall, :meth:`ValidityChecker.separation`).
WALL_RATIO = 1e-6


@dataclass(frozen=True)
class ValidityOptions:
    """The validity criteria a :class:`ValidityChecker` is built from (:meth:`ValidityChecker.from_options`),
    shared by :func:`~pnskit.plan.plan_motion` and :func:`~pnskit.plan.plan_path` (module doc).

    Checked on construction: a bad field raises :class:`~pnskit.errors.InputError` naming it.

    Attributes:
        ratio_min: r_min, the floor on σ_min/σ_max, in (0, 1) (default the conditioning guard's 5·10⁻³).
        singular: a :class:`SingularCriterion` (or its string: ``"ratio"``, ``"map"``, ``"both"``, ``"none"``).
        d_circ: [rad] the map distance bound of ``"map"`` / ``"both"`` (> 0).
        clearance: [m] the minimum distance of every checked pair (≥ 0; default :data:`DEFAULT_CLEARANCE`).
    """

    ratio_min: float = DEFAULT_RATIO_MIN
    singular: SingularCriterion = SingularCriterion.RATIO
    d_circ: float = DEFAULT_D_CIRC
    clearance: float = DEFAULT_CLEARANCE

    def __post_init__(self) -> None:
        if self.singular not in SINGULAR_CRITERIA:
            raise InputError(f"singular must be one of {', '.join(SINGULAR_CRITERIA)}; got {self.singular!r}")
        object.__setattr__(self, "singular", SingularCriterion(self.singular))
        for name, what, ok in (("ratio_min", "in (0, 1) (a floor on σ_min/σ_max)", lambda x: 0 < x < 1),
                               ("d_circ", "a positive distance [rad]", lambda x: x > 0),
                               ("clearance", "a distance ≥ 0 [m]", lambda x: x >= 0)):
            object.__setattr__(self, name, checked_number(name, getattr(self, name), what, ok))

    def as_dict(self) -> dict:
        """The fields as plain JSON values (a Trajectory's ``info``)."""
        return {"ratio_min": self.ratio_min, "singular": self.singular.value, "d_circ": self.d_circ,
                "clearance": self.clearance}


def walls(manifolds, arm: Arm) -> list[tuple[str, np.ndarray, float, bool]]:
    """The families of a map that are whole hyperplane sets ``{q : c·q ≡ v}`` ("walls").

    A wall splits the joint space: along any continuous joint path ``g(q) = c·q − v`` is
    continuous, so a path that avoids ``g ∈ 2πℤ`` (periodic: every joint in ``c`` revolute) or
    ``g = 0`` keeps ``⌊g/2π⌋`` (or the sign of g) — the intermediate value theorem. Walls are the
    :class:`~pnskit.singularity.Manifold` rows whose every branch is one condition
    (``Σ c_j q_j ≡ v (mod 2π)``) and the :class:`~pnskit.singularity.MapFamily` families pinned on one
    joint with no related joint ("pins alone"). Returns ``(name, c, v, periodic)`` per hyperplane.
    """
    revolute = np.array([t == "revolute" for t in arm.joint_types])
    index = {j: i for i, j in enumerate(arm.joint_names)}
    out: list[tuple[str, np.ndarray, float, bool]] = []
    for m in manifolds:
        if isinstance(m, Manifold) and all(len(b.conditions) == 1 for b in m.branches):
            for b in m.branches:
                c = np.zeros(arm.nq)
                for j, coeff in b.conditions[0].coeffs:
                    c[index[j]] = coeff
                out.append((m.name, c, float(b.values[0]), bool(revolute[c != 0].all())))
        elif isinstance(m, MapFamily) and len(m.pinned) == 1 and not m.related:
            (joint, values), = m.pinned.items()
            c = np.zeros(arm.nq)
            c[index[joint]] = 1.0
            out.extend((m.name, c, float(v), bool(revolute[index[joint]])) for v in values)
    return out


class ValidityChecker:
    """Validity of configurations (module doc).

    Args:
        arm: the arm.
        obstacles: :class:`~pnskit.collision.Obstacle` objects (world coordinates), or one.
        collision: a prebuilt :class:`~pnskit.collision.CollisionModel` (then ``obstacles`` must be empty);
            ``False``: no collision checking.
        ratio_min: r_min on σ_min/σ_max.
        singular: a :class:`SingularCriterion` or its string, ``"ratio"`` (default), ``"map"``, ``"both"``
            or ``"none"`` (module doc).
        d_circ: [rad] the map distance bound of ``"map"``/``"both"``.
        clearance: [m] minimum distance of every checked pair (0 here; the planners' default, through
            :class:`ValidityOptions` and :meth:`from_options`, is :data:`DEFAULT_CLEARANCE`).
        frame: task frame of J (default ``arm.end_frame``).
        limit_tolerance: [rad | m] slack on the joint limits (rounding of interpolated paths).
        manifolds: the map of ``"map"``/``"both"`` (a :class:`~pnskit.singularity.SingularMap` or
            manifolds); default the arm's own (:func:`~pnskit.avoidance.map_for_arm`).
    """

    def __init__(self, arm: Arm, obstacles: Obstacle | Iterable[Obstacle] = (), *,
                 collision: CollisionModel | bool | None = None, ratio_min: float = DEFAULT_RATIO_MIN,
                 singular: SingularCriterion | str = SingularCriterion.RATIO, d_circ: float = DEFAULT_D_CIRC,
                 clearance: float = 0.0, frame: str | None = None, limit_tolerance: float = 1e-9,
                 manifolds=None) -> None:
        criteria = ValidityOptions(ratio_min=ratio_min, singular=singular,  # type: ignore[arg-type]
                                   d_circ=d_circ, clearance=clearance)  # checked there, once
        self.arm = arm
        obstacles = as_obstacles(obstacles)
        if collision is None or collision is True:
            self.collision: CollisionModel | None = CollisionModel(arm, obstacles)
        elif collision is False:
            if obstacles:
                raise InputError("obstacles were given with collision=False")
            self.collision = None
        else:
            if obstacles:
                raise InputError("give either obstacles or a prebuilt collision model, not both")
            self.collision = collision
        self.ratio_min = criteria.ratio_min
        self.singular = criteria.singular
        self.d_circ = criteria.d_circ
        self.clearance = criteria.clearance
        self.frame = frame or arm.end_frame
        self.kernel = arm.chain_kernel(arm.frame_id(self.frame))
        self.lower = arm.lower - limit_tolerance
        self.upper = arm.upper + limit_tolerance
        self._distance = self._map_distance(manifolds) if singular in ("map", "both") else None

    @classmethod
    def for_planner(cls, caller: str, arm: Arm, obstacles: tuple[Obstacle, ...], options: ValidityOptions,
                    validity: ValidityChecker | None) -> ValidityChecker:
        """The checker a planner uses: ``validity`` (a prebuilt checker) or the one of ``options`` around
        ``obstacles``. With ``validity`` given, obstacles other than its own or ``options`` other than the
        defaults and its criteria raise :class:`~pnskit.errors.InputError` (they would be ignored)."""
        if validity is None:
            return cls.from_options(arm, obstacles, options)
        if not isinstance(validity, ValidityChecker):
            raise InputError(f"{caller}(): validity must be a ValidityChecker, got {type(validity).__name__}")

        def shapes(obs) -> list[dict]:  # names aside: unnamed obstacles are named when a model is built
            return [{k: v for k, v in o.to_dict().items() if k != "name"} for o in obs]

        if obstacles and shapes(obstacles) != shapes(validity.obstacles):
            raise InputError(f"{caller}(): obstacles given beside validity= that the checker does not hold; "
                             "build the ValidityChecker around them, or pass the obstacles only")
        if options != ValidityOptions() and options != validity.options:
            raise InputError(f"{caller}(): the options' validity criteria {options.as_dict()} differ from those of "
                             f"the checker given as validity= {validity.options.as_dict()}; set them in one place")
        return validity

    @classmethod
    def from_options(cls, arm: Arm, obstacles: Obstacle | Iterable[Obstacle] = (),
                     options: ValidityOptions | None = None, **kwargs) -> ValidityChecker:
        """The checker of ``options`` (default ``ValidityOptions()``) around ``obstacles``;
        ``kwargs``: the other arguments of the constructor (``collision``, ``frame``, ``limit_tolerance``,
        ``manifolds``)."""
        o = ValidityOptions() if options is None else options
        if not isinstance(o, ValidityOptions):
            raise InputError(f"options must be a ValidityOptions, got {type(o).__name__}")
        return cls(arm, obstacles, ratio_min=o.ratio_min, singular=o.singular, d_circ=o.d_circ,
                   clearance=o.clearance, **kwargs)

    @property
    def options(self) -> ValidityOptions:
        """The criteria this checker applies, as :class:`ValidityOptions`."""
        return ValidityOptions(self.ratio_min, self.singular, self.d_circ, self.clearance)

    def _map_distance(self, manifolds=None):
        from ..avoidance.defaults import map_for_arm
        from ..avoidance.distance import SingularityDistance

        if manifolds is None:
            manifolds = map_for_arm(self.arm)
        if manifolds is None:
            raise InputError(f"arm {self.arm.model.name!r} has no singular map; use singular='ratio'")
        return SingularityDistance(manifolds, joint_names=self.arm.joint_names)

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        return () if self.collision is None else self.collision.obstacles

    # -------------------------------------------------------------- measures
    def ratio(self, Q) -> np.ndarray:
        """σ_min/σ_max of J at each row of ``Q`` (N, n) (compiled SVD), (N,)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        s = singular_values_batch(Q, self.kernel.chain)
        return s[:, -1] / np.maximum(s[:, 0], 1e-300)

    def min_ratio(self, Q) -> float:
        """min over the rows of ``Q`` (N, n) of :meth:`ratio` (to rounding), the SVD only where a
        Cholesky test cannot exclude the row (:func:`~pnskit.kernel.sphere_collision.min_ratio`)."""
        from ..kernel.sphere_collision import min_ratio

        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        return float(min_ratio(Q, self.kernel.chain, 16)) if len(Q) else math.inf

    def map_distance(self, Q) -> np.ndarray:
        """Distance to the nearest manifold of the map (eq. 9) [rad] per row of ``Q`` (``"map"``/``"both"``)."""
        if self._distance is None:
            raise InputError("the map distance is only available with singular='map' or 'both'")
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        return np.asarray(self._distance.nearest_batch(Q)[1], dtype=float)

    # --------------------------------------------------------------- verdicts
    def reasons(self, Q, floor: float = 1.0, clearance: float | None = None) -> list[str | None]:
        """Per row of ``Q``: ``None`` (valid) or why not (``"joint limit"``, ``"singularity"``,
        ``"collision"``, in that order of precedence). ``floor`` multiplies r_min (the planners'
        discrete checks use :data:`RATIO_MARGIN`)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        out: list[str | None] = [None] * len(Q)
        inside = ((Q >= self.lower) & (Q <= self.upper)).all(axis=1)
        conditioned = self.conditioned(Q, floor)
        c = self.clearance if clearance is None else clearance
        for i in range(len(Q)):
            if not inside[i]:
                out[i] = LIMIT
            elif not conditioned[i]:
                out[i] = SINGULARITY
            elif self.collision is not None and self.collision.in_collision(Q[i], c):
                out[i] = COLLISION
        return out

    def conditioned(self, Q, floor: float = 1.0) -> np.ndarray:
        """(N,) bool: the singular criterion holds at each row (``floor`` × the bounds)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        ok = np.ones(len(Q), dtype=bool)
        if self.singular in ("ratio", "both"):
            ok &= self.ratio(Q) >= floor * self.ratio_min
        if self.singular in ("map", "both"):
            ok &= self.map_distance(Q) >= floor * self.d_circ
        return ok

    def is_valid(self, q: np.ndarray, floor: float = RATIO_MARGIN) -> bool:
        """One configuration (float64 C-contiguous (n,) array; the OMPL callback's hot path)."""
        if not ((q >= self.lower).all() and (q <= self.upper).all()):
            return False
        if self.singular in ("ratio", "both"):
            s = singular_values(self.kernel.jacobian(q))
            if s[-1] < floor * self.ratio_min * s[0]:
                return False
        if self._distance is not None and self._distance(q)[1] < floor * self.d_circ:
            return False
        return self.collision is None or not self.collision.in_collision(q, self.clearance)

    def separation(self, q_start: np.ndarray, q_goal: np.ndarray) -> str:
        """Why no conditioned joint path from ``q_start`` to ``q_goal`` can exist, in words
        (``""`` when none of these tests proves it). The ends need not be valid: a test claims nothing
        where an end is on its set (det J's sign is read only where σ_min/σ_max ≥ :data:`WALL_RATIO` at both
        ends, a joint wall only where both ends are off its values). Each test is a set on which
        σ_min = 0 that every joint path inside the box of the joint limits between them must cross
        (intermediate value theorem), so it holds whatever the ``singular`` criterion that forbids σ_min = 0
        (all but ``"none"``, which gets ``""``):

        * a square Jacobian (n = 6) whose determinant has opposite signs at the two ends;
        * a joint wall of the arm (:func:`~pnskit.plan.joint_walls.joint_walls`: a joint value at which
          σ_min = 0 whatever the other joints, found on the Jacobian once per arm, only when the det J
          test did not decide) between the ends' values of that joint, confirmed singular
          (σ ratio < :data:`WALL_RATIO`) where the straight line meets it. On n = 6 this covers the
          factorisation det J = Π f_k · (det J / Π f_k) too: the quotient's sign is det J's times the
          factors', so it differs only where one of these two tests already proves it (:mod:`.joint_walls`);
        * with the map loaded (``singular="map"`` or ``"both"``), a wall of the map (:func:`walls`)
          between them, confirmed the same way.
        """
        qs, qg = self.arm.check_q(q_start, "q_start"), self.arm.check_q(q_goal, "q_goal")
        if self.singular == "none":
            return ""  # σ_min = 0 is allowed: nothing separates
        if self.arm.nq == 6 and (self.ratio(np.vstack([qs, qg])) >= WALL_RATIO).all():  # signs beyond rounding
            ds, dg = (float(np.linalg.det(self.kernel.jacobian(q))) for q in (qs, qg))
            if ds * dg < 0.0:
                return (f"det J changes sign between the start ({ds:+.3g}) and the goal ({dg:+.3g}): "
                        "every joint path between them crosses det J = 0")
        for wall in joint_walls(self.arm, self.kernel.chain):
            j = wall.joint
            x = wall.crossing(float(qs[j]), float(qg[j]))
            if x is None:
                continue
            q_cross = qs + (x - qs[j]) / (qg[j] - qs[j]) * (qg - qs)
            if self.ratio(q_cross)[0] < WALL_RATIO:
                return (f"{wall.name} = {qs[j]:.4g} at the start and {qg[j]:.4g} at the goal lie on opposite "
                        f"sides of {wall.name} = {x:.4g}, on the family {wall.family()} (factor {wall.factor()}; "
                        "σ_min = 0 whatever the other joints): every joint path crosses it")
        if self._distance is None:
            return ""
        for name, c, v, periodic in walls(self._distance.manifolds, self.arm):
            gs, gg = float(c @ qs) - v, float(c @ qg) - v
            off = [abs(math.remainder(g, 2 * math.pi)) if periodic else abs(g) for g in (gs, gg)]
            if min(off) < ON_WALL:
                continue  # an end on the wall: nothing proved
            if periodic:
                ks, kg = math.floor(gs / (2 * math.pi)), math.floor(gg / (2 * math.pi))
                if ks == kg:
                    continue
                g_cross = 2 * math.pi * (min(ks, kg) + 1)
            elif gs * gg < 0.0:
                g_cross = 0.0
            else:
                continue
            q_cross = qs + (g_cross - gs) / (gg - gs) * (qg - qs)
            if self.ratio(q_cross)[0] < WALL_RATIO:
                return (f"the start and the goal lie on opposite sides of family {name} "
                        f"({' + '.join(f'{c[i]:g}·{self.arm.joint_names[i]}' for i in np.flatnonzero(c))} ≡ "
                        f"{v:.4g}{' (mod 2π)' if periodic else ''}, singular everywhere): every joint path crosses it")
        return ""

    def describe(self, q: np.ndarray) -> str:
        """Why ``q`` is invalid, in words (``""`` if valid), e.g. for a start or goal."""
        q = self.arm.check_q(q)
        reason = self.reasons(q[None, :], floor=1.0)[0]
        if reason is None:
            return ""
        if reason == LIMIT:
            bad = [f"{self.arm.joint_names[i]}={q[i]:.4g} not in [{self.arm.lower[i]:.4g}, {self.arm.upper[i]:.4g}]"
                   for i in np.flatnonzero((q < self.lower) | (q > self.upper))]
            return "outside the joint limits: " + ", ".join(bad)
        if reason == SINGULARITY:
            parts = []
            if self.singular in ("ratio", "both"):
                parts.append(f"σ_min/σ_max = {self.ratio(q)[0]:.2e} (floor {self.ratio_min:.1e})")
            if self.singular in ("map", "both"):
                parts.append(f"map distance {self.map_distance(q)[0]:.3f} rad (d_circ {self.d_circ})")
            return "on the singular map: " + ", ".join(parts)
        assert self.collision is not None
        d, k = self.collision.min_distance(q)
        a, b = self.collision.pairs[k]
        return f"in collision: {a} and {b} at {d * 1e3:.1f} mm (clearance {self.clearance * 1e3:.1f} mm)"
