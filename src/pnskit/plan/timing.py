"""Time-optimal parametrisation of a geometric joint path under the speed and acceleration limits.

A path ``q(s)``, ``s ∈ [s₀, s₁]``, is a cubic spline through given samples (what TOPP-RA's
``SplineInterpolator`` builds). TOPP-RA (Pham & Pham 2018) finds the fastest ``s(t)`` from rest
to rest with, at its grid points,

    |q'(s) ṡ| ≤ f · v,     |q'(s) s̈ + q''(s) ṡ²| ≤ f · a,

with ``s̈`` constant between grid points (``ParametrizeConstAccel``: ṡ² is linear in s there,
Δt = 2 Δs / (ṡᵢ + ṡᵢ₊₁)). The grid (:func:`knot_grid`) holds every knot of the spline and
at least :data:`MIN_PER_KNOT` steps in each knot interval: q'' of a cubic spline turns fastest
on short knot intervals, and a uniform grid of 200 steps had put one step on such an interval
(on a 14-knot path the envelope then failed until f had fallen to 0.79: 2.25 × the
rest-to-rest bound instead of 1.95 ×). Its two passes (the controllable sets backward, the
greedy step forward) run compiled (:class:`ToppSolver`,
:func:`~pnskit.kernel.speed_passes.reachability_into`; the ``toppra`` package's ``TOPPRA``, the
reference, gives the same ṡ to ~10⁻⁷). The constraints hold at the grid points only, so the
joint acceleration between them, and the sampled trajectory at the control period ``dt``, can
exceed the limits slightly. :func:`time_optimal` therefore samples the result at ``dt`` and
*verifies* the envelope by finite differences of the sampled positions (the arm at rest before
the first and after the last sample) and on the velocities and accelerations it reports with them,

    |Δq/dt| ≤ v,   |Δ²q/dt²| ≤ a,   |q̇| ≤ v,   |q̈| ≤ a,   lower ≤ q ≤ upper,

starting from the safety factor ``f = 0.99``; while a check fails the grid is doubled (at most
:data:`GRID_REFINEMENTS` times: the excess lies between grid points), then f lowered
(each retry: ``f ← f · min(0.95, 0.99 / worst ratio)``), at most ``attempts`` timings in all.
The samples at the path's ends are its end knots bit for bit (the spline evaluated there is off by
a few ulp: a goal missed by 2·10⁻¹⁶), and samples within 10⁻⁹ of a limit are put on it.

:func:`time_path` never discards a path for its timing: where TOPP-RA fails it is retried on a
grid four times as fine, then the *same* spline is timed by :func:`conservative` (where that
spline overshoots a joint limit between samples on it, the shape-preserving PCHIP interpolant of
the samples instead, which stays between consecutive samples) — one
trapezoidal profile of s (rest to rest, all joints together) with

    ṡ ≤ V = minᵢ min(vᵢ / m₁ᵢ, √(aᵢ / (2 m₂ᵢ))),   |s̈| ≤ A = minᵢ aᵢ / (2 m₁ᵢ),

m₁ᵢ = max |qᵢ'(s)|, m₂ᵢ = max |qᵢ''(s)| over the path (q'' of a cubic spline is piecewise
linear: its maximum is at the knots; q' is sampled at 16 points per knot interval and the
knots, plus 2 %), so that |q̇ᵢ| ≤ m₁ᵢ V ≤ vᵢ and |q̈ᵢ| ≤ m₁ᵢ A + m₂ᵢ V² ≤ aᵢ; verified by the
same finite differences (V, A × 0.9 while a check fails). Slower than time-optimal, never
infeasible for a path inside the limits.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import numpy as np

from ..errors import InputError, SolverError
from ..kernel.speed_passes import reachability_into, speed_passes_into, velocity_curve_into
from ._extras import import_toppra

__all__ = ["Timed", "ToppSolver", "TOPP_SOLVERS", "time_optimal", "spline_values",
           "knot_grid", "rest_to_rest_bound", "rest_to_rest_times", "estimate_duration",
           "conservative", "time_path", "envelope_ratios", "TimingError", "DEFAULT_SAFETY", "GRID_POINTS",
           "MIN_PER_KNOT", "GRID_REFINEMENTS", "MAX_SAMPLES"]

#: First safety factor f on the limits (module doc).
DEFAULT_SAFETY = 0.99
#: TOPP-RA grid intervals (at least; :func:`knot_grid`), and the fewest in one knot interval.
GRID_POINTS = 200
MIN_PER_KNOT = 8
#: Grid doublings tried on an envelope failure before the safety factor is lowered.
GRID_REFINEMENTS = 2
#: The most samples a timed path may have (33 min at 1 kHz): a timing that needs more (tiny speed
#: scales, a huge rate) is refused before its arrays are built, which would not fit in memory.
MAX_SAMPLES = 2_000_000


class TimingError(SolverError):
    """TOPP-RA found no parametrisation, none passed the envelope within the attempts, or the timed
    path would have more than :data:`MAX_SAMPLES` samples (a :class:`~pnskit.errors.SolverError`,
    so also a ``RuntimeError``)."""


def _sample_count(T: float, dt: float) -> int:
    """The control periods in [0, T] (samples at k·dt, k = 0 … n); TimingError past :data:`MAX_SAMPLES`."""
    n = math.ceil(T / dt - 1e-9) if math.isfinite(T / dt) else math.inf
    if not n < MAX_SAMPLES:
        raise TimingError(f"the timed path lasts {T:.6g} s: {n} samples at dt = {dt:g} s, more than "
                          f"{MAX_SAMPLES}; raise the velocity/acceleration scales or lower the rate")
    return int(n)


@dataclass(frozen=True)
class Timed:
    """A path sampled in time at the control period.

    Attributes:
        t: (N,) times k·dt [s]; q, qdot, qddot: (N, n) positions and their analytic derivatives
            (q̇ = q' ṡ, q̈ = q' s̈ + q'' ṡ²) [rad, rad/s, rad/s²]; s: (N,) path parameter.
        duration: the parametrisation's end time [s] (≤ t[-1] < duration + dt).
        factor: the safety factor f that passed the envelope.
        ratios: worst ``|Δq/dt|/v``, ``|Δ²q/dt²|/a`` over the samples.
    """

    t: np.ndarray
    s: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    duration: float
    factor: float
    ratios: tuple[float, float]
    method: str = "toppra"

    @classmethod
    def at_rest(cls, q: np.ndarray, s: float = 0.0) -> Timed:
        """One sample, at rest at ``q`` (n,) [rad | m], path parameter ``s``: what a plan that does not
        move is (start equals goal, or a failure that keeps its start)."""
        q = np.asarray(q, dtype=float).reshape(1, -1).copy()
        z = np.zeros_like(q)
        return cls(np.zeros(1), np.array([float(s)]), q, z, z.copy(), 0.0, 1.0, (0.0, 0.0), method="at rest")


def envelope_ratios(q: np.ndarray, dt: float, velocity: np.ndarray, acceleration: np.ndarray,
                    qdot: np.ndarray | None = None, qddot: np.ndarray | None = None) -> tuple[float, float]:
    """Worst ``|Δq/dt|/v`` and ``|Δ²q/dt²|/a`` of sampled positions ``q`` (N, n), at rest before and after;
    with ``qdot`` and ``qddot`` (N, n) also their own worst ``|q̇|/v`` and ``|q̈|/a``, and ``|Δq̇/dt|/a``: the
    samples a trajectory reports are commands too (between TOPP-RA's grid points its q̈ can pass the limit
    where the differences of q do not: 1.0012 × a measured on a plan_path line; a controller commanding its
    q̇ samples accelerates by their differences: 1.00063 × a on a Panda plan_path line)."""
    padded = np.vstack([q[:1], q, q[-1:]])
    v = np.abs(np.diff(padded, axis=0)) / dt
    a = np.abs(np.diff(padded, 2, axis=0)) / (dt * dt)
    with np.errstate(divide="ignore", invalid="ignore"):
        rv = np.where(np.isfinite(velocity), v / velocity, 0.0).max(initial=0.0)
        ra = np.where(np.isfinite(acceleration), a / acceleration, 0.0).max(initial=0.0)
        if qdot is not None:
            rv = max(rv, np.where(np.isfinite(velocity), np.abs(qdot) / velocity, 0.0).max(initial=0.0))
            dv = np.abs(np.diff(qdot, axis=0)) / dt
            ra = max(ra, np.where(np.isfinite(acceleration), dv / acceleration, 0.0).max(initial=0.0))
        if qddot is not None:
            ra = max(ra, np.where(np.isfinite(acceleration), np.abs(qddot) / acceleration, 0.0).max(initial=0.0))
    return float(rv), float(ra)


def _limits(velocity, acceleration) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    if not (np.isfinite(v).all() and np.isfinite(a).all() and (v > 0).all() and (a > 0).all()):
        raise InputError(f"the speed and acceleration limits must be finite and > 0, got {v!r}, {a!r}")
    return v, a


def rest_to_rest_times(dq, velocity, acceleration) -> np.ndarray:
    """(n,) Tᵢ [s]: joint i's fastest rest-to-rest time over dᵢ = |Δqᵢ| under |q̇ᵢ| ≤ vᵢ, |q̈ᵢ| ≤ aᵢ
    (bang-bang): Tᵢ = 2 √(dᵢ/aᵢ) when dᵢ < vᵢ²/aᵢ (a triangle), dᵢ/vᵢ + vᵢ/aᵢ otherwise (a trapezoid)."""
    v, a = _limits(velocity, acceleration)
    d = np.abs(np.asarray(dq, dtype=float))
    if d.shape != v.shape or not np.isfinite(d).all():
        raise InputError(f"dq must be finite with the limits' shape {v.shape}, got {d!r}")
    return np.where(d < v * v / a, 2.0 * np.sqrt(d / a), d / v + v / a)


def rest_to_rest_bound(dq, velocity, acceleration) -> float:
    """maxᵢ Tᵢ of :func:`rest_to_rest_times` [s]: no motion between two configurations at rest is
    faster, whatever its path."""
    return float(rest_to_rest_times(dq, velocity, acceleration).max(initial=0.0))


def estimate_duration(s: np.ndarray, Q: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray,
                      n: int = 64) -> float:
    """The time-optimal rest-to-rest duration [s] of the not-a-knot spline through ``(s, Q)``, estimated
    without TOPP-RA: a ranking of candidate paths, never a timing (within 1.5 % of TOPP-RA's on the
    crossing pairs' paths at the default ``n``, ~1 ms against TOPP-RA's ~20 ms; slower where the path
    turns within a few grid steps — a random 14-knot path: +20 % at n = 64, within 1 % at n = 1024).

    With x = ṡ², u = s̈ at the points sₖ of :func:`knot_grid` (``n`` steps), p = q'(sₖ), c = q''(sₖ):
    |pᵢ u + cᵢ x| ≤ aᵢ gives u ∈ [βᵢ x − hᵢ, βᵢ x + hᵢ] with βᵢ = −cᵢ/pᵢ, hᵢ = aᵢ/|pᵢ|; these
    intervals meet iff (βᵢ − βⱼ) x ≤ hᵢ + hⱼ for all i, j, which with |pᵢ| √x ≤ vᵢ bounds x by the
    maximum velocity curve. A forward pass xₖ₊₁ = min(MVC, xₖ + 2 Δs u_max(xₖ)) from rest and a
    backward one xₖ = min(xₖ, xₖ₊₁ − 2 Δs u_min(xₖ₊₁)) to rest (explicit Euler in s), then
    T = Σ 2 Δs / (√xₖ + √xₖ₊₁)."""
    from scipy.interpolate import CubicSpline

    v, a = _limits(velocity, acceleration)
    s = np.asarray(s, dtype=float)
    if len(s) < 2 or np.any(np.diff(s) <= 0):
        raise InputError("the path parameter must have ≥ 2 strictly increasing samples")
    Q = np.asarray(Q, dtype=float)
    if not (np.isfinite(s).all() and np.isfinite(Q).all()):
        raise InputError("the path's samples must be finite")
    spline = CubicSpline(s, Q, bc_type="not-a-knot")
    g = knot_grid(s, n)
    _, p, c = spline_values(spline, g)
    # |q'ᵢ| floored at 1e-12 (q'ᵢ = 0: the limit of the bound is |cᵢ| x ≤ aᵢ), β, h and the curve, compiled
    # (:func:`~pnskit.kernel.speed_passes.velocity_curve_into`)
    mvc, half, beta = np.empty(len(g)), np.empty(p.shape), np.empty(p.shape)
    velocity_curve_into(np.ascontiguousarray(p), np.ascontiguousarray(c), np.ascontiguousarray(v),
                        np.ascontiguousarray(a), mvc, half, beta)
    ds = np.diff(g)
    x = np.zeros(len(g))
    # the two passes, compiled (:func:`~pnskit.kernel.speed_passes.speed_passes_into`)
    speed_passes_into(mvc, half, beta, ds, x)
    r = np.sqrt(x)
    rsum = r[:-1] + r[1:]
    if np.any(rsum <= 0):
        return math.inf  # a stretch the estimate cannot cross (TOPP-RA would fail there too)
    return float(np.sum(2.0 * ds / rsum))


def _sample(path, gridpoints: np.ndarray, sd: np.ndarray, dt: float):
    """Samples at k·dt of the const-acceleration parametrisation (module doc), vectorised."""
    ds = np.diff(gridpoints)
    vsum = sd[:-1] + sd[1:]
    if np.any(vsum <= 0):
        raise TimingError("TOPP-RA returned a zero path speed inside the path")
    ts = np.concatenate([[0.0], np.cumsum(2.0 * ds / vsum)])
    us = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
    T = float(ts[-1])
    n = _sample_count(T, dt)
    t = np.arange(n + 1) * dt
    tc = np.minimum(t, T)
    i = np.clip(np.searchsorted(ts, tc, side="right") - 1, 0, len(us) - 1)
    tau = tc - ts[i]
    s = np.minimum(gridpoints[i] + sd[i] * tau + 0.5 * us[i] * tau * tau, gridpoints[-1])
    sdot = np.maximum(sd[i] + us[i] * tau, 0.0)
    sddot = np.where(t <= T, us[i], 0.0)
    sdot = np.where(t <= T, sdot, 0.0)
    q, d1, d2 = spline_values(path, s)
    qdot = d1 * sdot[:, None]
    qddot = d2 * (sdot * sdot)[:, None] + d1 * sddot[:, None]
    return t, s, q, qdot, qddot, T


def spline_values(path, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``path(s)``, ``path(s, 1)``, ``path(s, 2)``: for a piecewise cubic of scipy's layout (CubicSpline)
    in one compiled pass with scipy's arithmetic
    (:func:`~pnskit.kernel.spline_eval.cubic_values_into`: the same values bit for bit), else three calls."""
    from scipy.interpolate import PPoly

    c = getattr(path, "c", None)
    if isinstance(path, PPoly) and c is not None and c.ndim == 3 and c.shape[0] == 4 and c.dtype == np.float64 \
            and path.extrapolate is True:
        from ..kernel.spline_eval import cubic_values_into

        S = np.ascontiguousarray(s, dtype=float)
        n = c.shape[2]
        q, d1, d2 = np.empty((len(S), n)), np.empty((len(S), n)), np.empty((len(S), n))
        cubic_values_into(np.ascontiguousarray(c), np.ascontiguousarray(path.x, dtype=float), S, q, d1, d2)
        return q, d1, d2
    return path(s), path(s, 1), path(s, 2)


def knot_grid(s: np.ndarray, n: int) -> np.ndarray:
    """TOPP-RA's grid on [s₀, s_K]: every knot sᵢ, and each knot interval cut into
    max(:data:`MIN_PER_KNOT`, ⌈n Δsᵢ / (s_K − s₀)⌉) equal steps (about ``n`` in all, never fewer
    than :data:`MIN_PER_KNOT` on a short interval, where the spline's q'' changes fastest)."""
    span = float(s[-1] - s[0])
    steps = np.array([max(MIN_PER_KNOT, int(math.ceil(n * (s[j + 1] - s[j]) / span))) for j in range(len(s) - 1)])
    # each interval's np.linspace(s_j, s_j+1, m + 1)[:-1] at once, with linspace's arithmetic (k · Δ/m + s_j)
    j = np.repeat(np.arange(len(s) - 1), steps)
    k = np.arange(len(j)) - np.repeat(np.cumsum(steps) - steps, steps)
    step = (s[1:] - s[:-1]) / steps
    return np.concatenate([k.astype(float) * step[j] + s[:-1][j], s[-1:]])


class ToppSolver(str, Enum):
    """Who solves TOPP-RA's passes in :func:`time_optimal` (a string of the same value is accepted too)."""

    #: :func:`~pnskit.kernel.speed_passes.reachability_into`: both passes in one compiled call (~0.1 ms
    #: on 200 grid points, where toppra's Python loop over the grid takes ~8 ms).
    COMPILED = "compiled"
    #: ``toppra.algorithm.TOPPRA`` with its joint speed and acceleration constraints (the reference).
    TOPPRA = "toppra"


#: The values of :class:`ToppSolver`.
TOPP_SOLVERS: tuple[str, ...] = tuple(x.value for x in ToppSolver)


def _reachability(d1: np.ndarray, d2: np.ndarray, vl: np.ndarray, al: np.ndarray,
                  gridpoints: np.ndarray) -> np.ndarray | None:
    """ṡ at the grid points by the compiled TOPP-RA (:class:`ToppSolver`), or None where it finds no
    parametrisation; ``d1``, ``d2``: q', q'' at the grid points, ``vl`` (n,) or (grid points, n) and ``al``
    (n,) > 0 the limits.

    The speed bound on x = ṡ² is minⱼ (vⱼ/|q'ⱼ|)² where q'ⱼ ≠ 0 (toppra's ``JointVelocityConstraint``)."""
    ap = np.abs(d1)
    with np.errstate(divide="ignore", over="ignore"):
        xmax = np.where(ap > 0.0, (vl / np.where(ap > 0.0, ap, 1.0)) ** 2, np.inf).min(axis=1)
    K = np.empty((len(gridpoints), 2))
    x = np.empty(len(gridpoints))
    if reachability_into(d1, d2, np.ascontiguousarray(al), np.ascontiguousarray(xmax), np.diff(gridpoints), K, x):
        return None
    return np.sqrt(np.maximum(x, 0.0))


def _grid_caps(velocity_cap: Callable[[np.ndarray], np.ndarray], qg: np.ndarray, n: int) -> np.ndarray:
    """``velocity_cap`` at the grid points' configurations, checked: (G, n), positive or ``inf``."""
    caps = np.asarray(velocity_cap(np.ascontiguousarray(qg)), dtype=float)
    if caps.shape != (len(qg), n) or np.isnan(caps).any() or (caps <= 0.0).any():
        raise InputError(f"velocity_cap must return ({len(qg)}, {n}) positive speeds (inf: none), got shape "
                         f"{caps.shape}")
    return caps


#: TOPP-RA's constraint objects by their limits (:func:`_constraints`), at most :data:`_CONSTRAINTS_KEPT`.
_CONSTRAINTS: dict[bytes, list] = {}
_CONSTRAINTS_KEPT = 64


def _constraints(vl: np.ndarray, al: np.ndarray) -> list:
    """TOPP-RA's joint speed and acceleration constraints (|q̇| ≤ vl, |q̈| ≤ al, interpolation scheme), built
    once per pair of limits: they hold their limits only (their parameters come from the path at each
    use), and building one formats every limit into a string (~1 ms a timing)."""
    import toppra.constraint as constraint

    key = vl.tobytes() + al.tobytes()
    found = _CONSTRAINTS.get(key)
    if found is None:
        found = [constraint.JointVelocityConstraint(np.column_stack([-vl, vl])),
                 constraint.JointAccelerationConstraint(
                     np.column_stack([-al, al]), discretization_scheme=constraint.DiscretizationType.Interpolation)]
        if len(_CONSTRAINTS) >= _CONSTRAINTS_KEPT:
            _CONSTRAINTS.pop(next(iter(_CONSTRAINTS)))  # the oldest
        _CONSTRAINTS[key] = found
    return found


def time_optimal(s: np.ndarray, Q: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray, dt: float,
                 lower: np.ndarray | None = None, upper: np.ndarray | None = None, *,
                 safety: float = DEFAULT_SAFETY, attempts: int = 8, grid_step: float | None = None,
                 bc_type: str = "not-a-knot", solver: ToppSolver | str = ToppSolver.COMPILED,
                 velocity_cap: Callable[[np.ndarray], np.ndarray] | None = None) -> Timed:
    """Fastest rest-to-rest timing of the spline through ``(s, Q)`` (module doc).

    Args:
        s: (K,) strictly increasing path parameter; Q: (K, n) joint samples.
        velocity, acceleration: (n,) limits v, a (> 0; ``inf`` for none).
        dt: control period [s] at which the result is sampled and verified.
        lower, upper: (n,) joint limits the samples must respect (optional).
        safety: first factor f; attempts: re-timings allowed.
        grid_step: TOPP-RA grid spacing in s (default: (s₁ − s₀)/max(200, 2K)), refined at the knots
            (:func:`knot_grid`).
        solver: :class:`ToppSolver` — the compiled passes (default) or the ``toppra`` package's
            ``TOPPRA`` (the reference: the same ṡ to ~10⁻⁷ relative, tests).
        velocity_cap: ``Q (G, n) -> (G, n)`` speed limits [rad/s | m/s] that depend on the configuration
            (``inf``: none), applied with v at TOPP-RA's grid points, f times as v (e.g.
            :meth:`SafetySphere.joint_speed_caps <pnskit.avoidance.SafetySphere.joint_speed_caps>`: the
            avoiding controller's speed cap near the map); compiled solver only. Not verified on the samples
            (v and a are): between grid points the timing can exceed it by what the grid misses.

    Raises:
        TimingError: TOPP-RA failed, or no factor passed the envelope (the message has the ratios).
    """
    s = np.asarray(s, dtype=float)
    Q = np.asarray(Q, dtype=float)
    if len(s) < 2 or np.any(np.diff(s) <= 0):
        raise InputError("the path parameter must have ≥ 2 strictly increasing samples")
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be a positive number of seconds, got {dt!r}")
    if solver not in TOPP_SOLVERS:
        raise InputError(f"unknown solver {solver!r}; valid: {', '.join(TOPP_SOLVERS)}")
    compiled = ToppSolver(solver) == ToppSolver.COMPILED
    if velocity_cap is not None and not compiled:
        raise InputError("velocity_cap needs the compiled solver (ToppSolver.COMPILED)")
    if compiled:
        from scipy.interpolate import CubicSpline

        # what toppra's SplineInterpolator builds
        path = CubicSpline(s, Q, bc_type=bc_type)
    else:
        import_toppra()  # without matplotlib.pyplot (_extras)
        import toppra as ta
        import toppra.algorithm as algo

        path = ta.SplineInterpolator(s, Q, bc_type=bc_type)
    span = s[-1] - s[0]
    n_grid = int(max(GRID_POINTS, 2 * len(s))) if grid_step is None else int(math.ceil(span / grid_step))
    gridpoints = knot_grid(s, n_grid)
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    big = 1e6  # toppra needs finite bounds; "no limit" becomes a bound never reached
    factor = float(safety)
    last = (math.inf, math.inf)
    refined = 0
    derivatives = None
    caps = None
    for _ in range(max(1, attempts)):
        vl = np.where(np.isfinite(v), v * factor, big)
        al = np.where(np.isfinite(a), a * factor, big)
        if compiled:
            if derivatives is None or len(derivatives[0]) != len(gridpoints):  # per grid
                qg, d1g, d2g = spline_values(path, gridpoints)
                derivatives = (np.ascontiguousarray(d1g), np.ascontiguousarray(d2g))
                caps = None if velocity_cap is None else _grid_caps(velocity_cap, qg, len(v))
            vg = vl if caps is None else np.minimum(vl, np.where(np.isfinite(caps), caps * factor, big))
            sd = _reachability(*derivatives, vg, al, gridpoints)
        else:
            inst = algo.TOPPRA(_constraints(vl, al), path, gridpoints=gridpoints, parametrizer="ParametrizeConstAccel")
            _, sd, _, _ = inst.compute_parameterization(0.0, 0.0, return_data=True)
        if sd is None or not np.isfinite(sd).all():
            raise TimingError("TOPP-RA found no feasible parametrisation of the path")
        t, ss, q, qdot, qddot, T = _sample(path, gridpoints, np.maximum(sd, 0.0), dt)
        inside = _pinned(q, ss, s, Q, lower, upper)
        ratios = envelope_ratios(q, dt, v, a, qdot, qddot)
        if ratios[0] <= 1.0 and ratios[1] <= 1.0 and inside:
            return Timed(t, ss, q, qdot, qddot, T, factor, ratios)
        if not inside:
            raise TimingError("the timed path leaves the joint limits (the geometric path does)")
        last = ratios
        if refined < GRID_REFINEMENTS:  # the excess lies between grid points: a finer grid first
            refined += 1
            n_grid *= 2
            gridpoints = knot_grid(s, n_grid)
        else:
            factor *= min(0.95, 0.99 / max(ratios))
    raise TimingError(f"no timing passed the envelope after {attempts} attempts "
                      f"(worst |q̇|/v = {last[0]:.4f}, |q̈|/a = {last[1]:.4f})")


def conservative(s: np.ndarray, Q: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray, dt: float,
                 lower: np.ndarray | None = None, upper: np.ndarray | None = None, *,
                 bc_type: str = "not-a-knot", attempts: int = 8, shape_preserving: bool = False) -> Timed:
    """The spline through ``(s, Q)`` timed by one trapezoidal profile of s (module doc); same arguments
    as :func:`time_optimal`. ``shape_preserving``: the piecewise-cubic Hermite interpolant (PCHIP)
    instead, which stays between consecutive samples (so inside the limits where they are), C¹ with
    q'' piecewise linear (its one-sided values at the knots bound it). Raises :class:`TimingError`
    only if the interpolant leaves the joint limits."""
    from scipy.interpolate import CubicSpline, PchipInterpolator

    s = np.asarray(s, dtype=float)
    Q = np.asarray(Q, dtype=float)
    if len(s) < 2 or np.any(np.diff(s) <= 0):
        raise InputError("the path parameter must have ≥ 2 strictly increasing samples")
    path = PchipInterpolator(s, Q, axis=0) if shape_preserving else CubicSpline(s, Q, bc_type=bc_type)
    x = np.union1d(s, np.linspace(s[0], s[-1], 16 * (len(s) - 1) + 1))
    m1 = 1.02 * np.abs(path(x, 1)).max(axis=0)
    h = 1e-9 * np.diff(s).min()  # both sides of each knot (PCHIP's q'' jumps there)
    knots = np.clip(np.concatenate([s + h, s - h]), s[0], s[-1])
    m2 = 1.02 * np.abs(path(np.union1d(x, knots), 2)).max(axis=0)
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        V = float(np.min(np.where(m1 > 0, v / m1, np.inf)))
        V = min(V, float(np.min(np.where(m2 > 0, np.sqrt(a / (2.0 * m2)), np.inf))))
        A = float(np.min(np.where(m1 > 0, a / (2.0 * m1), np.inf)))
    if not (math.isfinite(V) and math.isfinite(A) and V > 0 and A > 0):
        raise TimingError("the path has no extent or the limits are not finite and positive")
    L = float(s[-1] - s[0])
    for _ in range(max(1, attempts)):
        t, ss, sd, sdd, T = _trapezoid(L, V, A, dt)
        ss = s[0] + ss
        q = path(ss)
        d1 = path(ss, 1)
        qdot = d1 * sd[:, None]
        qddot = path(ss, 2) * (sd * sd)[:, None] + d1 * sdd[:, None]
        if not _pinned(q, ss, s, Q, lower, upper):
            raise TimingError("the timed path leaves the joint limits (the geometric path does)")
        ratios = envelope_ratios(q, dt, v, a, qdot, qddot)
        if ratios[0] <= 1.0 and ratios[1] <= 1.0:
            return Timed(t, ss, q, qdot, qddot, T, 1.0, ratios,
                         method="conservative (pchip)" if shape_preserving else "conservative")
        V, A = 0.9 * V, 0.9 * A
    raise TimingError(f"no conservative timing passed the envelope after {attempts} attempts")


def _pinned(q: np.ndarray, ss: np.ndarray, s: np.ndarray, Q: np.ndarray, lower: np.ndarray | None,
            upper: np.ndarray | None) -> bool:
    """Make the samples ``q`` (N, n) at path parameters ``ss`` meet the path's ends and limits exactly, in place:
    the first and last rows and those at ``s[0]`` / ``s[-1]`` become ``Q[0]`` / ``Q[-1]`` (the spline evaluated
    there differs from its end knots by rounding, a few ulp; the last sample, at ⌈T/dt − 10⁻⁹⌉·dt, may fall a
    rounding short of T and of ``s[-1]``, which ``ss[-1]`` then becomes), and, with limits given, rows within
    1e-9 of a limit are put on it. Returns False where a row leaves the limits by more (the geometric path does)."""
    ss[-1] = s[-1]
    q[ss <= s[0]] = Q[0]
    q[ss >= s[-1]] = Q[-1]
    q[0] = Q[0]
    if lower is None or upper is None:
        return True
    if not ((q >= lower - 1e-9) & (q <= upper + 1e-9)).all():
        return False
    np.clip(q, lower, upper, out=q)
    return True


def _trapezoid(L: float, V: float, A: float, dt: float):
    """Rest-to-rest s(t) over [0, L] with ṡ ≤ V, |s̈| ≤ A, sampled at k·dt (held at L after T)."""
    ta = V / A
    if A * ta * ta >= L:  # no cruise: a triangle
        ta = math.sqrt(L / A)
        V = A * ta
        tc = 0.0
    else:
        tc = (L - A * ta * ta) / V
    T = 2 * ta + tc
    n = _sample_count(T, dt)
    t = np.arange(n + 1) * dt
    tt = np.minimum(t, T)
    up, cruise = tt < ta, (tt >= ta) & (tt < ta + tc)
    td = np.maximum(T - tt, 0.0)
    ss = np.where(up, 0.5 * A * tt * tt, np.where(cruise, 0.5 * A * ta * ta + V * (tt - ta), L - 0.5 * A * td * td))
    sd = np.where(up, A * tt, np.where(cruise, V, A * td))
    sdd = np.where(up, A, np.where(cruise, 0.0, -A))
    sdd = np.where(t <= T, sdd, 0.0)
    return t, np.minimum(ss, L), sd, sdd, T


def time_path(s: np.ndarray, Q: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray, dt: float,
                  lower: np.ndarray | None = None, upper: np.ndarray | None = None, *,
                  solver: ToppSolver | str = ToppSolver.COMPILED,
                  velocity_cap: Callable[[np.ndarray], np.ndarray] | None = None) -> Timed:
    """:func:`time_optimal` (by ``solver``), retried on a grid four times as fine, then :func:`conservative`
    of the same spline, then of the shape-preserving interpolant (module doc); ``Timed.method`` says which.
    Raises :class:`TimingError` only if even that leaves the joint limits (samples outside them).

    ``velocity_cap``: as :func:`time_optimal`'s (compiled solver only). The conservative fallbacks take
    its smallest value over the samples ``Q`` as a constant limit of each joint (one speed for the whole
    path: slower, inside the cap wherever the samples are)."""
    grid = (float(s[-1]) - float(s[0])) / (4 * max(GRID_POINTS, 2 * len(s)))
    for step in (None, grid):
        try:
            out = time_optimal(s, Q, velocity, acceleration, dt, lower, upper, grid_step=step, solver=solver,
                               velocity_cap=velocity_cap)
            return out if step is None else Timed(**{**out.__dict__, "method": "toppra (fine grid)"})
        except TimingError:
            continue
    v = np.asarray(velocity, dtype=float)
    if velocity_cap is not None:
        caps = _grid_caps(velocity_cap, np.asarray(Q, dtype=float), len(v))
        v = np.minimum(v, caps.min(axis=0))
    try:
        return conservative(s, Q, v, acceleration, dt, lower, upper)
    except TimingError:  # the spline overshoots a limit between samples that touch it
        return conservative(s, Q, v, acceleration, dt, lower, upper, shape_preserving=True)
