"""Discovery of singular families of any serial arm, described the way Table 1 is.

Input: singular configurations (e.g. from :mod:`.search`). For each member q:

1. **Tangent space of the singular set.** With J(q) = U Σ Vᵀ of corank 1
   (σ_6 = 0, left null vector u, right null space W of J, dimension n − 5),
   rank J stays < 6 to first order along δq iff uᵀ(∂J/∂q · δq)W = 0, i.e.
   D δq = 0 with D_jk = uᵀ (∂J/∂q_k) w_j ((n−5) × n; ∂J/∂q_k by central
   differences of the batched Jacobian). The family's local dimension is
   n − rank D. (σ_min(q) itself is not differentiable on the singular set
   and det(J Jᵀ) has a vanishing gradient there, so neither gives the
   tangent; the bilinear form above is the derivative of the rank condition.)
   Members of corank ≥ 2 (intersections of families) are reported apart.
2. **Joint roles.** With P_T the projector on the tangent space, joint k is
   *free* if e_k ∈ T (‖P_T e_k‖² ≈ 1), *pinned* if e_k ⟂ T (≈ 0), otherwise
   *related* (it enters a relation with other joints).
3. **Grouping.** Members with the same roles are clustered by the values of
   their pinned joints (on the circle, respecting wrap) into branches.
4. **Relations.** For each branch the related joints are tested first for
   linear relations mod π (q_i ± q_j ≡ c, as Table 1's UA ± LA), then for a
   trigonometric relation Σ c_m φ_m(q) = 0 in the product Fourier basis
   φ = ∏_j {1, cos q_j, sin q_j} over the related joints (the null vector of
   the members' feature matrix, by SVD). Branches with the same roles and the
   same relation merge into one :class:`Family`.

Only joints and values that the members show are reported; a family is as
complete as the search that fed it.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..arm import Arm
from ..validation import as_count
from .batch import _check, batch_jacobians
from .manifolds import angle_text, wrap_angle

__all__ = ["Family", "MemberAnalysis", "analyse_members", "discover", "group_families", "angle_text"]


@dataclass
class MemberAnalysis:
    """Per-member tangent analysis (:func:`analyse_members`)."""

    corank: np.ndarray  # (M,)
    dimension: np.ndarray  # (M,) local dimension of the singular set
    roles: np.ndarray  # (M, n) 0 free, 1 pinned, 2 related (per joint)
    coverage: np.ndarray  # (M, n) ‖P_T e_k‖²


@dataclass
class Family:
    """A singular family, Table-1 style.

    Attributes:
        name: ``F1``, ``F2``, … in order of appearance (deterministic).
        pinned: joint → tuple of values (rad) it takes across the family's branches.
        branches: tuples of pinned values (one per branch, joint order of ``pinned``).
        free: joints that move freely along the family.
        related: joints tied by ``relations``.
        relations: the relation(s) as text (linear mod π, or trigonometric).
        dimension: dimension in configuration space (tangent estimate, majority).
        members: (M, nq) the member configurations.
        residual: worst |relation| over members (0 if none).
    """

    name: str
    pinned: dict[str, tuple[float, ...]]
    branches: list[tuple[float, ...]]
    free: tuple[str, ...]
    related: tuple[str, ...]
    relations: list[str]
    dimension: int
    members: np.ndarray = field(repr=False)
    residual: float = 0.0
    coefficients: np.ndarray | None = field(default=None, repr=False)

    @property
    def count(self) -> int:
        return len(self.members)

    def closed_form(self, digits: int = 6) -> str | None:
        """The fitted trigonometric relation simplified by sympy (``trigsimp``), e.g.
        ``cos(q2) + 0.922941*cos(q2 + q3) - 0.222706*sin(q2 + q3 + q4) = 0``; ``None``
        when the family has no fitted relation."""
        if self.coefficients is None or not self.related:
            return None
        import sympy as sp

        deg, fac = _BASES[int(self.coefficients[-1])]
        _, combos = _fourier_features(np.zeros((1, len(self.related))), deg, fac)
        syms = [sp.Symbol(j) for j in self.related]
        funcs = (lambda x: 1, sp.cos, sp.sin, lambda x: sp.cos(x) ** 2, lambda x: sp.sin(x) * sp.cos(x))
        expr = 0
        for c, combo in zip(self.coefficients[:-1], combos, strict=True):
            if abs(c) < 1e-9:
                continue
            term = sp.Float(round(float(c), digits), digits)
            for j, t in enumerate(combo):
                if t:
                    term *= funcs[t](syms[j])
            expr += term
        return f"{sp.trigsimp(expr)} = 0"

    def describe(self) -> str:
        pins = "; ".join(f"{j}∈{{{', '.join(angle_text(v) for v in vals)}}}" for j, vals in self.pinned.items())
        rel = "; ".join(self.relations) if self.relations else "-"
        return (
            f"{self.name}: dim {self.dimension}, pinned [{pins or '-'}], related [{', '.join(self.related) or '-'}]"
            f" {rel}, free [{', '.join(self.free) or '-'}], {self.count} members, {len(self.branches)} branch(es)"
        )


# ------------------------------------------------------------------ tangents
def analyse_members(
    arm: Arm,
    Q: np.ndarray,
    frame: str = "E",
    h: float = 1e-6,
    rank_tol: float = 1e-6,
    sing_tol: float = 1e-7,
    role_tol: float = 1e-6,
) -> MemberAnalysis:
    """Corank, local dimension and joint roles of the singular set at each row of ``Q``."""
    Q = _check(arm, Q, frame)
    M, n = Q.shape
    J = batch_jacobians(arm, Q, frame)
    U, S, Vt = np.linalg.svd(J)
    rel = S / S[:, :1]
    corank = np.sum(rel <= sing_tol, axis=1)
    # ∂J/∂q_k by central differences, batched: (M, n, 6, n)
    P = np.repeat(Q[:, None, :], 2 * n, axis=1)
    for k in range(n):
        P[:, 2 * k, k] += h
        P[:, 2 * k + 1, k] -= h
    Jp = batch_jacobians(arm, P.reshape(-1, n), frame).reshape(M, 2 * n, 6, n)
    dJ = (Jp[:, 0::2] - Jp[:, 1::2]) / (2 * h)
    dims = np.zeros(M, int)
    roles = np.zeros((M, n), int)
    cover = np.zeros((M, n))
    for i in range(M):
        c = max(int(corank[i]), 1)
        u = U[i][:, 6 - c :]  # left null vectors (6, c)
        r = 6 - c
        W = Vt[i][r:].T  # right null space (n, n − r)
        # D rows: (a, b) pairs of left/right null vectors, columns joints
        D = np.einsum("ac,kal,lb->cbk", u, dJ[i], W).reshape(-1, n)
        s = np.linalg.svd(D, compute_uv=False) if D.size else np.zeros(0)
        scale = max(float(np.abs(dJ[i]).max()), 1e-12)
        rk = int(np.sum(s > rank_tol * scale))
        _, _, Vd = np.linalg.svd(D) if D.size else (None, None, np.eye(n))
        T = Vd[rk:].T  # tangent basis (n, dim)
        dims[i] = n - rk
        cover[i] = np.sum(T**2, axis=1)
        roles[i] = np.where(cover[i] > 1 - role_tol, 0, np.where(cover[i] < role_tol, 1, 2))
    return MemberAnalysis(corank, dims, roles, cover)


# ------------------------------------------------------------------ grouping
def _circle_clusters(values: np.ndarray, gap: float = 0.05) -> np.ndarray:
    """Cluster angles on the circle: labels (deterministic, by sorted centre)."""
    v = np.asarray(wrap_angle(values), float)
    order = np.argsort(v)
    sv = v[order]
    labels_sorted = np.zeros(len(v), int)
    lab = 0
    for i in range(1, len(sv)):
        if sv[i] - sv[i - 1] > gap:
            lab += 1
        labels_sorted[i] = lab
    # merge across the wrap (−π ≡ π)
    if len(sv) > 1 and (sv[0] + 2 * np.pi - sv[-1]) <= gap and lab > 0:
        labels_sorted[labels_sorted == lab] = 0
    labels = np.empty(len(v), int)
    labels[order] = labels_sorted
    return labels


def _circular_mean(v: np.ndarray) -> float:
    return float(np.arctan2(np.mean(np.sin(v)), np.mean(np.cos(v))))


#: Per-joint factors of the relation basis: (label, degree, function of q).
_FACTORS = (
    ("", 0, lambda x: np.ones_like(x)),
    ("cos ", 1, np.cos),
    ("sin ", 1, np.sin),
    ("cos² ", 2, lambda x: np.cos(x) ** 2),
    ("sin·cos ", 2, lambda x: np.sin(x) * np.cos(x)),
)
#: Largest total degree of a basis monomial (sin² q is written 1 − cos² q).
MAX_DEGREE = 3


def _fourier_features(
    X: np.ndarray, max_degree: int = 3, factors: Sequence[int] = (0, 1, 2, 3, 4)
) -> tuple[np.ndarray, list[tuple[int, ...]]]:
    """Trigonometric monomials ∏_j f_j(x_j), f ∈ {1, cos, sin, cos², sin·cos} (a subset
    ``factors`` of them), of total degree ≤ ``max_degree``: (M, F) and the factor indices."""
    k = X.shape[1]
    combos = [c for c in itertools.product(factors, repeat=k) if sum(_FACTORS[t][1] for t in c) <= max_degree]
    vals = [[f(X[:, j]) for _, _, f in _FACTORS] for j in range(k)]
    F = np.ones((len(X), len(combos)))
    for c, combo in enumerate(combos):
        for j, t in enumerate(combo):
            if t:
                F[:, c] *= vals[j][t]
    return F, combos


#: Bases tried in turn (simplest first): multilinear in (cos, sin) of degree 1…3, then with cos², sin·cos.
_BASES = [(1, (0, 1, 2)), (2, (0, 1, 2)), (3, (0, 1, 2)), (2, (0, 1, 2, 3, 4)), (3, (0, 1, 2, 3, 4))]


def _features_for(X: np.ndarray, basis: int) -> tuple[np.ndarray, list]:
    deg, fac = _BASES[basis]
    return _fourier_features(X, deg, fac)


def _relation_text(coef: np.ndarray, combos, names: Sequence[str], tol: float = 1e-6) -> str:
    terms = []
    for c, combo in zip(coef, combos, strict=True):
        if abs(c) < tol:
            continue
        factors = [f"{_FACTORS[t][0]}{names[j]}" for j, t in enumerate(combo) if t]
        body = "·".join(factors) if factors else "1"
        terms.append(f"{c:+.6g}·{body}")
    return " ".join(terms) + " = 0"


def _linear_relations(X: np.ndarray, names: Sequence[str], tol: float = 1e-6) -> list[str]:
    """q_i ± q_j ≡ const (mod π) across all rows of X."""
    out = []
    for i, j in itertools.combinations(range(X.shape[1]), 2):
        for sgn, sym in ((1.0, "+"), (-1.0, "-")):
            comb = np.mod(X[:, i] + sgn * X[:, j], np.pi)
            m = _circular_mean(2 * comb) / 2
            dev = np.abs(wrap_angle(2 * (comb - m))) / 2
            if dev.max() < tol:
                out.append(f"{names[i]}{sym}{names[j]} ≡ {angle_text(m % np.pi)} (mod π)")
    return out


def _fit_relation(X: np.ndarray, names: Sequence[str]) -> tuple[str | None, float, np.ndarray | None]:
    """Simplest trigonometric relation that all rows satisfy (null vector of the feature
    matrix, bases of :data:`_BASES` in turn). Returns (text, residual, coef) where coef
    carries the basis index as its last entry; (None, residual, None) if none fits."""
    best = float("nan")
    for b in range(len(_BASES)):
        F, combos = _features_for(X, b)
        if len(X) < F.shape[1] + 3:
            continue
        norms = np.linalg.norm(F, axis=0)
        _, s, Vt = np.linalg.svd(F / norms, full_matrices=False)
        ratio = float(s[-1] / s[0])
        best = ratio if np.isnan(best) else min(best, ratio)
        if ratio <= 1e-7:
            coef = Vt[-1] / norms
            coef = coef / coef[np.argmax(np.abs(coef))]
            return _relation_text(coef, combos, names), ratio, np.append(coef, b)
    return None, best, None


def _relation_value(X: np.ndarray, coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relation value and a scale (Σ|terms|) per row, for a coef from :func:`_fit_relation`."""
    F, _ = _features_for(X, int(coef[-1]))
    c = coef[:-1]
    return F @ c, np.abs(F) @ np.abs(c)


def _match_or_fit(X: np.ndarray, names: Sequence[str], fitted: list) -> tuple:
    """Reuse a relation already found in the role group if X satisfies it, else fit a new one.
    Returns (coef, [text], residual) or (None, [], nan) when X has too few rows to fit."""
    for coef, text, res in fitted:
        val, scale = _relation_value(X, coef)
        if np.all(np.abs(val) <= 1e-8 * np.maximum(scale, 1e-300)):
            return coef, [text], res
    t, res, coef = _fit_relation(X, names)
    if t is None:
        if np.isnan(res):
            return None, [], res
        return None, [f"(no relation of the product-Fourier form found; residual {res:.1e})"], res
    fitted.append((coef, t, res))
    return coef, [t], res


def group_families(arm: Arm, Q: np.ndarray, analysis: MemberAnalysis, gap: float = 0.05) -> list[Family]:
    """Group members into families (see module docstring). Deterministic for a given ``Q``."""
    names = arm.joint_names
    revolute = np.array(arm.joint_types) == "revolute"
    keys: dict[tuple, list[int]] = {}
    for i in range(len(Q)):
        keys.setdefault(tuple(analysis.roles[i]), []).append(i)
    raw: list[tuple] = []
    for roles, idx in keys.items():
        raw += _group_branches(Q, analysis, names, revolute, roles, np.array(idx), gap)
    return _absorb_small(arm, _merge_branches(raw, names, Q, gap))


def _group_branches(Q: np.ndarray, analysis: MemberAnalysis, names: Sequence[str], revolute: np.ndarray,
                    roles: tuple, idx: np.ndarray, gap: float) -> list[tuple]:
    """The branches of one role group (members ``idx`` sharing ``roles``): one per
    combination of per-joint clusters of the pinned values, each with its relation.
    Rows ``(pinned, related, free, values, members, rel_text, rel_res, coef, dim)``."""
    pinned = [k for k in range(len(names)) if roles[k] == 1]
    related = [k for k in range(len(names)) if roles[k] == 2]
    free = [k for k in range(len(names)) if roles[k] == 0]
    labels = np.zeros((len(idx), len(pinned)), int)
    centres: list[dict[int, float]] = []
    for c, k in enumerate(pinned):
        vals = Q[idx, k]
        lab = _circle_clusters(vals, gap) if revolute[k] else np.round(vals / gap).astype(int)
        labels[:, c] = lab
        centres.append({int(l): _circular_mean(vals[lab == l]) if revolute[k] else float(np.mean(vals[lab == l]))
                        for l in np.unique(lab)})
    branch_ids: dict[tuple, list[int]] = {}
    for r, lab in enumerate(labels):
        branch_ids.setdefault(tuple(lab), []).append(r)
    rel_names = [names[k] for k in related]
    fitted: list[tuple[np.ndarray, str, float]] = []  # (coef, text, residual) found in this role group
    pending: list[tuple] = []
    head = (tuple(pinned), tuple(related), tuple(free))
    raw: list[tuple] = []
    for lab, rows in sorted(branch_ids.items()):
        members = idx[rows]
        values = tuple(centres[c][l] for c, l in enumerate(lab))
        rel_text: list[str] = []
        rel_res, coef = 0.0, None
        if related:
            X = Q[members][:, related]
            rel_text = _linear_relations(X, rel_names) if len(X) >= 3 else []
            if not rel_text:
                coef, rel_text, rel_res = _match_or_fit(X, rel_names, fitted)
                if coef is None and not rel_text:
                    pending.append((values, members))
                    continue
        dim = int(np.bincount(analysis.dimension[members]).argmax())
        raw.append((*head, values, members, rel_text, rel_res, coef, dim))
    # branches too small to fit alone: pool those whose pinned values agree mod π, fit once more
    pools: dict[tuple, list] = {}
    for values, members in pending:
        pools.setdefault(tuple(int(round((v % np.pi) / gap)) for v in values), []).append((values, members))
    for pool in pools.values():
        X = Q[np.concatenate([m for _, m in pool])][:, related]
        coef, rel_text, rel_res = _match_or_fit(X, rel_names, fitted)
        if not rel_text:
            rel_text = [f"(too few members ({len(X)}) to fit a relation)"]
        for values, members in pool:
            dim = int(np.bincount(analysis.dimension[members]).argmax())
            raw.append((*head, values, members, rel_text, rel_res, coef, dim))
    return raw


def _merge_branches(raw: list[tuple], names: Sequence[str], Q: np.ndarray, gap: float) -> list[Family]:
    """Families from branch rows: rows with identical roles and identical relation text /
    coefficients (and dimension) are branches of one family."""
    fams: list[Family] = []
    merged: dict[tuple, Family] = {}
    raw.sort(key=lambda r: (int(min(r[4])),))
    for pinned, related, free, values, members, rel_text, rel_res, coef, dim in raw:
        coef_key = None if coef is None else tuple(np.round(coef, 4))
        key = (pinned, related, free, tuple(rel_text) if coef is None else coef_key, dim)
        residual = rel_res if np.isfinite(rel_res) else 0.0
        if key in merged:
            fam = merged[key]
            fam.branches.append(values)
            fam.members = np.vstack([fam.members, Q[members]])
            for joint, v in zip(fam.pinned, values, strict=True):
                if all(abs(float(wrap_angle(v - w))) > gap for w in fam.pinned[joint]):
                    fam.pinned[joint] = tuple(sorted(fam.pinned[joint] + (v,)))
            fam.residual = max(fam.residual, residual)
            continue
        fam = Family(
            name=f"F{len(fams) + 1}",
            pinned={names[k]: (v,) for k, v in zip(pinned, values, strict=True)},
            branches=[values],
            free=tuple(names[k] for k in free),
            related=tuple(names[k] for k in related),
            relations=list(rel_text),
            dimension=dim,
            members=Q[members],
            residual=residual,
            coefficients=coef,
        )
        merged[key] = fam
        fams.append(fam)
    return fams


def _family_holds(arm: Arm, fam: Family, Q: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Whether rows of Q satisfy a family's pinned values and relation."""
    names = arm.joint_names
    ok = np.ones(len(Q), bool)
    for j, vals in fam.pinned.items():
        k = names.index(j)
        ok &= np.min(np.abs(wrap_angle(Q[:, k][:, None] - np.array(vals)[None, :])), axis=1) < tol
    if fam.related:
        if fam.coefficients is None:
            return np.zeros(len(Q), bool)
        val, scale = _relation_value(Q[:, [names.index(j) for j in fam.related]], fam.coefficients)
        ok &= np.abs(val) <= 1e-8 * np.maximum(scale, 1e-300)
    return ok


def _absorb_small(arm: Arm, fams: list[Family], min_members: int = 10) -> list[Family]:
    """Members of tiny groups (tangent roles degenerate at special points) that satisfy a
    large family's description join it; the rest stay as their own (small) families."""
    big = [f for f in fams if f.count >= min_members]
    out = list(big)
    for f in fams:
        if f.count >= min_members:
            continue
        rest = f.members
        for b in big:
            hold = _family_holds(arm, b, rest)
            if hold.any():
                b.members = np.vstack([b.members, rest[hold]])
                rest = rest[~hold]
        if len(rest):
            f.members = rest
            out.append(f)
    for i, f in enumerate(out):
        f.name = f"F{i + 1}"
    return out


def discover(
    arm: Arm,
    frame: str = "E",
    starts: int = 500,
    seed: int = 0,
    joints: Sequence[str] | None = None,
    configurations: np.ndarray | None = None,
    workers: int = 1,
    robot: str | None = None,
    scheduler=None,
) -> list[Family]:
    """Find and describe the singular families of a serial arm.

    Args:
        arm: the arm (any serial chain of 1-DOF joints).
        frame: frame whose Jacobian is analysed.
        starts, seed: random starts of the search (:mod:`.search`), ignored
            when ``configurations`` (singular members) are given.
        joints: joints the search moves (default: all; for RTR⁶ SH…WT).
        workers, robot, scheduler: run the search in a pool / on Dask; needs
            ``robot`` (a :func:`~pnskit.robots.load_robot` name or URDF path)
            so that workers can rebuild the arm.

    Returns:
        families in a deterministic order (by first member's start index).
    """
    _check(arm, np.zeros((1, arm.nq)), frame)
    if configurations is None:
        starts, seed, workers = as_count(starts, "starts", 1), as_count(seed, "seed"), as_count(workers, "workers", 1)
        from .search import run_search, search_starts

        if robot is not None and (workers > 1 or scheduler is not None):
            res = run_search(robot, starts, seed, frame, joints, workers=workers, scheduler=scheduler)
        else:
            res = search_starts(arm, range(starts), seed, frame, joints)
        configurations = res.singular_configurations
    Q = _check(arm, configurations, frame)
    if len(Q) == 0:
        return []
    analysis = analyse_members(arm, Q, frame)
    keep = analysis.corank == 1
    fams = group_families(arm, Q[keep], MemberAnalysis(
        analysis.corank[keep], analysis.dimension[keep], analysis.roles[keep], analysis.coverage[keep]))
    if (~keep).any():
        fams.append(Family(
            name=f"F{len(fams) + 1}", pinned={}, branches=[], free=(), related=(),
            relations=[f"corank ≥ 2 (intersections of families): {int((~keep).sum())} members"],
            dimension=int(np.bincount(analysis.dimension[~keep]).argmax()), members=Q[~keep]))
    return fams
