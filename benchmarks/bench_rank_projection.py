"""Per-call cost of the distance to a mapped family (eq. 9, :func:`pnskit.kernel.rank_distance_into`),
the control loop's single-configuration query, per family of the Panda, xArm7, Z1 and UR5 maps.

Configurations (seeded, per family): ``--near`` members of the family moved 0.01–0.3 rad in a
random direction (the control loop near the family) and ``--far`` uniform ones within the joint
limits; the query radius is 0.3 rad (d_safe), the constants those of the control loop
(``PROJECT_ITERS``, ``REFINE``, ``TANGENT_TOL``, ``SEED_RADIUS`` of ``singular_map``).

Timed per configuration (``perf_counter_ns``, the median of ``--repeat`` calls):

* ``call``: ``MapFamily.distance_into(q, 0.3, off)``, the Python entry (numba's dispatch of 19
  arguments included);
* ``kernel``: the compiled work alone, one call on ``--batch`` copies of q divided by the copy count
  (the fused control step calls the kernel from compiled code, without the dispatch).

p50 / p99 over the configurations of a family, and the mean J + SVD evaluations per call.
Wall-clock times on a shared machine are noisy. ``--save FILE`` writes the numbers (JSON);
``--before FILE`` prints them beside an earlier run's (e.g. of the previous commit).
Usage: ``python bench_rank_projection.py [--near N] [--far N] [--save F] [--before F]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

ARMS = ("panda", "xarm7", "z1", "ur5")
RADIUS = 0.3


def _configs(arm, fam, rng, near, far):
    mem = np.asarray(fam.members, float)
    base = mem[rng.integers(0, len(mem), near)]
    u = rng.normal(size=base.shape)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    Q = base + u * rng.uniform(0.01, 0.3, (near, 1))
    R = arm.lower + (arm.upper - arm.lower) * rng.random((far, arm.nq))
    return np.ascontiguousarray(np.vstack([Q, R]))


def _kernel_args(fam, Q, radius):
    from pnskit.singularity.singular_map import PROJECT_ITERS, REFINE, SEED_RADIUS, TANGENT_TOL

    kin = fam._kin
    N = Q.shape[0]
    return (Q, np.full(N, radius), kin.chain, fam._keep64, kin.revolute, fam._pin64, fam._combo_k, fam._rel64,
            fam.codim, PROJECT_ITERS, 0.25, REFINE, TANGENT_TOL, SEED_RADIUS, -1, np.empty(N),
            np.empty((N, Q.shape[1])), np.empty(N, np.int64), np.empty((N, kin.n)))


def _family_times(fam, Q, repeat, batch):
    from pnskit.kernel import rank_distance_into

    off = np.empty(Q.shape[1])
    call, kern, evals = [], [], []
    clock = time.perf_counter_ns
    for q in Q:
        q = np.ascontiguousarray(q)
        fam.distance_into(q, RADIUS, off)
        ts = []
        for _ in range(repeat):
            t0 = clock()
            fam.distance_into(q, RADIUS, off)
            ts.append(clock() - t0)
        call.append(np.median(ts) / 1e3)
        args = _kernel_args(fam, np.ascontiguousarray(np.repeat(q[None], batch, 0)), RADIUS)
        ts = []
        for _ in range(repeat):
            t0 = clock()
            n = rank_distance_into(*args)
            ts.append(clock() - t0)
        kern.append(np.median(ts) / 1e3 / batch)
        evals.append(n / batch)
    return np.array(call), np.array(kern), float(np.mean(evals))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--near", type=int, default=200)
    ap.add_argument("--far", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--batch", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--save", help="write the numbers to this JSON file")
    ap.add_argument("--before", help="a --save file of an earlier run, printed beside")
    args = ap.parse_args()
    import os

    import pnskit
    from pnskit.avoidance.defaults import map_for_arm

    before = json.loads(open(args.before).read()) if args.before else {}
    rows = {}
    print(f"radius {RADIUS} rad, {args.near} near + {args.far} uniform configurations per family; load "
          f"{os.getloadavg()[0]:.2f}; times in µs")
    print(f"{'family':12s} {'evals':>6s} {'call p50':>9s} {'call p99':>9s} {'kernel p50':>11s} {'kernel p99':>11s}"
          + ("   before: call p50/p99, kernel p50/p99" if before else ""))
    for ai, name in enumerate(ARMS):
        arm = pnskit.load_robot(name)
        smap = map_for_arm(arm)
        for fi, fam in enumerate(smap.families):
            Q = _configs(arm, fam, np.random.default_rng(args.seed + 100 * ai + fi), args.near, args.far)
            call, kern, ev = _family_times(fam, Q, args.repeat, args.batch)
            key = f"{name}/{fam.name}"
            r = {"evals": ev, "call_p50": float(np.percentile(call, 50)), "call_p99": float(np.percentile(call, 99)),
                 "kernel_p50": float(np.percentile(kern, 50)), "kernel_p99": float(np.percentile(kern, 99))}
            rows[key] = r
            line = (f"{key:12s} {ev:6.2f} {r['call_p50']:9.1f} {r['call_p99']:9.1f} {r['kernel_p50']:11.1f} "
                    f"{r['kernel_p99']:11.1f}")
            b = before.get(key)
            if b:
                line += (f"   {b['call_p50']:.1f}/{b['call_p99']:.1f}, {b['kernel_p50']:.1f}/{b['kernel_p99']:.1f}"
                         f" (kernel p50 ×{b['kernel_p50'] / max(r['kernel_p50'], 1e-9):.2f})")
            print(line, flush=True)
    if args.save:
        with open(args.save, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
