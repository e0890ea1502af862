"""``map_arm``: search, tangent analysis and grouping of any serial arm's singular set in one call.

Pipeline (each step deterministic for a given seed):

1. **The arm, not the tree.** Joints whose Jacobian column for the task frame
   is zero at random configurations (they do not move the frame) and, unless
   ``locked_joints`` is given, joints named like end-effector joints
   (``grip``, ``finger``, ``jaw``) are locked at their neutral value
   (:func:`pinocchio.buildReducedModel`); a note says so.
2. **Search** (:mod:`.search`): random starts pushed onto {rank J < 6}; results with
   σ_min/σ_max ≤ :data:`MEMBER_RATIO` (1e-10) are kept. Every
   fifth start (index ≡ 4 mod 5) is *held out*: it never shapes a family and
   only measures the map's coverage.
3. **Tangent analysis** (``discover.analyse_members``): per member the
   corank, local dimension and the role of each joint (pinned / related / free).
4. **Grouping without fragments.** A joint that the tangent analysis calls pinned
   counts as pinned only if its value is constant (to ``pin_spread`` = 1e-6 rad)
   over each cluster of members, else it is related (xArm7's joint5 ≈ ±90° drifts by
   milliradians along its family). Members with the same pinned joints form
   one family when their pinned values are related by the symmetries
   v ↦ −v, v ↦ v + π, v ↦ π − v (per joint); the related joints are the union
   over the merged groups. The pinned values are the circular means of the
   members' values (snapped to multiples of π/12 within 1e-7 rad). Every
   combination of pinned values is then *validated* on random configurations
   (projected onto it, σ_min/σ_max ≤ 1e-10 at the foot point); only validated
   combinations become branches. Groups with few members (< ``min_members``)
   whose members pass a larger family's membership test join it, and so does
   a family pinned on a superset of another's pins whose members all pass the
   other's test (it lies in that slice: a factor of the same reduced rank
   condition, e.g. Panda's {q2 ∈ {0, π}, q4 = 0} inside {q2 ∈ {0, π}, σ_min = 0}).
5. **Confidence.** The held-out singular configurations are classified by the
   map; while that coverage is below ``target_coverage`` or a family has few
   members (and rounds remain) the search goes on with new starts, and around the
   members of few-member families (restarts with their pins held), and the
   families are rebuilt.
"""

from __future__ import annotations

import itertools
import json
import math
import re
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..arm import Arm
from ..errors import InputError, InputTypeError, UnknownJointError
from ..validation import as_count, as_real
from .discover import _circle_clusters, _circular_mean, analyse_members
from .manifolds import wrap_angle
from .singular_map import FOOT_RATIO, MapFamily, SingularMap, _Kin, default_cache_dir, model_fingerprint, reduce_arm

__all__ = ["map_arm", "map_for", "map_cache_path", "task_joints", "DEFAULT_STARTS", "END_EFFECTOR_PATTERN"]

#: Random starts per round of the default search.
DEFAULT_STARTS = 400
#: A search result becomes a member (or a held-out point) only when σ_min/σ_max ≤ this.
MEMBER_RATIO = 1e-10
#: Joint names treated as end-effector (gripper) joints and locked by default.
END_EFFECTOR_PATTERN = re.compile(r"grip|finger|jaw", re.IGNORECASE)


def task_joints(arm: Arm, frame: str, locked_joints: Sequence[str] | None = None,
                samples: int = 5, seed: int = 0, by_name: bool = True) -> tuple[tuple[str, ...], list[str]]:
    """Joints to lock for mapping ``frame`` and the reasons, as ``(locked, notes)``.

    With ``locked_joints=None``: the joints with a zero Jacobian column (‖J_k‖ < 1e-12 at
    ``samples`` random configurations) and, with ``by_name``, the joints matching
    :data:`END_EFFECTOR_PATTERN`. Otherwise exactly ``locked_joints`` (each must be a joint of the arm).
    """
    if locked_joints is not None:
        locked = tuple(locked_joints)
        for j in locked:
            if j not in arm.joint_names:
                raise UnknownJointError(j, arm.joint_names, "in locked_joints")
        return locked, [f"locked by request: {', '.join(locked)}"] if locked else []
    from .batch import batch_jacobians

    rng = np.random.default_rng(seed)
    lo = np.clip(np.nan_to_num(arm.lower, nan=-np.pi), -np.pi, np.pi)
    hi = np.clip(np.nan_to_num(arm.upper, nan=np.pi), -np.pi, np.pi)
    hi = np.where(hi > lo, hi, lo + 1.0)
    Q = rng.uniform(lo, hi, size=(samples, arm.nq))
    J = batch_jacobians(arm, Q, frame)
    norms = np.linalg.norm(J, axis=1).max(axis=0)
    auto: list[str] = []
    notes: list[str] = []
    for k, j in enumerate(arm.joint_names):
        if norms[k] < 1e-12:
            auto.append(j)
            notes.append(f"{j} does not move {frame}: locked")
        elif by_name and END_EFFECTOR_PATTERN.search(j):
            auto.append(j)
            notes.append(f"{j} looks like an end-effector joint: locked (pass locked_joints=[] to keep it)")
    return tuple(auto), notes


# ------------------------------------------------------------------ grouping
def _orbit(v: float) -> np.ndarray:
    """Images of a pinned value under the symmetries v ↦ −v, v + π, π − v."""
    return np.asarray(wrap_angle(np.array([v, -v, v + math.pi, math.pi - v])), float)


def _related_by_symmetry(a: Sequence[float], b: Sequence[float], tol: float = 1e-3) -> bool:
    return any(np.min(np.abs(wrap_angle(_orbit(x) - y))) < tol for x in a for y in b)


def _nice(v: float) -> float:
    k = round(v / (math.pi / 12))
    return float(wrap_angle(k * math.pi / 12)) if abs(v - k * math.pi / 12) < 1e-7 else float(wrap_angle(v))


def _values(vals: np.ndarray, gap: float = 0.05) -> list[float]:
    lab = _circle_clusters(vals, gap)
    return sorted(_nice(_circular_mean(vals[lab == l])) for l in np.unique(lab))


def _refine_pins(kin: _Kin, Qr: np.ndarray, pin: Sequence[int], pinned: dict, names_r: Sequence[str]) -> dict:
    """Pinned values that are not multiples of π/12, refined to the rank condition: at each member
    (other pins snapped) Newton steps on that joint alone drive σ_min to 0; circular mean per value."""
    out = dict(pinned)
    for k in pin:
        j = names_r[k]
        new = []
        for v in pinned[j]:
            if abs(_nice(v) - v) == 0.0 and abs(v - round(v / (math.pi / 12)) * math.pi / 12) < 1e-12:
                new.append(v)
                continue
            sel = Qr[np.abs(wrap_angle(Qr[:, k] - v)) < 0.05][:20]
            vals = []
            for q in sel:
                P = q.copy()
                for k2 in pin:
                    if k2 != k:
                        vv = np.array(pinned[names_r[k2]])
                        P[k2] = vv[np.argmin(np.abs(wrap_angle(P[k2] - vv)))]
                for _ in range(8):
                    s, smax, step, *_ = kin.newton(P, np.array([k]))
                    if s <= 1e-14 * smax:
                        break
                    P[k] += step[0]
                if s <= 1e-12 * smax:
                    vals.append(float(wrap_angle(P[k])))
            new.append(_nice(_circular_mean(np.array(vals))) if vals else v)
        out[j] = tuple(sorted(new))
    return out


def _add_patterns(fam: MapFamily, patterns) -> None:
    fam.patterns = sorted(set(fam.patterns) | set(patterns))
    fam._patterns = np.array(fam.patterns, dtype=int).reshape(-1, fam._kin.n)


def _validate(fam: MapFamily, b: int, rng: np.random.Generator, samples: int) -> bool:
    """Whether branch ``b`` of ``fam`` is singular: random configurations projected onto it."""
    kin = fam._kin
    ok = 0
    for _ in range(samples):
        q = np.zeros(fam.nq)
        q[kin.keep] = rng.uniform(-np.pi, np.pi, kin.n)
        P, conv = fam.project(q, b, iters=60)
        if conv:
            s = np.linalg.svd(kin.jac(P), compute_uv=False)
            conv = s[-1] <= FOOT_RATIO * s[0]
        ok += bool(conv)
    need = samples if not fam.related else max(1, samples // 2)
    return ok >= need


def _fit_closed_form(fam: MapFamily, rng: np.random.Generator) -> str | None:
    """A product-Fourier relation fitted to the members, kept only if independent points satisfy it."""
    from .discover import Family, _fit_relation, _relation_value

    if not fam.related or len(fam.related) > 4 or fam.count < 20:
        return None
    names = list(fam.joint_names)
    cols = [names.index(j) for j in fam.related]
    text, _, coef = _fit_relation(fam.members[:, cols], list(fam.related))
    if coef is None or text is None:
        return None
    # independent check: fresh points on the family (projected from random configurations)
    pts: list[np.ndarray] = []
    for i in range(40):
        q = np.zeros(fam.nq)
        q[fam._kin.keep] = rng.uniform(-np.pi, np.pi, fam._kin.n)
        P, ok = fam.project(q, i % len(fam.combos), iters=60)
        if ok:
            full = q.copy()
            full[fam._kin.keep] = P
            if fam.contains(full, 1e-6):
                pts.append(full[cols])
    if len(pts) < 8:
        return None
    val, scale = _relation_value(np.array(pts), coef)
    if not np.all(np.abs(val) <= 1e-7 * np.maximum(scale, 1e-300)):
        return None
    tmp = Family("tmp", {}, [], (), tuple(fam.related), [text], fam.dimension, fam.members[:, cols], 0.0, coef)
    try:
        return tmp.closed_form(4)
    except Exception:  # sympy could not simplify: keep the fitted sum
        return text


def build_families(kin: _Kin, joint_names: Sequence[str], Q: np.ndarray, min_members: int = 5,
                   seed: int = 0, validate_samples: int = 6, closed_forms: bool = True,
                   pin_spread: float = 1e-6) -> tuple[list[MapFamily], dict]:
    """Group singular configurations ``Q`` (N, nq full) into validated families (module docstring, step 4).

    Returns the families (named by member count) and counts for the notes."""
    arm = kin.arm
    Qr = Q[:, kin.keep]
    stats = {"members": len(Q), "corank_2": 0, "unassigned": 0, "dropped_branches": 0}
    if not len(Q):
        return [], stats
    A = analyse_members(arm, Qr, kin.frame)
    high = np.flatnonzero(A.corank != 1)
    stats["corank_2"] = int(len(high))
    groups, patterns = _role_groups(A, Qr, np.flatnonzero(A.corank == 1), pin_spread)
    ginfo, stray = _group_values(groups, patterns, Qr)
    rng = np.random.default_rng([seed, 7919])
    fams: list[MapFamily] = []
    for m in _merge_symmetric(ginfo):
        fam = _validated_family(kin, joint_names, Q, Qr, A, m, rng, validate_samples, stats)
        if fam is not None:
            fams.append(fam)
    fams = _absorb_few(fams, min_members)
    _merge_slices(fams, stats)
    # intersections (corank ≥ 2, or a pinned value few members share) join every family whose test they pass
    for i in list(high) + stray:
        hosts = [f for f in fams if f.contains(Q[i], 1e-5, roles=False)]
        for f in hosts:
            f.members = np.vstack([f.members, Q[i]])
        if not hosts:
            stats["unassigned"] += 1
    fams.sort(key=lambda f: (-f.count, tuple(f.pinned), f.related))
    for k, f in enumerate(fams):
        f.name = f"F{k + 1}"
        if closed_forms:
            f.closed_form = _fit_closed_form(f, rng)
    return fams, stats


def _role_groups(A, Qr: np.ndarray, c1: np.ndarray, pin_spread: float) -> tuple[dict[tuple, list[int]], dict]:
    """Corank-1 members grouped by (pinned joints, related joints).

    A joint is pinned only if its value is constant (to ``pin_spread`` rad) on every
    cluster of the group; a nearly normal joint whose value drifts (a relation that
    keeps it within a few mrad) is related. Also returns each group's role patterns."""
    groups0: dict[tuple, list[int]] = {}
    for i in c1:
        roles = A.roles[i]
        key = (tuple(np.flatnonzero(roles == 1)), tuple(np.flatnonzero(roles == 2)))
        groups0.setdefault(key, []).append(int(i))
    groups: dict[tuple, list[int]] = {}
    patterns: dict[tuple, set] = {}
    for (pin, rel), idx in groups0.items():
        idx_a = np.array(idx)
        demote = set()
        for k in pin:
            v = Qr[idx_a, k]
            lab = _circle_clusters(v, 0.05)
            for l in np.unique(lab):
                w = v[lab == l]
                if np.max(np.abs(wrap_angle(w - _circular_mean(w)))) > pin_spread:
                    demote.add(k)
        key = (tuple(k for k in pin if k not in demote), tuple(sorted(set(rel) | demote)))
        groups.setdefault(key, []).extend(idx)
        patterns.setdefault(key, set()).add(tuple(int(r) for r in A.roles[idx_a[0]]))
    return groups, patterns


def _group_values(groups: dict[tuple, list[int]], patterns: dict, Qr: np.ndarray) -> tuple[list[dict], list[int]]:
    """Per group the value sets of its pinned joints; members whose pinned value few others
    share (points where families cross) are set aside as strays."""
    ginfo = []
    stray: list[int] = []
    for (pin, rel), members in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1])):
        idx = np.array(members)
        keep = np.ones(len(idx), bool)
        for k in pin:
            lab = _circle_clusters(Qr[idx, k], 0.05)
            counts = np.bincount(lab)
            keep &= counts[lab] >= max(2, int(0.1 * len(idx)))
        stray.extend(int(i) for i in idx[~keep])
        idx = idx[keep]
        if not len(idx):
            continue
        vals = [_values(Qr[idx, k]) for k in pin]
        ginfo.append({"pin": pin, "rel": set(rel), "idx": idx, "vals": vals, "pat": patterns[(pin, rel)]})
    return ginfo, stray


def _merge_symmetric(ginfo: list[dict]) -> list[dict]:
    """Union of the groups with the same pinned joints whose values are related by symmetry."""
    parent = list(range(len(ginfo)))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in itertools.combinations(range(len(ginfo)), 2):
        ga, gb = ginfo[a], ginfo[b]
        if ga["pin"] != gb["pin"]:
            continue
        if all(_related_by_symmetry(va, vb) for va, vb in zip(ga["vals"], gb["vals"], strict=True)):
            parent[find(b)] = find(a)
    merged: dict[int, dict] = {}
    for g, info in enumerate(ginfo):
        m = merged.setdefault(find(g), {"pin": info["pin"], "rel": set(), "idx": [], "pat": set()})
        m["rel"] |= info["rel"]
        m["pat"] |= info["pat"]
        m["idx"].append(info["idx"])
    return list(merged.values())


def _validated_family(kin: _Kin, joint_names: Sequence[str], Q: np.ndarray, Qr: np.ndarray, A, m: dict,
                      rng: np.random.Generator, validate_samples: int, stats: dict) -> MapFamily | None:
    """The family of a merged group with only its validated branches (None: no branch holds)."""
    names_r = kin.arm.joint_names
    idx = np.concatenate(m["idx"])
    pin = list(m["pin"])
    rel = sorted(m["rel"] - set(pin))
    pinned = {names_r[k]: tuple(_values(Qr[idx, k])) for k in pin}
    pinned = _refine_pins(kin, Qr[idx], pin, pinned, names_r)
    combos = list(itertools.product(*pinned.values())) if pinned else [()]
    dim = int(np.bincount(A.dimension[idx]).argmax())
    pats = m["pat"]
    fam = MapFamily("?", kin, joint_names, pinned, combos, [names_r[k] for k in rel], dim, Q[idx], None, pats)
    good = [b for b in range(len(combos)) if _validate(fam, b, rng, validate_samples)]
    stats["dropped_branches"] += len(combos) - len(good)
    if not good:
        stats["unassigned"] += len(idx)
        return None
    if len(good) < len(combos):
        fam = MapFamily("?", kin, joint_names, pinned, [combos[b] for b in good], fam.related, dim, Q[idx], None, pats)
        # a pinned value used by no validated branch is dropped
        keep_vals = {j: tuple(sorted({c[p] for c in fam.combos})) for p, j in enumerate(pinned)}
        fam = MapFamily("?", kin, joint_names, keep_vals, fam.combos, fam.related, dim, Q[idx], None, pats)
    return fam


def _absorb_few(fams: list[MapFamily], min_members: int) -> list[MapFamily]:
    """Few-member families join a larger family whose test their members pass."""
    fams.sort(key=lambda f: -f.count)
    big = [f for f in fams if f.count >= min_members]
    small = [f for f in fams if f.count < min_members]
    out_small = []
    for f in small:
        rest = []
        for q in f.members:
            host = next((b for b in big if b.contains(q, 1e-5, roles=False) and (b.pinned or not f.pinned)), None)
            if host is not None:
                host.members = np.vstack([host.members, q])
                _add_patterns(host, f.patterns)
            else:
                rest.append(q)
        if rest:
            f.members = np.array(rest)
            out_small.append(f)
    return big + out_small


def _merge_slices(fams: list[MapFamily], stats: dict) -> None:
    """In place: a family pinned on a superset of another family's pins whose members all
    pass that family's test lies in its slice (a factor of the same reduced rank
    condition): one family, not two."""
    changed = True
    while changed:
        changed = False
        for f in sorted(fams, key=lambda f: f.count):
            host = next((h for h in fams if h is not f and h.pinned and set(h.pinned) < set(f.pinned)
                         and bool(np.all(h.contains(f.members, 1e-5, roles=False)))), None)
            if host is not None:
                if bool(np.all(f.contains(host.members, 1e-5, roles=False))):
                    host, f = f, host  # the same set: keep the description with more pins
                host.members = np.vstack([host.members, f.members])
                _add_patterns(host, f.patterns)
                fams.remove(f)
                stats["merged_slices"] = stats.get("merged_slices", 0) + 1
                changed = True
                break


# ------------------------------------------------------------------ search
def _targeted_search(kin: _Kin, few: Sequence[MapFamily], nq_full: int, seed, per: int) -> np.ndarray:
    """Restarts around the members of few-member families: their non-pinned joints perturbed
    (N(0, 0.3²) rad) and driven back onto {rank J < 6} with the pins held (:func:`.search._solve_one`).
    Returns the singular results as full configurations (σ_min/σ_max ≤ :data:`MEMBER_RATIO`)."""
    from .search import _solve_one

    rng = np.random.default_rng(seed)
    arm = kin.arm
    out = []
    for f in few:
        idx = np.array(sorted(set(range(kin.n)) - set(f._pin_red.tolist())), dtype=int)
        if not len(idx):
            continue
        for j in range(per):
            q0 = f.members[j % f.count][kin.keep].copy()
            q0[idx] += rng.normal(scale=0.3, size=len(idx))
            q = _solve_one(arm, q0, idx, kin.fid, kin.frame)
            sv = np.linalg.svd(kin.jac(q), compute_uv=False)
            if sv[-1] <= MEMBER_RATIO * sv[0]:
                full = np.zeros(nq_full)
                full[kin.keep] = np.where(kin.revolute, wrap_angle(q), q)
                out.append(full)
    return np.array(out).reshape(-1, nq_full)


def _robot_spec(arm: Arm, robot: str | None) -> str | None:
    """A :func:`~pnskit.robots.load_robot` spec that rebuilds exactly ``arm`` (same fingerprint), else None."""
    if robot is not None:
        return robot
    spec = _spec_from_source(arm)
    if spec is None:
        return None
    from ..robots import load_robot

    try:
        same = model_fingerprint(load_robot(spec)) == model_fingerprint(arm)
    except Exception:  # the source cannot be loaded here (moved file, missing package)
        same = False
    return spec if same else None


def _spec_from_source(arm: Arm) -> str | None:
    src = arm.source or ""
    if src.startswith("example-robot-data:"):
        from ..robots import ROBOTS

        erd = src.split(":", 1)[1]
        for key, (name, _, _) in ROBOTS.items():
            if name == erd:
                return key
        return None
    if src.lower().endswith(".urdf"):
        from ..arm import default_urdf_path

        try:
            if str(default_urdf_path()) == src:
                return "rtr6"
        except Exception:
            pass
        return src
    return None


def _search(mapped: Arm, spec: str | None, ids: np.ndarray, seed: int, frame: str, scheduler, workers: int):
    from .search import run_search, search_starts

    if spec is not None and (scheduler is not None or workers > 1):
        return run_search(spec, len(ids), seed, frame, workers=workers, scheduler=scheduler, first=int(ids[0]))
    return search_starts(mapped, ids, seed, frame)


def map_arm(
    arm: Arm,
    frame: str | None = None,
    starts: int = DEFAULT_STARTS,
    seed: int = 0,
    scheduler=None,
    progress: bool | Callable[[str], None] = True,
    locked_joints: Sequence[str] | None = None,
    target_coverage: float = 0.99,
    max_rounds: int = 3,
    min_members: int = 5,
    workers: int = 1,
    robot: str | None = None,
    closed_forms: bool = True,
    targeted: int = 20,
) -> SingularMap:
    """Map the singular set of a serial arm: families with membership tests and distances.

    Args:
        arm: the arm (a serial chain of 1-DOF joints, e.g. :func:`~pnskit.robots.load_robot`).
        frame: task frame whose Jacobian is mapped (default ``arm.end_frame``).
        starts: random starts per round (≥ 5; every fifth is held out for the coverage).
        seed: the search's seed; the same seed gives the same map, however the search is run.
        scheduler: a Dask scheduler address or ``distributed.Client``: the starts run there
            (the arm must be rebuildable from ``robot`` or its source: a known name or URDF path).
        progress: print one line per round (``True``), or a callable taking each line.
        locked_joints: joints to exclude; default: automatic (:func:`task_joints`).
        target_coverage: stop once this fraction of the held-out singular configurations is
            classified by the map.
        max_rounds: rounds of ``starts`` at most.
        min_members: families with fewer members try to join a larger one (and are flagged).
        workers: local processes for the search (needs a rebuildable arm, as ``scheduler``).
        robot: :func:`~pnskit.robots.load_robot` name or URDF path of ``arm`` (default: from its source).
        closed_forms: also try to fit (and independently check) closed forms of the conditions.
        targeted: restarts per few-member family, around its members with its pins held (0: none).

    Raises:
        TypeError: ``arm`` is not a pnskit Arm.
        InputError: unknown frame or locked joint (UnknownFrameError, UnknownJointError),
            ``starts < 5``, or a scheduler/workers without a way to rebuild the arm.

    Returns:
        the :class:`~pnskit.singularity.singular_map.SingularMap` (families named F1, F2, …
        by member count; ``meta`` holds the search size, rounds, held-out coverage, time, notes).

    Example:
        >>> smap = map_arm(load_robot("xarm7"))        # ~15–20 s on 2 cores
        >>> print(smap.describe()); smap.save("xarm7-map.json")
    """
    frame = _check_map_arguments(arm, frame, starts, target_coverage, max_rounds)
    seed, min_members, workers, targeted = (as_count(seed, "seed"), as_count(min_members, "min_members", 1),
                                            as_count(workers, "workers", 1), as_count(targeted, "targeted"))
    say = _progress_sink(progress)
    t0 = time.perf_counter()
    locked, notes = task_joints(arm, frame, locked_joints)
    import pinocchio as pin

    neutral = pin.neutral(arm.model)
    lock_values = [float(neutral[arm.joint_index(j)]) for j in locked]
    for n in notes:
        say(f"note: {n}")
    mapped, keep = reduce_arm(arm, locked, lock_values, frame)
    kin = _Kin(mapped, frame, keep, arm.nq)
    spec = spec_plain = _robot_spec(arm, robot)
    if (scheduler is not None or workers > 1) and spec is None:
        raise InputError("a scheduler or workers > 1 need robot= (a load_robot name or URDF path) to rebuild the arm")
    if spec is not None and locked:
        spec = f"{spec}#lock=" + ",".join(f"{j}:{v!r}" for j, v in zip(locked, lock_values, strict=True))
    train, held = [], []
    fams: list[MapFamily] = []
    stats: dict = {}
    coverage, rounds, total = 0.0, 0, 0
    for rnd in range(max_rounds):
        ids = np.arange(rnd * starts, (rnd + 1) * starts)
        res = _search(mapped, spec, ids, seed, frame, scheduler, workers)
        total += len(ids)
        rounds += 1
        Qf = _full_configurations(arm, res.configurations, keep, locked, lock_values)
        sing = res.ratios <= MEMBER_RATIO
        hold = (res.start_ids % 5) == 4
        train.append(Qf[sing & ~hold])
        held.append(Qf[sing & hold])
        Qt, Qh = np.vstack(train), np.vstack(held)
        fams, stats = build_families(kin, arm.joint_names, Qt, min_members=min_members, seed=seed,
                                     closed_forms=False)
        few = [f for f in fams if f.count < min_members]
        if few and targeted:
            # search where the map is unsure: restarts around the few members, pins held
            extra = _targeted_search(kin, few, arm.nq, [seed, rnd, 7], targeted)
            if len(extra):
                train.append(extra)
                Qt = np.vstack(train)
                fams, stats = build_families(kin, arm.joint_names, Qt, min_members=min_members, seed=seed,
                                             closed_forms=False)
        coverage = _coverage(fams, Qh)
        say(f"round {rnd + 1}: {total} starts, {len(Qt)} + {len(Qh)} held-out singular, "
            f"{len(fams)} families, held-out coverage {coverage:.1%} ({time.perf_counter() - t0:.1f} s)")
        if coverage >= target_coverage and all(f.count >= min_members for f in fams):
            break
    if closed_forms:
        rng = np.random.default_rng([seed, 104729])
        for f in fams:
            f.closed_form = _fit_closed_form(f, rng)
    few_names = [f.name for f in fams if f.count < min_members]
    if few_names:
        notes.append(f"few members (< {min_members}), to be confirmed: {', '.join(few_names)}")
    if stats.get("unassigned"):
        notes.append(f"{stats['unassigned']} singular configurations belong to no family")
    meta = {
        "starts": int(total), "seed": int(seed), "rounds": rounds, "starts_per_round": int(starts),
        "held_out": int(len(np.vstack(held))), "coverage": coverage, "target_coverage": target_coverage,
        "training_members": int(len(np.vstack(train))), "time_s": time.perf_counter() - t0,
        "notes": notes, "corank_2": int(stats.get("corank_2", 0)),
    }
    return SingularMap(arm, mapped, frame, fams, locked, lock_values, meta, robot=spec_plain)


def _check_map_arguments(arm, frame: str | None, starts: int, target_coverage: float, max_rounds: int) -> str:
    """The task frame (default ``arm.end_frame``) after checking :func:`map_arm`'s arguments."""
    if not isinstance(arm, Arm):
        raise InputTypeError(f"arm must be a pnskit Arm, got {type(arm).__name__}")
    frame = frame or arm.end_frame
    arm.frame_id(frame)
    as_count(starts, "starts (every fifth start is held out)", 5)
    as_real(target_coverage, "target_coverage", 0.0, 1.0, low_open=True)
    as_count(max_rounds, "max_rounds", 1)
    return frame


def _progress_sink(progress: bool | Callable[[str], None]) -> Callable[[str], None]:
    """Where :func:`map_arm`'s progress lines go: the callable, stdout, or nowhere."""
    if callable(progress):
        return progress
    if progress:
        return lambda s: print(s, flush=True)
    return lambda s: None


def _terminal_progress(arm: Arm, frame: str, path: Path) -> bool | Callable[[str], None]:
    """:func:`map_for`'s default progress: lines on stderr when it is a terminal (long work shows
    progress), nothing otherwise (logs and tests stay quiet)."""
    if not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty()):
        return False
    print(f"pnskit: mapping the singular set of {arm.model.name!r} at frame {frame!r} (first use; "
          f"seconds to a minute), to be kept in {path}", file=sys.stderr, flush=True)
    return lambda line: print(f"pnskit:   {line}", file=sys.stderr, flush=True)


def _full_configurations(arm: Arm, Qr: np.ndarray, keep, locked: Sequence[str], lock_values) -> np.ndarray:
    """Configurations of the reduced arm as full ones, the locked joints at their values."""
    Qf = np.zeros((len(Qr), arm.nq))
    Qf[:, keep] = Qr
    for j, v in zip(locked, lock_values, strict=True):
        Qf[:, arm.joint_index(j)] = v
    return Qf


def _coverage(fams: Sequence[MapFamily], Qh: np.ndarray) -> float:
    """Fraction of the held-out singular configurations ``Qh`` that some family contains."""
    if not len(Qh):
        return 0.0
    on = np.zeros(len(Qh), bool)
    for f in fams:
        on |= f.contains(Qh, 1e-6)
    return float(on.mean())


def map_cache_path(arm: Arm, frame: str | None = None, cache_dir=None, **kwargs) -> Path:
    """Where :func:`map_for` keeps the map:
    ``<cache_dir>/<fingerprint[:16]>-<frame>-<locked>[-seedS][-startsN].json``."""
    frame = frame or arm.end_frame
    locked = kwargs.get("locked_joints")
    tag = "auto" if locked is None else ("none" if not locked else "+".join(locked))
    extra = "".join(f"-{k}{kwargs[k]}" for k in ("seed", "starts") if k in kwargs)
    name = f"{model_fingerprint(arm)[:16]}-{re.sub(r'[^A-Za-z0-9_.]+', '_', frame)}-{tag}{extra}.json"
    return (Path(cache_dir) if cache_dir is not None else default_cache_dir()) / name


def map_for(arm: Arm, frame: str | None = None, cache_dir=None, refresh: bool = False, **kwargs) -> SingularMap:
    """The arm's map from the disk cache, computed (:func:`map_arm`) and stored on first use.

    The file is :func:`map_cache_path` (``cache_dir`` default
    :func:`~.singular_map.default_cache_dir`: ``$PNSKIT_MAP_CACHE`` or ``~/.cache/pnskit/maps``);
    ``kwargs`` go to :func:`map_arm` (``seed`` and ``starts`` are part of the file name). A file
    of another format version, or one that cannot be read, is replaced.

    Mapping takes seconds to a minute: unless ``progress`` is given, a terminal (stderr a tty) is
    told what is being mapped and where it is kept, then one line per round; elsewhere it is quiet."""
    frame = frame or arm.end_frame
    path = map_cache_path(arm, frame, cache_dir, **kwargs)
    if path.is_file() and not refresh:
        try:
            return SingularMap.load(path, arm)
        except (ValueError, KeyError, json.JSONDecodeError):  # another version or a damaged file: remap
            pass
    if "progress" not in kwargs:
        kwargs["progress"] = _terminal_progress(arm, frame, path)
    m = map_arm(arm, frame=frame, **kwargs)
    m.save(path)
    return m
