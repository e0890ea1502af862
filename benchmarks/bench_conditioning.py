"""What d ≥ d_circ says about σ_min/σ_max, per manifold of the map (eq. 9 against the SVD of J).

For each family of the complete map: random members p (free joints inside the limits), a random
unit direction u in joint space (TR, TL, WP excluded: they change no singular value), and the
point q on the ray p + λu where the distance of eq. (9) to the *whole* map equals d_circ exactly
(bisection on λ). Printed and written to ``results/bench_conditioning.{md,json}``: the smallest,
1st-percentile and median σ_min/σ_max over those points — i.e. how ill-conditioned J may still
be at the sphere's circumvention distance, which is why the conditioning guard exists.

Usage: ``python bench_conditioning.py [--samples N] [--d-circ D]``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from _common import run_metadata

RESULTS = Path(__file__).parent / "results"


def main() -> None:
    from pnskit import load_arm
    from pnskit.avoidance import DEFAULT_D_CIRC, SingularityDistance
    from pnskit.singularity import COMPLETE

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("--d-circ", type=float, default=DEFAULT_D_CIRC)
    args = ap.parse_args()
    arm = load_arm()
    sd = SingularityDistance()
    rng = np.random.default_rng(0)
    rows, raw = [], {}
    moving = [arm.joint_index(j) for j in ("SH", "UA", "EL", "LA", "WT")]
    for fam in COMPLETE:
        ratios = []
        for _ in range(args.samples):
            p = fam.sample(1, rng)[0]
            u = np.zeros(8)
            u[moving] = rng.normal(size=5)
            u /= np.linalg.norm(u)
            lo, hi = 0.0, 1.0
            if sd(p + hi * u)[1] < args.d_circ:
                continue  # the ray stays near the map (another family): skip
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if sd(p + mid * u)[1] < args.d_circ else (lo, mid)
            s = arm.singular_values(p + hi * u)
            ratios.append(s[-1] / s[0])
        r = np.array(ratios)
        raw[fam.name] = r.tolist()
        rows.append((fam.name, len(r), r.min(), np.percentile(r, 1), np.median(r)))
        print(f"{fam.name:4s} n={len(r):3d}  min {r.min():.2e}  p1 {np.percentile(r, 1):.2e}  "
              f"median {np.median(r):.2e}", flush=True)
    meta = run_metadata(samples=args.samples, d_circ=args.d_circ)
    md = [f"Measured {meta['measured']} on {meta['machine']}, commit {meta['commit']}; {args.samples} rays per "
          f"family, d = d_circ = {args.d_circ} rad.", "",
          "| manifold | points | min σmin/σmax | 1st percentile | median |", "|---|---|---|---|---|"]
    md += [f"| {n} | {k} | {a:.2e} | {b:.2e} | {c:.2e} |" for n, k, a, b, c in rows]
    all_r = np.concatenate([np.array(v) for v in raw.values()])
    md += ["", f"Over all families: min {all_r.min():.2e}, median {np.median(all_r):.2e}."]
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_conditioning.md").write_text("\n".join(md) + "\n")
    (RESULTS / "bench_conditioning.json").write_text(json.dumps({"meta": meta, "ratios": raw}))
    print("\n".join(md))


if __name__ == "__main__":
    main()
