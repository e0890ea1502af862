"""Single-joint singular walls of an arm, found on its Jacobian: sets every joint path must cross.

A *joint wall* is a value v of one joint j such that σ_min(J(q)) = 0 for **every** value of the other
joints when q_j = v (mod 2π for a revolute joint): the joint's axis, or the axes it moves, line up with
others whatever the rest of the arm does. UR5's elbow (q₃ ≡ 0 mod π, the arm stretched or folded) and
wrist (q₅ ≡ 0 mod π, axes 4 and 6 parallel) are such: det J = c · sin q₃ · sin q₅ · s(q).

Why a wall separates. The planners search in the box of the joint limits of ℝⁿ (no wrapping), so along
any joint path q(t) the joint q_j(t) is a continuous real function. The wall values v + 2πk cut ℝ into
intervals; a path whose ends lie in different intervals takes a wall value on the way (intermediate value
theorem), where σ_min = 0: no conditioned path joins them, whatever the other joints do. A prismatic
wall is the value v itself (the sign of q_j − v).

The factors. Where the walls' factors f_k (sin(q_j − v) for a pair of values v, v + π; sin((q_j − v)/2)
for one value mod 2π) divide det J (n = 6), the quotient det J / Π f_k is continuous and its zero set is
the remaining families (UR5's shoulder s(q) = 0). Its sign gives no proof beyond the tests here: on a
path that avoids det J = 0 every factor and det J keep their signs, and sign(det J / Π f_k) = sign(det J) ·
Π sign(f_k) — so its sign differs between the ends only if det J's or a wall's does, which
:meth:`~pnskit.plan.ValidityChecker.separation` tests directly.

How walls are found (:func:`joint_walls`, once per arm and frame, ≈ 10⁴ compiled Jacobians): per joint,
the volume Π σ_i(J) (|det J| for n = 6), scaled by its largest value on the grid, on a grid of the joint's
values (:data:`GRID` points over one period, or over the limits of a prismatic joint) at
:data:`SCAN_SAMPLES` random values of the other joints; each local minimum of the largest of those is
refined by golden-section search, put on a multiple of π/12 where it lies
within :data:`SNAP` of one, and kept only if the ratio is below :data:`CONFIRM_RATIO` at
:data:`CONFIRM_SAMPLES` fresh random values of the other joints (σ_min/σ_max is real-analytic in q on the
slice q_j = v: a function that is not zero on the whole slice vanishes on a null set, which random
points miss). The generator is seeded: the same arm gives the same walls.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..arm import Arm
from ..kernel import singular_values_batch
from ..kernel.batch import jacobians_batch

__all__ = ["JointWall", "joint_walls", "GRID", "SCAN_SAMPLES", "CONFIRM_SAMPLES", "CONFIRM_RATIO", "SNAP", "ON_WALL",
           "GENERIC_RATIO"]

#: Grid points over one period of a revolute joint (or the limits of a prismatic one).
GRID = 720
#: Random values of the other joints the grid is evaluated at.
SCAN_SAMPLES = 2
#: Fresh random values of the other joints at which a candidate must be singular.
CONFIRM_SAMPLES = 16
#: σ_min/σ_max below which a candidate counts as singular (rounding at an exact wall: ≈ 1e-16).
CONFIRM_RATIO = 1e-9
#: σ_min/σ_max below which a random configuration shows a Jacobian singular everywhere (then no walls).
GENERIC_RATIO = 1e-6
#: [rad | m] A refined value this close to a multiple of π/12 is put on it (then confirmed there).
SNAP = 1e-7
#: [rad | m] An end this close to a wall value counts as on it (:meth:`JointWall.crossing` proves nothing).
ON_WALL = 1e-9
#: Local minima of the grid's scaled volume above this are not refined (a wall's V-shaped minimum is ≈ 0).
_CANDIDATE = 0.05
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
_cache: dict[tuple, tuple[JointWall, ...]] = {}


class JointWall(NamedTuple):
    """A joint's singular values (module doc): σ_min = 0 wherever ``q[joint] ≡ v`` for a ``v`` of ``values``."""

    #: Index of the joint in q.
    joint: int
    #: The joint's name.
    name: str
    #: The values: in [−π, π), each mod 2π, for a revolute joint; the values themselves for a prismatic one.
    values: tuple[float, ...]
    #: True for a revolute joint (values mod 2π).
    periodic: bool

    def crossing(self, a: float, b: float) -> float | None:
        """A wall value every continuous path of the joint from ``a`` to ``b`` takes (the one nearest
        ``a``), or None where the two lie in one interval between the wall values (or on a value)."""
        best: float | None = None
        for v in self.values:
            if self.periodic:
                ga, gb = (a - v) / (2 * math.pi), (b - v) / (2 * math.pi)
                if min(abs(ga - round(ga)), abs(gb - round(gb))) * 2 * math.pi < ON_WALL:
                    return None  # an end on the wall (to rounding): nothing proved
                ka, kb = math.floor(ga), math.floor(gb)
                if ka == kb:
                    continue
                x = v + 2 * math.pi * (ka + 1 if kb > ka else ka)  # the first wall value from a toward b
            else:
                if min(abs(a - v), abs(b - v)) < ON_WALL:
                    return None
                if (a - v) * (b - v) > 0.0:
                    continue
                x = v
            if best is None or abs(x - a) < abs(best - a):
                best = x
        return best

    def family(self) -> str:
        """The family in words, e.g. ``elbow_joint ≡ 0 (mod π)``."""
        vals = sorted(self.values)
        if not self.periodic:
            return " or ".join(f"{self.name} = {_fmt(v)}" for v in vals)
        pairs = len(vals) == 2 and abs(vals[1] - vals[0] - math.pi) < 1e-9
        if pairs:
            return f"{self.name} ≡ {_fmt(vals[0] if abs(vals[0]) <= abs(vals[1]) else vals[1])} (mod π)"
        return " or ".join(f"{self.name} ≡ {_fmt(v)}" for v in vals) + " (mod 2π)"

    def factor(self) -> str:
        """The factor of det J it is the zero set of, e.g. ``sin(elbow_joint)`` (module doc)."""
        vals = sorted(self.values)
        if self.periodic and len(vals) == 2 and abs(vals[1] - vals[0] - math.pi) < 1e-9:
            v = vals[0] if abs(vals[0]) <= abs(vals[1]) else vals[1]
            return f"sin({self.name}{_shift(v)})"
        if self.periodic:
            return " · ".join(f"sin(({self.name}{_shift(v)})/2)" for v in vals)
        return " · ".join(f"({self.name}{_shift(v)})" for v in vals)


def _fmt(v: float) -> str:
    k = v / (math.pi / 12)
    if abs(k - round(k)) < 1e-9:
        from fractions import Fraction

        f = Fraction(round(k), 12)
        if f == 0:
            return "0"
        num = "π" if abs(f.numerator) == 1 else f"{abs(f.numerator)}π"
        sign = "−" if f < 0 else ""
        return sign + num + ("" if f.denominator == 1 else f"/{f.denominator}")
    return f"{v:.6g}"


def _shift(v: float) -> str:
    if v == 0.0:
        return ""
    s = _fmt(abs(v))
    return f" − {s}" if v > 0 else f" + {s}"


def _box(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """Finite sampling bounds: the limits, a revolute joint's cut to one period around 0 where wider."""
    rev = np.array([t == "revolute" for t in arm.joint_types])
    lo = np.where(np.isfinite(arm.lower), arm.lower, -math.pi)
    hi = np.where(np.isfinite(arm.upper), arm.upper, math.pi)
    lo = np.where(rev & (hi - lo > 2 * math.pi), -math.pi, lo)
    hi = np.where(rev & (hi - lo > 2 * math.pi), math.pi, hi)
    return lo, hi


def _ratio(Q: np.ndarray, chain: np.ndarray) -> np.ndarray:
    s = singular_values_batch(np.ascontiguousarray(Q), chain)
    return s[:, -1] / np.maximum(s[:, 0], 1e-300)


def _volume(Q: np.ndarray, chain: np.ndarray) -> np.ndarray:
    """Π σ_i(J) per row (|det J| for n = 6, √det of the Gram matrix otherwise): zero exactly where J loses
    rank, and a batched LAPACK determinant (≈ 20× cheaper than the SVDs) for the scan."""
    J, _ = jacobians_batch(np.ascontiguousarray(Q), chain, parallel=False)
    if J.shape[2] == 6:
        return np.abs(np.linalg.det(J))
    G = J @ J.transpose(0, 2, 1) if J.shape[2] > 6 else J.transpose(0, 2, 1) @ J
    return np.sqrt(np.maximum(np.linalg.det(G), 0.0))


def _worst(theta: float, j: int, others: np.ndarray, chain: np.ndarray, scale: np.ndarray) -> float:
    Q = others.copy()
    Q[:, j] = theta
    return float((_volume(Q, chain) / scale).max())


def _refine(a: float, b: float, j: int, others: np.ndarray, chain: np.ndarray, scale: np.ndarray) -> float:
    """Golden-section minimum of the largest scaled volume on [a, b] (V-shaped at a wall)."""
    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    fc, fd = _worst(c, j, others, chain, scale), _worst(d, j, others, chain, scale)
    for _ in range(80):
        if b - a < 1e-14:
            break
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - _GOLDEN * (b - a)
            fc = _worst(c, j, others, chain, scale)
        else:
            a, c, fc = c, d, fd
            d = a + _GOLDEN * (b - a)
            fd = _worst(d, j, others, chain, scale)
    return 0.5 * (a + b)


def _snapped(v: float) -> float:
    k = round(v / (math.pi / 12))
    return k * math.pi / 12 if abs(v - k * math.pi / 12) < SNAP else v


def _scan_joint(arm: Arm, chain: np.ndarray, j: int, lo: np.ndarray, hi: np.ndarray,
                rng: np.random.Generator) -> JointWall | None:
    periodic = arm.joint_types[j] == "revolute"
    n = arm.nq
    if periodic:
        theta = -math.pi + 2 * math.pi * np.arange(GRID) / GRID
    else:
        theta = np.linspace(lo[j], hi[j], GRID)
    others = lo + (hi - lo) * rng.random((SCAN_SAMPLES, n))
    Q = np.repeat(others, GRID, axis=0)
    Q[:, j] = np.tile(theta, SCAN_SAMPLES)
    h = _volume(Q, chain).reshape(SCAN_SAMPLES, GRID)
    scale = np.maximum(h.max(axis=1), 1e-300)  # each sample's volume relative to its largest on the grid
    g = (h / scale[:, None]).max(axis=0)
    if periodic:
        left, right = np.roll(g, 1), np.roll(g, -1)
        idx = np.arange(GRID)
    else:
        left, right = g[:-2], g[2:]
        idx = np.arange(1, GRID - 1)
        g = g[1:-1]
    strict = (g <= left) & (g <= right) & ((g < left) | (g < right))  # a joint that moves no σ has no minimum
    confirm = lo + (hi - lo) * rng.random((CONFIRM_SAMPLES, n))
    values: list[float] = []
    step = theta[1] - theta[0]
    for i in idx[strict & (g < _CANDIDATE)]:
        v = _snapped(_refine(theta[i] - step, theta[i] + step, j, others, chain, scale))
        if periodic:
            v = (v + math.pi) % (2 * math.pi) - math.pi  # in [−π, π)
        elif not lo[j] <= v <= hi[j]:
            continue
        Qc = confirm.copy()
        Qc[:, j] = v
        if _ratio(Qc, chain).max() >= CONFIRM_RATIO:
            continue
        near = [w for w in values if abs(math.remainder(v - w, 2 * math.pi) if periodic else v - w) < 1e-6]
        if not near:
            values.append(v)
    if not values:
        return None
    return JointWall(j, arm.joint_names[j], tuple(sorted(values)), periodic)


def joint_walls(arm: Arm, chain: np.ndarray) -> tuple[JointWall, ...]:
    """The arm's joint walls (module doc) for the Jacobian of the compiled ``chain`` (a
    ``ChainKernel``'s ``chain`` array, :meth:`~pnskit.arm.Arm.chain_kernel`): one :class:`JointWall` per
    joint that has any.

    Computed once per chain and joint limits (kept for the process); seeded, so deterministic. A
    redundant arm (n > 6) generically has none (its singular set has codimension ≥ 2)."""
    key = (chain.tobytes(), arm.lower.tobytes(), arm.upper.tobytes(), tuple(arm.joint_types))
    found = _cache.get(key)
    if found is None:
        lo, hi = _box(arm)
        rng = np.random.default_rng(20261223)
        if _ratio(lo + (hi - lo) * rng.random((CONFIRM_SAMPLES, arm.nq)), chain).min() < GENERIC_RATIO:
            found = ()  # singular at random configurations: rank-deficient everywhere, no wall sets it apart
        else:
            walls = (_scan_joint(arm, chain, j, lo, hi, rng) for j in range(arm.nq))
            found = tuple(w for w in walls if w is not None)
        _cache[key] = found
    return found
