"""Joint-space motion planning around obstacles and the singular map (OMPL), then TOPP-RA.

:func:`plan_motion` — the paper's global option (section 4: the singular manifolds as virtual
obstacles of the configuration space):

1. **Validity** of a configuration: :class:`~pnskit.plan.validity.ValidityChecker` — joint
   limits, no collision closer than ``clearance``, and σ_min/σ_max ≥ r_min (or the map
   distance; see that module for the choice). Motions are checked by OMPL's discrete motion
   validator at ``resolution`` [rad] (Euclidean in q) with the stricter floor
   :data:`~pnskit.plan.validity.RATIO_MARGIN` · r_min.
2. **Search**: an OMPL sampling planner (``planner=``, RRTConnect by default) in the box of the joint
   limits, seeded (``ompl.util.RNG.setSeed``) so equal inputs give equal paths; on the compiled checks
   RRTConnect is the balanced, compiled RRT-Connect of :mod:`pnskit.kernel.rrt_connect` unless
   ``compiled_search=False`` (:meth:`~pnskit.plan.sphere_model.CompiledValidity.search`, seeded by ``seed``:
   the smaller tree grows, where OMPL's alternates and spends its time growing the free tree while the other
   one is stuck). Written here, not taken from OMPL, because OMPL has no balanced variant and its search
   calls back into Python for every state and edge; measured against OMPL's RRTConnect on the same compiled
   checks (``bench_mbm``, 70 Panda problems, CPU): median 27.3 against 28.0 ms, p95 110 against 296 ms,
   the slowest 0.63 against 2.7 s; on MBM Fetch's quick set 21/21 solved against 18/21.
3. **Simplification**: OMPL's ``PathSimplifier.simplifyMax`` (vertex reduction and shortcuts,
   iteration-bounded, hence deterministic) — on the compiled checks (:mod:`.sphere_model`) its
   ``reduceVertices`` only (:data:`SIMPLIFY_COMPILED`) — then :func:`~pnskit.plan.shorten.shortened` pulls the
   polyline taut toward the straight line (subdivide, Laplacian pull, reduce; every segment
   checked as the motion validator does); :func:`~pnskit.plan.detour.faster_detour` replaces a path
   whose estimated time exceeds the rest-to-rest bound by a valid one via point displaced in the
   joints with time to spare, where that is faster.
4. **Geometric path**: a cubic spline through the waypoints (chord-length parameter s). Where it
   leaves the valid set between the waypoints (checked at ``resolution/2``), the polyline is
   subdivided there and the spline rebuilt; if that does not settle in
   :data:`MAX_REFINEMENTS` rounds, the polyline itself is used with a stop at every waypoint.
5. **Timing**: :func:`~pnskit.plan.timing.time_optimal` — TOPP-RA under the speed and
   acceleration limits, verified by finite differences at the control period.

Planning failures are *reported* (``fraction = 0`` and ``reason``): an invalid start or goal
(``"start in collision"``, ``"goal on the singular map"``, …), start and goal on opposite sides
of a singular set that every joint path must cross (``"separated by the singular map"``, proved
before any search: :meth:`~pnskit.plan.validity.ValidityChecker.separation`; where an endpoint on the map was
escaped and every pair of escaped ends is separated, more escapes are tried first — toward the other end and
along every ±eᵢ ± eⱼ, :func:`_wider_escapes` — since an end on the map borders every region around it) or no path within
``time_limit`` (``"no path found"``); malformed input raises :class:`~pnskit.errors.InputError`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ..arm import Arm
from ..collision import Obstacle, as_obstacles
from ..errors import InputError
from ._options import MAX_SEED, MAX_TIME_LIMIT, check_shared_fields, checked_integer, checked_number, merged_options
from .detour import faster_detour
from .escape import DEFAULT_ESCAPE_RADIUS, bent_escapes, escapes
from .shorten import shortened
from .speed_cap import controller_speed_cap
from .sphere_model import EDGE_PLANNERS, compiled_validity
from .timing import Timed, TimingError, spline_values, time_optimal, time_path
from .trajectory import PlanStatus, Trajectory
from .validity import COLLISION, LIMIT, MOTION_RESOLUTION, RATIO_MARGIN, SINGULARITY, ValidityChecker, ValidityOptions

__all__ = ["plan_motion", "MotionOptions", "OMPLPlanner", "PLANNERS", "MAX_REFINEMENTS"]

#: The simplification on the compiled checks: OMPL's ``reduceVertices`` alone, then :func:`shortened`. On
#: 19 MBM problems (3 per scene, bench_mbm's quick set) it took 35 % less time than ``simplifyMax`` and
#: :func:`shortened` together, for motions 6 % shorter in duration in sum (paths 3.5 % longer in length).
SIMPLIFY_COMPILED = "reduceVertices"
#: Rounds of polyline subdivision before falling back to stopping at the waypoints (module doc, step 4).
MAX_REFINEMENTS = 6
#: Escape segments per endpoint tried where every pair of the first ones is separated (:func:`_wider_escapes`).
WIDER_ESCAPES = 32
#: plan_motion's keywords of 0.1, now fields of MotionOptions (and of its ValidityOptions).
_FLAT = frozenset({"planner", "seed", "time_limit", "ratio_min", "singular", "d_circ", "clearance", "resolution",
                   "rate", "velocity_scale", "acceleration_scale", "escape_radius"})
#: An invalid endpoint's kind in a reason's words ("start on the singular map").
_KIND = {SINGULARITY: "on the singular map", COLLISION: "in collision", LIMIT: "outside the joint limits"}


class OMPLPlanner(str, Enum):
    """The OMPL geometric planners :func:`plan_motion` can search with (``MotionOptions.planner``;
    a string of the same value is accepted too)."""

    RRT_CONNECT = "RRTConnect"
    RRT = "RRT"
    RRT_STAR = "RRTstar"
    PRM = "PRM"
    PRM_STAR = "PRMstar"
    KPIECE1 = "KPIECE1"
    BKPIECE1 = "BKPIECE1"
    LBKPIECE1 = "LBKPIECE1"
    BIT_STAR = "BITstar"
    INFORMED_RRT_STAR = "InformedRRTstar"
    FMT = "FMT"
    BFMT = "BFMT"
    AORRTC = "AORRTC"


#: The OMPL planners' names (:class:`OMPLPlanner`'s values).
PLANNERS: tuple[str, ...] = tuple(p.value for p in OMPLPlanner)


@dataclass(frozen=True)
class MotionOptions:
    """Options of :func:`plan_motion` (module doc); the defaults are the tested ones.

    Checked on construction: a bad field raises :class:`~pnskit.errors.InputError` naming it.

    Attributes:
        planner: the OMPL search, a :class:`OMPLPlanner` (or its name; default RRTConnect).
        compiled_search: with ``planner`` RRTConnect and the compiled checks (:mod:`.sphere_model`), search
            with pnskit's balanced RRT-Connect in one compiled loop (:mod:`pnskit.kernel.rrt_connect`: the
            smaller tree grows, where OMPL's alternates) in place of OMPL's; ``False``: OMPL's RRTConnect
            (module doc, step 2).
        seed: OMPL's random seed, an integer ≥ 0 (OMPL is given ``seed + 1``: it refuses 0).
        time_limit: [s] for the search (> 0).
        resolution: [rad] the motion-check step, Euclidean in q (> 0; :data:`~pnskit.plan.validity.MOTION_RESOLUTION`).
        rate: [Hz] the control rate: the trajectory's sample rate (> 0).
        velocity_scale, acceleration_scale: fractions in (0, 1] of the arm's limits to plan with.
        escape_radius: [rad | m] the longest straight escape from a start (to a goal) on the map or inside
            the clearance margin (:mod:`.escape`), along which σ_min/σ_max rises (falls) monotonically (≥ 0;
            0: refuse such endpoints).
        validity: the validity criteria (:class:`~pnskit.plan.validity.ValidityOptions`: σ floor,
            singularity criterion, map distance, clearance), shared with :func:`~pnskit.plan.plan_path`.
        speed_cap: time the path inside the speed cap of the avoiding controller too
            (``PNS(arm, avoid_singularities=True)``'s default safety sphere, at ``rate``: near the arm's map it
            bounds the map's joints, :meth:`SafetySphere.joint_speed_caps
            <pnskit.avoidance.SafetySphere.joint_speed_caps>`), so that controller can follow the plan
            without slowing it: where the cap binds, a plan timed at the limits leaves no acceleration to slow
            along the path, and E leaves it (a probe's 352 plans: 24 above 1 mm, up to 25 mm; all 24 within
            0.48 mm timed with the cap). The price: slower plans wherever they pass near the map (crossing
            pairs of the bundled arm: 2.8 × the rest-to-rest bound at the median instead of 1.5 ×) and the
            distance query at the timing's grid points (6–147 ms a plan there). Default ``False``:
            the speed and acceleration limits alone (the fastest plan; the bare controller's). An arm
            without a map has no cap; the Planner warns when a solver with a cap runs a plan timed without.
    """

    planner: OMPLPlanner = OMPLPlanner.RRT_CONNECT
    compiled_search: bool = True
    seed: int = 0
    time_limit: float = 10.0
    resolution: float = MOTION_RESOLUTION
    rate: float = 1000.0
    velocity_scale: float = 1.0
    acceleration_scale: float = 1.0
    escape_radius: float = DEFAULT_ESCAPE_RADIUS
    speed_cap: bool = False
    validity: ValidityOptions = field(default_factory=ValidityOptions)

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise InputError(f"unknown planner {self.planner!r}; valid: {', '.join(PLANNERS)}")
        object.__setattr__(self, "planner", OMPLPlanner(self.planner))
        if not isinstance(self.compiled_search, bool):
            raise InputError(f"compiled_search must be True or False, got {self.compiled_search!r}")
        if not isinstance(self.speed_cap, bool):
            raise InputError(f"speed_cap must be True or False, got {self.speed_cap!r}")
        object.__setattr__(self, "seed", checked_integer("seed", self.seed, 0, MAX_SEED))  # as PathOptions' seed
        what = f"a positive number of seconds (at most {MAX_TIME_LIMIT:g})"
        object.__setattr__(self, "time_limit", checked_number("time_limit", self.time_limit, what,
                                                             lambda x: 0 < x <= MAX_TIME_LIMIT))
        check_shared_fields(self, ValidityOptions)


def plan_motion(arm: Arm, q_start, q_goal, obstacles: Obstacle | Iterable[Obstacle] = (),
                options: MotionOptions | None = None, *, validity: ValidityChecker | None = None,
                **deprecated) -> Trajectory:
    """A collision-free, conditioned, time-optimal joint trajectory from ``q_start`` to ``q_goal`` (module doc).

    Args:
        arm: the arm.
        q_start, q_goal: (n,) configurations inside the joint limits.
        obstacles: :class:`~pnskit.collision.Obstacle` objects in world coordinates (or one).
        options: :class:`MotionOptions` (planner, seed, time limit, resolution, rate, speed scales, escape
            radius, and the validity criteria as :class:`~pnskit.plan.validity.ValidityOptions`); default
            ``MotionOptions()``.
        validity: a prebuilt :class:`ValidityChecker` (then ``obstacles`` and ``options.validity`` are its:
            other obstacles or non-default criteria beside it raise :class:`~pnskit.errors.InputError`).
        **deprecated: the flat keywords of the previous release (``seed=``, ``clearance=``, …), merged into
            ``options`` with a DeprecationWarning (a keyword that contradicts a field ``options`` sets:
            :class:`~pnskit.errors.InputError`); removed in the next release.

    Returns:
        A :class:`~pnskit.plan.Trajectory` (``fraction`` 1, or 0; its ``status`` a
        :class:`~pnskit.plan.PlanStatus`, ``reason`` and ``message`` in words);
        ``info`` times the parts [s]: ``endpoints_time`` (from the call to the search: the endpoints'
        checks and escapes), ``search_time``, ``simplify_time``, ``shorten_time``, ``timing_time``,
        ``verify_time`` (the spline's checks), and names the ``validity`` path (``"compiled spheres"``:
        :mod:`~pnskit.plan.sphere_model`, or ``"coal"``); where an endpoint was escaped,
        ``start_escape`` / ``goal_escape``: its ``length`` [rad | m], ``ratio`` (σ_min/σ_max at both ends),
        ``q`` (the escaped configuration) and ``vertices`` (the chords' ends from the endpoint on).
    """
    started = time.perf_counter()
    o = merged_options("plan_motion", MotionOptions, options, deprecated, _FLAT, obstacles)
    planner, seed, time_limit, resolution = o.planner.value, o.seed, o.time_limit, o.resolution
    rate, velocity_scale, acceleration_scale, escape_radius = o.rate, o.velocity_scale, o.acceleration_scale, \
        o.escape_radius
    qs, qg = arm.check_within_limits(q_start, "q_start"), arm.check_within_limits(q_goal, "q_goal")
    qs, qg = np.clip(qs, arm.lower, arm.upper), np.clip(qg, arm.lower, arm.upper)
    obstacles = as_obstacles(obstacles)  # one Obstacle or a list of them
    checker = ValidityChecker.for_planner("plan_motion", arm, obstacles, o.validity, validity)
    dt = 1.0 / rate
    info: dict = {"planner": planner, "seed": seed, "resolution": resolution, "singular": checker.singular.value,
                  "ratio_min": checker.ratio_min, "clearance": checker.clearance}
    info["escape_radius"] = escape_radius
    # ends proven apart as they are skip the escapes (seconds) and end in _unseparated's proof (ms)
    apart = _apart(checker, qs, qg)
    ends: list = []
    for which, q in (("start", qs), ("goal", qg)):
        found, status, reason, message = (_escapes(checker, q, which, escape_radius, seed) if not apart
                                          else ([None], None, "", ""))
        if status is not None:
            return _failure(arm, qs, checker, status, reason, message, info, started)
        ends.append(found)
    if np.array_equal(qs, qg):
        message = ""
        if ends[0] != [None]:  # on the map (or below the search's margin): the arm stays where its escapes begin
            r = float(checker.ratio(qs[None, :])[0])
            stay = {"length": 0.0, "ratio": [r, r], "q": qs.tolist(), "vertices": [qs.tolist()]}
            info["start_escape"] = info["goal_escape"] = stay
            where = checker.describe(qs) or f"within the search's margin of the floor (σ_min/σ_max {r:.3g})"
            message = f"the start is the goal and is {where}: the arm stays there, at rest (a zero-length escape)"
        return _finish(arm, checker, Timed.at_rest(qs), 1.0, "", message, info, started, dt,
                       np.array([qs]))
    chosen, apart = _unseparated(checker, qs, qg, ends[0], ends[1])
    if chosen is None and any(e is not None for end in ends for e in end):  # the escapes tried, not the ends
        ends = [_wider_escapes(checker, qs, qg, ends[0], escape_radius, seed),
                _wider_escapes(checker, qg, qs, ends[1], escape_radius, seed)]
        chosen, apart = _unseparated(checker, qs, qg, ends[0], ends[1])
    if chosen is None:
        return _failure(arm, qs, checker, PlanStatus.SEPARATED_BY_MAP, "separated by the singular map", apart, info,
                        started)
    info["endpoints_time"] = time.perf_counter() - started
    starts = [qs if e is None else e.end for e in chosen[0]]
    goals = [qg if e is None else e.end for e in chosen[1]]
    found = _search(arm, starts, goals, checker, planner, seed, time_limit, resolution, info, o.compiled_search)
    if found is None:
        return _failure(arm, qs, checker, PlanStatus.NO_PATH_IN_TIME, "no path found",
                        f"{planner} found no valid path in {time_limit:g} s", info, started)
    waypoints, i_s, i_g = found
    esc_s, esc_g = chosen[0][i_s], chosen[1][i_g]  # the escapes the path begins and ends with
    for which, esc in (("start", esc_s), ("goal", esc_g)):
        if esc is not None:
            info[f"{which}_escape"] = {"length": esc.length, "ratio": [float(esc.ratio[0]), float(esc.ratio[-1])],
                                       "q": esc.end.tolist(), "vertices": esc.vertices.tolist()}
    t0 = time.perf_counter()
    waypoints = shortened(waypoints, checker, resolution)  # step 3b: pulled taut toward the straight line
    info["shorten_time"], info["waypoints"] = time.perf_counter() - t0, len(waypoints)
    v = arm.velocity_limit * velocity_scale
    a = arm.acceleration_limit * acceleration_scale
    t0 = time.perf_counter()
    waypoints, detour = faster_detour(waypoints, checker, resolution, v, a, seed=seed)  # step 3c
    info["detour"] = detour.as_dict()
    info["detour_time"] = time.perf_counter() - t0
    # valid waypoints lie in the limits to the checker's rounding (1e-9): inside them exactly for the timing
    waypoints = np.clip(waypoints, arm.lower, arm.upper)
    cap = controller_speed_cap(arm, dt) if o.speed_cap else None
    info["speed_cap"] = cap is not None
    try:
        timed = _timed_path(waypoints, checker, resolution, v, a, dt, arm, info, cap)
    except TimingError as exc:  # not expected (every fallback ends at stops at waypoints): reported, not raised
        return _failure(arm, qs, checker, PlanStatus.TIMING, "timing", f"the path found could not be timed: {exc}",
                        info, started)
    except _Unverified as exc:  # the search's motion checks were coarser than the verification
        return _failure(arm, qs, checker, PlanStatus.COLLISION, "invalid between motion checks", str(exc), info,
                        started)
    if esc_s is not None or esc_g is not None:  # the escapes, each chord timed rest to rest (a straight segment)
        parts = [] if esc_s is None else _chords_timed(esc_s.vertices, v, a, dt, arm, cap)
        parts.append(timed)
        if esc_g is not None:
            parts += _chords_timed(esc_g.vertices[::-1], v, a, dt, arm, cap)
        timed = _concatenated(parts)
        waypoints = np.vstack(([] if esc_s is None else [esc_s.vertices[:-1]]) + [waypoints]
                              + ([] if esc_g is None else [esc_g.vertices[::-1][1:]]))
    return _finish(arm, checker, timed, 1.0, "", "", info, started, dt, waypoints)


def _escapes(checker: ValidityChecker, q: np.ndarray, which: str, radius: float, seed: int):
    """``(escapes, status, reason, message)`` of an endpoint: ``[None]`` (valid: nothing to escape) or its
    escape segments (:mod:`.escape`); a status where it is in contact or has no escape. A valid endpoint
    below ``RATIO_MARGIN`` · r_min, which the search's motion checks cannot reach or leave where σ does
    not rise fast enough around it, gets its rising escapes first and itself last."""
    why = "" if _valid(checker, q) else checker.describe(q)
    if not why:
        if checker.conditioned(q[None, :], RATIO_MARGIN)[0]:
            return [None], None, "", ""
        # valid, but inside the band [r_min, RATIO_MARGIN · r_min) the search's motion checks exclude
        # around it: leave it along a rising escape where one exists, else try it as it is
        rising = escapes(checker, q, radius, seed=seed, floor=RATIO_MARGIN) or bent_escapes(checker, q, radius,
                                                                                             floor=RATIO_MARGIN)
        return rising + [None], None, "", ""
    status = PlanStatus.START_INVALID if which == "start" else PlanStatus.GOAL_INVALID
    reason = f"{which} {_KIND[checker.reasons(q[None, :], floor=1.0)[0] or LIMIT]}"
    if checker.collision is not None and checker.collision.in_collision(q, 0.0):
        # the contact is what refuses it (no escape leaves a contact), whatever the first failed check
        return [], status, f"{which} {_KIND[COLLISION]}", (f"the {which} is {_contact(checker, q)} (in contact)"
                                                          f"{'' if why.startswith('in collision') else '; ' + why}"
                                                          f"{_allow_hint(checker, q)}")
    found = escapes(checker, q, radius, seed=seed) or bent_escapes(checker, q, radius)
    if not found:
        return [], status, reason, (f"the {which} is {why}, and no escape of ≤ {radius:g} rad (straight, or bent "
                                    "around the obstacles) leaves it monotonically (escape_radius)")
    return found, None, "", ""


def _contact(checker: ValidityChecker, q: np.ndarray) -> str:
    """The closest pair at ``q`` in words (as :meth:`ValidityChecker.describe` says a collision)."""
    cm = checker.collision
    assert cm is not None
    d, k = cm.min_distance(q)
    a, b = cm.pairs[k]
    return f"in collision: {a} and {b} at {d * 1e3:.1f} mm (clearance {checker.clearance * 1e3:.1f} mm)"


def _wider_escapes(checker: ValidityChecker, q: np.ndarray, other: np.ndarray, found: list, radius: float,
                   seed: int) -> list:
    """``found`` (an endpoint's escapes, :func:`_escapes`) and more, where every pair of the first ones was
    separated: a separation of escaped ends proves nothing of an endpoint on the map, which borders every
    region around it, and the first escapes (the shortest :data:`WIDER_ESCAPES` of the module's directions)
    can miss the region of the other end — UR5's upright start lies on its elbow and shoulder families, and
    the region of elbow and shoulder signs both negative begins along e₂ − e₃, no direction tried there
    (MBM bookshelf_thin #71). Tried: the direction toward ``other`` and every ±eᵢ ± eⱼ, up to
    :data:`WIDER_ESCAPES` segments."""
    if all(e is None for e in found):
        return found  # valid as it is: nothing escaped
    n = len(q)
    pairs = [s * np.eye(n)[i] + t * np.eye(n)[j] for i in range(n) for j in range(i + 1, n)
             for s in (1.0, -1.0) for t in (1.0, -1.0)]
    floor = RATIO_MARGIN if any(e is None for e in found) else 1.0  # a valid end in the band: rising escapes
    more = escapes(checker, q, radius, seed=seed, floor=floor, limit=WIDER_ESCAPES,
                   directions=np.array([other - q] + pairs))
    have = [e.end for e in found if e is not None]
    new = [e for e in more if not any(np.array_equal(e.end, h) for h in have)]
    keep_valid = [None] if any(e is None for e in found) else []
    return [e for e in found if e is not None] + new + keep_valid


def _allow_hint(checker: ValidityChecker, q: np.ndarray) -> str:
    """The way out where the contact is between two of the arm's own bodies: a parked pose whose collision
    meshes overlap (Z1's home pose; a model without an SRDF) is a fact of the model, not of the arm."""
    cm = checker.collision
    assert cm is not None
    _, k = cm.min_distance(q)
    a, b = cm.pairs[k]
    obstacles = {o.name for o in cm.obstacles}
    if a in obstacles or b in obstacles:
        return ""
    return (f"; if that contact exists only in the model, allow the pair: ValidityChecker(arm, "
            f"collision=CollisionModel(arm, obstacles, allowed_pairs=[({a!r}, {b!r})])) as validity=")


def _apart(checker: ValidityChecker, qs: np.ndarray, qg: np.ndarray) -> str:
    """:meth:`ValidityChecker.separation` of the ends themselves: every path from ``qs`` to ``qg``, an escape
    included, crosses the set it names (it claims nothing where an end lies on it). Not where an end is in
    contact: that end's own status comes first."""
    cm = checker.collision
    if cm is not None and (_in_contact(checker, qs) or _in_contact(checker, qg)):
        return ""
    return checker.separation(qs, qg)


def _valid(checker: ValidityChecker, q: np.ndarray) -> bool:
    """``checker.reasons(q, floor=1)`` is None: on the compiled checks where they apply (the same verdict:
    coal decides every pair near contact, :meth:`~pnskit.plan.sphere_model.CompiledValidity.reasons`)."""
    fast = compiled_validity(checker)
    return (fast or checker).reasons(q[None, :], floor=1.0)[0] is None


def _in_contact(checker: ValidityChecker, q: np.ndarray) -> bool:
    """coal's contact query at clearance 0; first, on the compiled checks, their collision verdict at the
    clearance (coal on the pairs near contact): free there is free at 0 (the common case, without a query
    of every pair)."""
    fast = compiled_validity(checker)
    if fast is not None and fast.collision_free(q[None, :])[0]:
        return False
    assert checker.collision is not None
    return checker.collision.in_collision(q, 0.0)


def _unseparated(checker: ValidityChecker, qs: np.ndarray, qg: np.ndarray, starts: list, goals: list):
    """``((start escapes, goal escapes), "")``: every start escape and every goal escape that is part of a
    pair no singular set separates (:meth:`ValidityChecker.separation` on the escaped ends), shortest first;
    ``(None, proof)`` with the first proof found where every pair is separated.

    All of them go to the search (several start and goal states): an endpoint on several families
    (UR5 upright: shoulder, elbow and wrist) has escapes into several regions the map's walls cut apart,
    and a proof on det J alone (n = 6) cannot tell which one reaches the goal; the search finds it."""
    first = ""
    keep_s: list = []
    keep_g: list = []
    for es in starts:
        for eg in goals:
            apart = checker.separation(qs if es is None else es.end, qg if eg is None else eg.end)
            if not apart:
                keep_s += [es] if not any(es is k for k in keep_s) else []
                keep_g += [eg] if not any(eg is k for k in keep_g) else []
            first = first or apart
    if not keep_s:
        pairs = len(starts) * len(goals)
        return None, (first if pairs == 1 else
                      f"each of the {pairs} pairs of an escaped start and goal is separated; the first: {first}")
    return (keep_s, keep_g), ""


def _segment(q0: np.ndarray, q1: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float, arm: Arm,
             cap: Callable[[np.ndarray], np.ndarray] | None = None) -> Timed:
    return time_path(np.array([0.0, 1.0]), np.vstack([q0, q1]), v, a, dt, arm.lower, arm.upper, velocity_cap=cap)


def _chords_timed(vertices: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float, arm: Arm,
                  cap: Callable[[np.ndarray], np.ndarray] | None = None) -> list[Timed]:
    """An escape's chords (:attr:`.escape.Escape.vertices`, in the order travelled), each timed rest to rest
    (within ``cap`` too: ``MotionOptions.speed_cap``): along a straight segment so timed, r and d are monotone
    in time as in the escape's λ."""
    return [_segment(vertices[k], vertices[k + 1], v, a, dt, arm, cap) for k in range(len(vertices) - 1)]


def _search(arm: Arm, starts: list[np.ndarray], goals: list[np.ndarray], checker: ValidityChecker, planner: str,
            seed: int, time_limit: float, resolution: float, info: dict, compiled_search: bool = True
            ) -> tuple[np.ndarray, int, int] | None:
    """OMPL (or, RRTConnect on the compiled checks with ``compiled_search``,
    :meth:`~.sphere_model.CompiledValidity.search`):
    ``(waypoints (K, n), i, j)`` — the simplified path from ``starts[i]`` to ``goals[j]`` — or None
    (module doc, steps 2–3). One start and one goal in the common case; several where an endpoint escapes
    into several regions (:func:`_unseparated`): OMPL's start states and a set of goal states.

    Every OMPL object lives in this frame only and the validity callback holds none of them (no
    reference cycle), so nothing of OMPL outlives the call (nanobind would report it as leaked at exit)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    n = arm.nq
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)  # OMPL's own messages (and its "seed after RNG use" error) stay quiet
    try:
        ou.RNG.setSeed(int(seed) + 1)
        space = ob.RealVectorStateSpace()
        for i in range(n):
            space.addDimension(float(arm.lower[i]), float(arm.upper[i]))
        ss = og.SimpleSetup(space)
        ends = [q.tolist() for q in (*starts, *goals)]
        is_valid = checker.is_valid

        def valid(state) -> bool:
            q = state[0:n]
            # the start and the goal are checked against r_min itself (a start at 1.1 r_min is fine)
            return is_valid(np.array(q), floor=1.0 if q in ends else RATIO_MARGIN)

        ss.setStateValidityChecker(valid)
        space.setup()
        si = ss.getSpaceInformation()
        si.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
        fast = compiled_validity(checker)  # spheres against primitives: the compiled checks
        info["validity"] = "compiled spheres" if fast is not None else "coal"
        if fast is not None:
            fast.attach(si, (*starts, *goals), resolution, motion=planner in EDGE_PLANNERS)
        if len(starts) == 1 and len(goals) == 1:
            start, goal = space.allocState(), space.allocState()
            start[0:n] = ends[0]
            goal[0:n] = ends[1]
            ss.setStartAndGoalStates(start, goal)
        else:
            target = ob.GoalStates(si)
            for q in starts:
                state = space.allocState()
                state[0:n] = q.tolist()
                ss.addStartState(state)
            for q in goals:
                state = space.allocState()
                state[0:n] = q.tolist()
                target.addState(state)
            ss.setGoal(target)
        t0 = time.perf_counter()
        if fast is not None and planner == "RRTConnect" and compiled_search:  # balanced, compiled (sphere_model)
            info["search"] = "balanced RRT-Connect (compiled)"
            found = fast.search(starts, goals, resolution, seed, float(time_limit))
            info["search_time"] = time.perf_counter() - t0
            if found is None:
                return None
            si.setup()  # for the simplifier (ss.solve sets it up on OMPL's own search)
            path, state = og.PathGeometric(si), space.allocState()
            for q in found:
                state[0:n] = q.tolist()
                path.append(state)  # a copy
        else:
            info["search"] = f"OMPL {planner}"
            ss.setPlanner(getattr(og, planner)(si))
            ss.solve(float(time_limit))
            info["search_time"] = time.perf_counter() - t0
            if not ss.haveExactSolutionPath():
                return None
            path = ss.getSolutionPath()
        info["raw_waypoints"] = int(path.getStateCount())
        t0 = time.perf_counter()
        # on the compiled checks vertex reduction only: shortened() pulls the rest (SIMPLIFY_COMPILED)
        getattr(og.PathSimplifier(si), SIMPLIFY_COMPILED if fast is not None else "simplifyMax")(path)
        info["simplify_time"] = time.perf_counter() - t0
        W = np.array([path.getState(k)[0:n] for k in range(path.getStateCount())], dtype=float)
        info["waypoints"] = len(W)
        i = int(np.argmin([np.abs(W[0] - q).max() for q in starts]))  # the ends are states the path keeps
        j = int(np.argmin([np.abs(W[-1] - q).max() for q in goals]))
        W[0], W[-1] = starts[i], goals[j]
        return W, i, j
    finally:
        ou.setLogLevel(level)


def _spline_samples(s: np.ndarray, W: np.ndarray, step: float) -> np.ndarray:
    """The not-a-knot cubic spline through (s, W) (the one TOPP-RA times) at spacing ≤ step."""
    m = max(2, int(math.ceil((s[-1] - s[0]) / step)) + 1)
    from scipy.interpolate import CubicSpline

    return spline_values(CubicSpline(s, W, bc_type="not-a-knot"), np.linspace(s[0], s[-1], m))[0]


def _chord(W: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))])


def _timed_path(W: np.ndarray, checker: ValidityChecker, resolution: float, v: np.ndarray, a: np.ndarray,
                dt: float, arm: Arm, info: dict, cap: Callable[[np.ndarray], np.ndarray] | None = None) -> Timed:
    """Steps 4–5 of the module doc: a valid spline (or the polyline with stops), timed (within ``cap`` too:
    ``MotionOptions.speed_cap``)."""
    t0 = time.perf_counter()
    try:
        return _checked_timed_path(W, checker, resolution, v, a, dt, arm, info, cap)
    finally:
        info["timing_time"] = time.perf_counter() - t0 - info.get("verify_time", 0.0)


class _Unverified(Exception):
    """The found path is invalid between the search's motion checks (a ``resolution`` coarser than
    :data:`~pnskit.plan.validity.MOTION_RESOLUTION`): reported as :attr:`PlanStatus.COLLISION`."""


def _verified_polyline(W: np.ndarray, checker: ValidityChecker, resolution: float) -> np.ndarray:
    """``W`` if its segments are valid every MOTION_RESOLUTION / 2 (checked only where the search's own
    ``resolution`` was coarser: at ≤ MOTION_RESOLUTION the search's motion validator checked them); else
    :class:`_Unverified` naming the first invalid sample."""
    if resolution <= MOTION_RESOLUTION:
        return W
    fast = compiled_validity(checker)
    for i in range(len(W) - 1):
        m = max(2, int(math.ceil(np.linalg.norm(W[i + 1] - W[i]) / (MOTION_RESOLUTION / 2))) + 1)
        S = W[i] + np.linspace(0.0, 1.0, m)[:, None] * (W[i + 1] - W[i])
        why = [r for r in (fast or checker).reasons(S, floor=1.0) if r is not None]
        if why:
            raise _Unverified(f"segment {i} of the path found is invalid between the motion checks of resolution "
                              f"{resolution:g} rad ({why[0]}); lower MotionOptions.resolution "
                              f"(default {MOTION_RESOLUTION:g})")
    return W


def _checked_timed_path(W: np.ndarray, checker: ValidityChecker, resolution: float, v: np.ndarray, a: np.ndarray,
                        dt: float, arm: Arm, info: dict, cap: Callable[[np.ndarray], np.ndarray] | None = None
                        ) -> Timed:
    W = _verified_polyline(_dedupe(W), checker, resolution)
    P = W
    step = min(resolution, MOTION_RESOLUTION) / 2  # a coarse search does not coarsen the spline's verification
    for round_ in range(MAX_REFINEMENTS + 1):
        s = _chord(P)
        if len(P) == 2:
            break  # a straight segment (verified above): its spline is the segment itself
        S = _spline_samples(s, P, step)
        t0 = time.perf_counter()
        fast = compiled_validity(checker)  # coal decides every pair near contact (sphere_model.NEAR)
        bad = [i for i, r in enumerate((fast or checker).reasons(S, floor=1.0)) if r is not None]
        info["verify_time"] = info.get("verify_time", 0.0) + time.perf_counter() - t0
        info["verified_samples"] = info.get("verified_samples", 0) + len(S)
        if not bad:
            info["spline_refinements"] = round_
            break
        P = _subdivide(P, s, np.linspace(s[0], s[-1], len(S))[bad])
    else:
        info["spline_refinements"] = "fallback: stop at each waypoint"
        return _stop_at_waypoints(_dedupe(W), v, a, dt, arm, cap)
    try:
        return time_optimal(_chord(P), P, v, a, dt, arm.lower, arm.upper, velocity_cap=cap)
    except TimingError:
        info["spline_refinements"] = "fallback: stop at each waypoint (timing failed)"
        return _stop_at_waypoints(_dedupe(W), v, a, dt, arm, cap)


def _dedupe(W: np.ndarray) -> np.ndarray:
    keep = [0] + [i for i in range(1, len(W)) if np.linalg.norm(W[i] - W[i - 1]) > 1e-12]
    return W[keep] if len(keep) >= 2 else np.vstack([W[0], W[-1]])


def _subdivide(P: np.ndarray, s: np.ndarray, s_bad: np.ndarray) -> np.ndarray:
    """Insert the midpoints of the polyline segments that hold (or neighbour) an invalid spline sample."""
    held = np.clip(np.searchsorted(s, s_bad) - 1, 0, len(P) - 2)
    around = np.concatenate([held - 1, held, held + 1])
    seg = set(around[(around >= 0) & (around < len(P) - 1)].tolist())
    out = [P[0]]
    for i in range(len(P) - 1):
        if i in seg:
            out.append(0.5 * (P[i] + P[i + 1]))
        out.append(P[i + 1])
    return np.array(out)


def _stop_at_waypoints(W: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float, arm: Arm,
                       cap: Callable[[np.ndarray], np.ndarray] | None = None) -> Timed:
    """Each straight segment timed on its own from rest to rest (within ``cap`` too), concatenated (exactly the
    polyline)."""
    return _concatenated([_segment(W[i], W[i + 1], v, a, dt, arm, cap) for i in range(len(W) - 1)])


def _concatenated(parts: list[Timed]) -> Timed:
    """Rest-to-rest timings one after the other (the rest sample joining two once; s offset by each span)."""
    t, s, q, qd, qdd = [], [], [], [], []
    offset_t, offset_s = 0.0, 0.0
    for k, p in enumerate(parts):
        sl = slice(0 if k == 0 else 1, None)
        t.append(p.t[sl] + offset_t)
        s.append(p.s[sl] - p.s[0] + offset_s)
        q.append(p.q[sl])
        qd.append(p.qdot[sl])
        qdd.append(p.qddot[sl])
        offset_t += p.t[-1]
        offset_s += p.s[-1] - p.s[0]
    T = np.concatenate(t)
    return Timed(T, np.concatenate(s), np.vstack(q), np.vstack(qd), np.vstack(qdd), float(T[-1]),
                 min(p.factor for p in parts), (max(p.ratios[0] for p in parts), max(p.ratios[1] for p in parts)))


def _kinematics(checker: ValidityChecker, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``(J (N, 6, n), p (N, 3), R (N, 3, 3), min σ_min/σ_max)`` of the task frame at the samples, one compiled
    pass (:func:`~pnskit.kernel.ratio_bound.min_ratio_kinematics`: the SVD's minimum, as
    :meth:`ValidityChecker.min_ratio`; the SVD at every 32nd sample and where its sharp test cannot exclude one)."""
    from ..kernel.ratio_bound import min_ratio_kinematics

    Q = np.ascontiguousarray(Q, dtype=float)
    N, n = Q.shape
    J, P, R = np.empty((N, 6, n)), np.empty((N, 3)), np.empty((N, 3, 3))
    ratio = float(min_ratio_kinematics(Q, checker.kernel.chain, 32, J, P, R)) if N else math.inf
    return J, P, R, ratio


def _finish(arm: Arm, checker: ValidityChecker, timed: Timed, fraction: float, reason: str, message: str,
            info: dict, started: float, dt: float, waypoints: np.ndarray,
            status: PlanStatus = PlanStatus.PLANNED) -> Trajectory:
    J, P, R, min_ratio = _kinematics(checker, timed.q)
    info.update({"duration": timed.duration, "timing_factor": timed.factor, "timing_method": timed.method,
                 "speed_ratio": timed.ratios[0],
                 "acceleration_ratio": timed.ratios[1], "min_ratio": min_ratio,
                 "waypoint_q": waypoints.tolist(), "planning_time": time.perf_counter() - started, "dt": dt})
    traj = Trajectory(timed.t, timed.q, timed.qdot, timed.qddot, timed.s, P, R, fraction=fraction, status=status,
                      reason=reason,
                      message=message, joint_names=arm.joint_names, frame=checker.frame,
                      obstacles=checker.obstacles, info=info)
    return traj.bind(arm, jacobians=J)


def _failure(arm: Arm, q: np.ndarray, checker: ValidityChecker, status: PlanStatus, reason: str, message: str,
             info: dict, started: float) -> Trajectory:
    timed = Timed.at_rest(q)
    return _finish(arm, checker, timed, 0.0, reason, message, info, started, 0.0, q[None, :], status)
