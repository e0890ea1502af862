"""Does the multi-start search of the numerical map's distance miss near singular points, and at what cost?

The measurement of :mod:`pnskit.kernel.rank_projection` ("Several starts"): for every family with
related joints of the Z1, UR5, Panda and xArm7 maps, ``--samples`` seeded configurations 0.05–0.6 rad
from a member (a random direction of the related joints; one generator per arm, seed 2). The
reference distance is a dense multi-start search: the projection (bail off) from q and from
q ± ρ e_r for ρ in 0.1, 0.2, 0.3, 0.45, 0.6, 0.8 along every related joint, the nearest foot point
kept. Among the configurations whose reference is within 0.27 rad (0.9 of the 0.3 rad zone), counted:
the single start (``seed_radius`` 0) and the search (``MapFamily.distance``, radius 0.35) reporting
more than 0.3 rad. Per family also the J + SVD evaluations per query (p50 / p90 / max, the count the
kernel returns; deterministic, unlike wall time).

``--save FILE`` writes the search's distances (JSON); ``--before FILE`` compares with an earlier run's:
how many changed, and the largest change farther and nearer [rad].
Usage: ``python bench_map_starts.py [--samples N] [--save F] [--before F]``.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

ARMS = ("z1", "ur5", "panda", "xarm7")
RHOS = (0.1, 0.2, 0.3, 0.45, 0.6, 0.8)
RADIUS = 0.35


def _configs(arm, fam, rng, n):
    rel = fam._keep64[fam._rel64]
    Q = []
    for _ in range(n):
        p = fam.members[rng.integers(len(fam.members))].copy()
        w = np.zeros(arm.nq)
        w[rel] = rng.normal(size=len(rel))
        Q.append(p + rng.uniform(0.05, 0.6) * w / np.linalg.norm(w))
    return np.ascontiguousarray(Q)


def _reference(fam, q):
    """The dense multi-start search's distance [rad] (inf if no start converged)."""
    from pnskit.kernel import rank_projection as rp
    from pnskit.singularity.singular_map import PROJECT_ITERS, REFINE, TANGENT_TOL

    kin = fam._kin
    n, nr = len(fam._keep64), len(fam._rel64)
    ws = rp._workspace(n, nr)
    hist = np.empty(PROJECT_ITERS)
    P = np.empty(n)
    off = np.empty(len(q))
    best = np.inf
    starts = [(-1, 0.0)] + [(k // 2, rho if k % 2 == 0 else -rho) for rho in RHOS for k in range(2 * nr)]
    for joint, step in starts:
        if rp._project(q, 0, kin.chain, fam._keep64, kin.revolute, fam._pin64, fam._combo_k, fam._rel64, fam.codim,
                       PROJECT_ITERS, 0.25, np.inf, REFINE, TANGENT_TOL, P, ws, hist, joint, step):
            best = min(best, rp._foot_distance(q, P, fam._keep64, kin.revolute, off))
    return best


def _evaluations(fam, Q, radius):
    from pnskit.kernel import rank_distance_into
    from pnskit.singularity.singular_map import PROJECT_ITERS, REFINE, SEED_RADIUS, TANGENT_TOL

    kin = fam._kin
    out = []
    for q in Q:
        out.append(rank_distance_into(q.reshape(1, -1).copy(), np.array([radius]), kin.chain, fam._keep64,
                                      kin.revolute, fam._pin64, fam._combo_k, fam._rel64, fam.codim, PROJECT_ITERS,
                                      0.25, REFINE, TANGENT_TOL, SEED_RADIUS, -1, np.empty(1), np.empty((1, fam.nq)),
                                      np.empty(1, np.int64), np.empty((1, kin.n))))
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=300, help="configurations per family")
    ap.add_argument("--save", default=None)
    ap.add_argument("--before", default=None)
    args = ap.parse_args()
    from pnskit.avoidance.defaults import map_for_arm
    from pnskit.robots import load_robot
    from pnskit.singularity.singular_map import PROJECT_ITERS, REFINE, TANGENT_TOL

    saved: dict[str, list[float]] = {}
    zone = single = search = 0
    evals = []
    for name in ARMS:
        arm = load_robot(name)
        rng = np.random.default_rng(2)
        for fam in map_for_arm(arm).families:
            if not len(fam._rel64):
                continue
            Q = _configs(arm, fam, rng, args.samples)
            truth = np.array([_reference(fam, q) for q in Q])
            near = truth < 0.27
            d = fam.distance(Q, radius=RADIUS)[0]
            d1 = fam._run(Q, np.full(len(Q), RADIUS), PROJECT_ITERS, 0.25, REFINE, TANGENT_TOL, -1, seed_radius=0.0)[0]
            ev = _evaluations(fam, Q, RADIUS)
            evals.append(ev)
            zone += int(near.sum())
            single += int((d1[near] > 0.3).sum())
            search += int((d[near] > 0.3).sum())
            saved[f"{name}/{fam.name}"] = [float(x) for x in d]
            print(f"{name} {fam.name} (R {len(fam._rel64)}, {len(fam.combos)} branches): {near.sum()} within 0.27 rad; "
                  f"> 0.3 rad: single start {(d1[near] > 0.3).sum()}, search {(d[near] > 0.3).sum()}; evaluations "
                  f"p50 / p90 / max {np.percentile(ev, 50):.0f} / {np.percentile(ev, 90):.0f} / {ev.max()}", flush=True)
    ev = np.concatenate(evals)
    print(f"all: {zone} within 0.27 rad; > 0.3 rad: single start {single}, search {search}; evaluations "
          f"p50 / p90 / max {np.percentile(ev, 50):.0f} / {np.percentile(ev, 90):.0f} / {ev.max()}, "
          f"mean {ev.mean():.2f}")
    if args.save:
        with open(args.save, "w") as f:
            json.dump(saved, f)
    if args.before:
        with open(args.before) as f:
            before = json.load(f)
        changed, farther, nearer = 0, 0.0, 0.0
        for key, now in saved.items():
            a, b = np.array(before[key]), np.array(now)
            same = (a == b) | (np.isinf(a) & np.isinf(b))
            changed += int((~same).sum())
            diff = np.where(same, 0.0, b - a)
            farther = max(farther, float(np.nanmax(diff)))
            nearer = min(nearer, float(np.nanmin(diff)))
        print(f"against {args.before}: {changed} distances changed, farthest by {farther:.3g} rad, "
              f"nearest by {-nearer:.3g} rad")


if __name__ == "__main__":
    main()
