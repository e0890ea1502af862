"""Singular manifolds as executable rules (paper, Table 1).

A manifold is a union of *branches*; a branch is a set of linear conditions
modulo 2π on the joint angles,

    Σ_j c_j q_j ≡ v   (mod 2π),

one per pinned joint (``SH ≡ 0``) or per relation (``UA + LA ≡ π`` for A5/A6).
Table 1's sign variants (``{0, ±π}``, ``±π/2``) are the branches. On this form
the three things the paper asks of the map are exact and cheap:

* membership (``classify``): every wrapped residual of some branch is ≤ tol;
* sampling: free joints drawn at random, then each condition solved for one
  of its joints;
* distance in the joint subspace S (eqs. 9–10): the conditions of a branch
  have mutually orthogonal coefficient vectors, so the nearest singular point
  of the branch is reached by removing each residual along its own normal,
  ``q_sing − q = −Σ_k r_k c_k / ‖c_k‖²`` and ``d = √Σ_k (r_k/‖c_k‖)²``.
  For A5/A6 this is the change of coordinates u = (UA ± LA)/√2: the relation
  becomes one axis of S (see :meth:`Branch.offset`).

Angles ``{0, ±π}`` are stored modulo 2π as ``{0, π}``; ``±π/2`` as ``{π/2, −π/2}``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, UnknownJointError
from ..validation import as_count

__all__ = ["Condition", "Branch", "Manifold", "wrap_angle", "ZERO_OR_PI", "PLUS_MINUS_HALF_PI"]

ZERO_OR_PI = (0.0, math.pi)
PLUS_MINUS_HALF_PI = (math.pi / 2, -math.pi / 2)


def wrap_angle(a):
    """Wrap angles to [−π, π)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class Condition:
    """One rule ``Σ_j c_j q_j ≡ value (mod 2π)`` over named joints."""

    coeffs: tuple[tuple[str, float], ...]
    value: float

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(j for j, _ in self.coeffs)

    def text(self) -> str:
        """Human-readable form, e.g. ``UA+LA=π``."""
        lhs = ""
        for k, (j, c) in enumerate(self.coeffs):
            sign = "-" if c < 0 else ("+" if k else "")
            mag = "" if abs(abs(c) - 1.0) < 1e-12 else f"{abs(c):g}·"
            lhs += f"{sign}{mag}{j}"
        return f"{lhs}={_angle_text(self.value)}"


@dataclass(frozen=True)
class Branch:
    """One sign variant of a manifold: conditions that must all hold.

    ``matrix`` (k × nq) and ``values`` (k,) are the conditions in array form
    for the joint order the manifold was built for.
    """

    conditions: tuple[Condition, ...]
    matrix: np.ndarray = field(repr=False, compare=False)
    values: np.ndarray = field(repr=False, compare=False)

    def residuals(self, Q: np.ndarray) -> np.ndarray:
        """Wrapped residuals ``wrap(C q − v)`` [rad], shape ``(..., k)``."""
        return wrap_angle(Q @ self.matrix.T - self.values)

    def offset(self, Q: np.ndarray) -> np.ndarray:
        """``q_sing − q`` to the nearest point of the branch (eq. 10 before normalising).

        Exact because the rows of ``matrix`` are mutually orthogonal; joints
        outside the manifold's subspace S get zero.
        """
        r = self.residuals(Q)
        norms2 = np.einsum("ij,ij->i", self.matrix, self.matrix)
        return -(r / norms2) @ self.matrix

    def distance(self, Q: np.ndarray) -> np.ndarray:
        """Euclidean distance in S to the branch, eq. (9) [rad]."""
        r = self.residuals(Q)
        norms = np.sqrt(np.einsum("ij,ij->i", self.matrix, self.matrix))
        return np.sqrt(np.sum((r / norms) ** 2, axis=-1))

    def text(self) -> str:
        return ", ".join(c.text() for c in self.conditions)


class Manifold:
    """A singular manifold of the map (one row of Table 1, or a family found later).

    Args:
        name: e.g. ``"L2"``.
        kind: ``"positioning"`` (Case 1: no linear motion reserve at C) or
            ``"wrist"`` (Case 2: singular wrist with no replacement joint), or
            another label for families beyond Table 1.
        factors: the branches as a product: each factor is a tuple of
            alternatives, each alternative a tuple of :class:`Condition`.
        joint_names: the joint order of ``q``.
        free_range: ``(lower, upper)`` arrays used to draw the free joints when
            sampling (revolute joints over the whole circle by default).
        rule: the row as printed in the paper (for tables).
        source: where the manifold comes from (``"Table 1"`` or a derivation).
    """

    def __init__(
        self,
        name: str,
        kind: str,
        factors: Sequence[Sequence[Sequence[Condition]]],
        joint_names: Sequence[str],
        free_range: tuple[np.ndarray, np.ndarray],
        rule: str = "",
        source: str = "Table 1",
        note: str = "",
    ) -> None:
        self.name = name
        self.kind = kind
        self.joint_names = tuple(joint_names)
        self.rule = rule
        self.source = source
        self.note = note
        self.free_lower = np.asarray(free_range[0], dtype=float)
        self.free_upper = np.asarray(free_range[1], dtype=float)
        index = {j: i for i, j in enumerate(self.joint_names)}
        branches = []
        for combo in itertools.product(*factors):
            conditions = tuple(c for alternative in combo for c in alternative)
            mat = np.zeros((len(conditions), len(self.joint_names)))
            for k, cond in enumerate(conditions):
                for j, c in cond.coeffs:
                    if j not in index:
                        raise UnknownJointError(j, self.joint_names, f"in manifold {name}")
                    mat[k, index[j]] = c
            gram = mat @ mat.T
            if not np.allclose(gram, np.diag(np.diag(gram))):
                raise InputError(f"manifold {name}: conditions of a branch must be orthogonal")
            branches.append(Branch(conditions, mat, np.array([c.value for c in conditions])))
        self.branches: tuple[Branch, ...] = tuple(branches)
        # All branches stacked, for one matrix product per call (branches of a
        # manifold have the same number of conditions in every row of Table 1).
        sizes = {len(b.conditions) for b in self.branches}
        self._stacked = None
        if len(sizes) == 1:
            self._stacked = (
                np.vstack([b.matrix for b in self.branches]),
                np.concatenate([b.values for b in self.branches]),
                sizes.pop(),
            )
        involved = {j for b in self.branches for c in b.conditions for j in c.joints}
        #: The joint subspace S of eq. (9), in chain order.
        self.subspace: tuple[str, ...] = tuple(j for j in self.joint_names if j in involved)
        #: Indices of S in ``q``.
        self.subspace_indices = np.array([index[j] for j in self.subspace], dtype=int)

    # ----------------------------------------------------------- description
    @property
    def pinned(self) -> dict[str, tuple[float, ...]]:
        """Joints pinned by single-joint conditions → the values they may take (mod 2π)."""
        out: dict[str, set[float]] = {}
        for b in self.branches:
            for c in b.conditions:
                if len(c.coeffs) == 1:
                    out.setdefault(c.coeffs[0][0], set()).add(round(float(wrap_angle(c.value)), 12))
        return {j: tuple(sorted(v)) for j, v in sorted(out.items(), key=lambda kv: self.joint_names.index(kv[0]))}

    @property
    def relations(self) -> tuple[str, ...]:
        """Conditions among several joints (A5/A6: ``UA+LA``/``UA−LA``), as text."""
        seen: dict[str, None] = {}
        for b in self.branches:
            for c in b.conditions:
                if len(c.coeffs) > 1:
                    seen[c.text()] = None
        return tuple(seen)

    @property
    def free(self) -> tuple[str, ...]:
        """Joints the manifold leaves free."""
        return tuple(j for j in self.joint_names if j not in self.subspace)

    @property
    def dimension(self) -> int:
        """Dimension of each branch in the full configuration space."""
        return len(self.joint_names) - len(self.branches[0].conditions)

    def __repr__(self) -> str:
        return f"Manifold({self.name}: {self.rule or self.branches[0].text()}, {len(self.branches)} branches)"

    # ----------------------------------------------------------- evaluation
    def residual(self, Q) -> np.ndarray:
        """Per configuration, the smallest over branches of the largest wrapped residual [rad]."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if self._stacked is not None:
            M, v, k = self._stacked
            r = np.abs(wrap_angle(Q @ M.T - v)).reshape(len(Q), len(self.branches), k)
            return r.max(axis=-1).min(axis=-1)
        worst = np.stack([np.max(np.abs(b.residuals(Q)), axis=-1) for b in self.branches], axis=-1)
        return worst.min(axis=-1)

    def contains(self, Q, tol: float = 1e-6):
        """Whether q lies on the manifold (all residuals of some branch ≤ tol)."""
        res = self.residual(Q) <= tol
        return bool(res[0]) if np.ndim(Q) == 1 else res

    def distance(self, Q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distance in S to the nearest branch (eqs. 9–10).

        Returns ``(d, offset, branch)``: ``d`` (N,) [rad]; ``offset`` (N, nq) is
        ``q_sing − q`` (zero outside S), so ``d_S = offset / d``; ``branch``
        (N,) the index of the nearest branch.
        """
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if self._stacked is not None:
            M, v, k = self._stacked
            nb = len(self.branches)
            norms2 = np.einsum("ij,ij->i", M, M)
            r = wrap_angle(Q @ M.T - v) / norms2  # (N, nb·k): step along each normal
            d2 = (r * r * norms2).reshape(len(Q), nb, k).sum(axis=-1)
            best = np.argmin(d2, axis=-1)
            rows = best[:, None] * k + np.arange(k)  # (N, k) rows of the nearest branch
            rb = np.take_along_axis(r, rows, axis=1)
            offset = -np.einsum("nk,nkj->nj", rb, M[rows])
            return np.sqrt(d2[np.arange(len(Q)), best]), offset, best
        dists = np.stack([b.distance(Q) for b in self.branches], axis=-1)
        best = np.argmin(dists, axis=-1)
        offsets = np.stack([b.offset(Q) for b in self.branches], axis=1)
        return dists[np.arange(len(Q)), best], offsets[np.arange(len(Q)), best], best

    def sample(self, n: int, rng: np.random.Generator | int | None = None, branch: int | None = None) -> np.ndarray:
        """``n`` configurations on the manifold, free joints uniform in ``free_range``.

        With ``branch=None`` branches are used in turn, so every sign variant
        appears; with an index only that branch is sampled.
        """
        n = as_count(n, "n")
        if not (rng is None or isinstance(rng, np.random.Generator)):
            rng = as_count(rng, "rng (a seed)")
        rng = np.random.default_rng(rng)
        Q = rng.uniform(self.free_lower, self.free_upper, size=(n, len(self.joint_names)))
        for i in range(n):
            b = self.branches[branch if branch is not None else i % len(self.branches)]
            Q[i] = _solve_branch(b, Q[i])
        return Q


def _solve_branch(branch: Branch, q: np.ndarray) -> np.ndarray:
    """Move ``q`` onto ``branch`` by solving each condition for one of its joints."""
    q = q.copy()
    used: set[int] = set()
    for row, value in zip(branch.matrix, branch.values, strict=True):
        candidates = [int(i) for i in np.flatnonzero(row) if int(i) not in used]
        dep = candidates[-1]
        used.add(dep)
        rest = row @ q - row[dep] * q[dep]
        q[dep] = float(wrap_angle((value - rest) / row[dep]))
    return q


def _angle_text(v: float) -> str:
    v = float(wrap_angle(v))
    for frac, txt in ((0.0, "0"), (math.pi / 2, "π/2"), (-math.pi / 2, "-π/2"), (-math.pi, "π")):
        if abs(v - frac) < 1e-12:
            return txt
    return f"{v:.6g}"


def angle_text(v: float, tol: float = 1e-6) -> str:
    """An angle as a multiple of π/12 when it is one (``π/2``, ``-π``), else degrees."""
    v = float(wrap_angle(v))
    k = round(v / (math.pi / 12))
    if abs(v - k * math.pi / 12) < tol:
        if k == 0:
            return "0"
        from fractions import Fraction

        f = Fraction(k, 12)
        if f == -1:
            return "±π"
        num = "" if abs(f.numerator) == 1 else str(abs(f.numerator))
        sign = "-" if f < 0 else ""
        return f"{sign}{num}π" + ("" if f.denominator == 1 else f"/{f.denominator}")
    return f"{math.degrees(v):.4f}°"
