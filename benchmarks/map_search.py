"""The acceptance run of the numerical mapper: ≥ 2,000 random starts on the RTR⁶ arm,
classified against Table 1 and the complete map, plus discovery on UR5 and Panda.

Writes benchmarks/results/map_search.json and .md.
Usage: .venv/bin/python benchmarks/map_search.py [--starts 2000] [--workers 2] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from _common import run_metadata

RESULTS = Path(__file__).resolve().parent / "results"


def _families(fams):
    from pnskit.singularity.discover import angle_text

    return [
        {
            "name": f.name,
            "dimension": f.dimension,
            "pinned": {j: [angle_text(v) for v in vals] for j, vals in f.pinned.items()},
            "related": list(f.related),
            "relations": f.relations,
            "closed_form": f.closed_form(),
            "free": list(f.free),
            "members": f.count,
            "branches": len(f.branches),
        }
        for f in fams
    ]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--starts", type=int, default=2000)
    ap.add_argument("--starts-other", type=int, default=400, help="starts for UR5 and Panda")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    from pnskit.robots import load_robot
    from pnskit.singularity import PUBLISHED, discover, relative_min_singular_values
    from pnskit.singularity.complete import COMPLETE
    from pnskit.singularity.search import run_search

    out: dict = {"seed": args.seed, "workers": args.workers}
    t = time.perf_counter()
    res = run_search("rtr6", args.starts, args.seed, workers=args.workers)
    elapsed = time.perf_counter() - t
    arm = load_robot("rtr6")
    S = res.singular_configurations
    names_pub = [[m.name for m in PUBLISHED if m.contains(q, 1e-6)] for q in S]
    names_comp = [[m.name for m in COMPLETE if m.contains(q, 1e-6)] for q in S]
    per_family = {m.name: int(sum(m.name in n for n in names_comp)) for m in COMPLETE}
    only_new = int(sum(1 for a, b in zip(names_pub, names_comp, strict=True) if b and not a))
    fams = discover(arm, configurations=S)
    verify = {m.name: float(relative_min_singular_values(arm, m.sample(200, 7)).max()) for m in COMPLETE}
    out["rtr6"] = {
        "starts": args.starts,
        "converged_singular": int(len(S)),
        "worst_ratio_kept": float(res.ratios[res.singular].max()) if len(S) else None,
        "fraction_classified_published": float(np.mean([bool(n) for n in names_pub])),
        "fraction_classified_complete": float(np.mean([bool(n) for n in names_comp])),
        "members_only_in_missing_families": only_new,
        "members_per_family": per_family,
        "verification_worst_ratio_200_samples": verify,
        "seconds": elapsed,
        "families": _families(fams),
    }
    print(json.dumps({k: v for k, v in out["rtr6"].items() if k != "families"}, indent=2, ensure_ascii=False))
    for robot in ("ur5", "panda"):
        t = time.perf_counter()
        r = run_search(robot, args.starts_other, args.seed, workers=args.workers)
        a = load_robot(robot)
        fams = discover(a, frame=r.frame, configurations=r.singular_configurations)
        out[robot] = {"starts": args.starts_other, "frame": r.frame, "converged_singular": int(r.singular.sum()),
                      "seconds": time.perf_counter() - t, "families": _families(fams)}
        for f in fams:
            print(robot, f.describe())
    RESULTS.mkdir(exist_ok=True)
    out["meta"] = run_metadata(seed=args.seed, workers=args.workers)
    (RESULTS / "map_search.json").write_text(json.dumps(out, indent=2, ensure_ascii=False))
    md = [f"# Numerical singularity map (seed {args.seed}, {args.workers} workers)", "",
          f"RTR⁶: {args.starts} starts, {len(S)} converged to σ_min/σ_max ≤ 1e-8 in {elapsed:.0f} s.",
          f"Classified by Table 1: {out['rtr6']['fraction_classified_published']:.1%}; "
          f"by COMPLETE: {out['rtr6']['fraction_classified_complete']:.1%}; "
          f"{only_new} members lie only on families Table 1 lacks.", "",
          "| family | members | worst σ_min/σ_max on 200 samples |", "|---|---|---|"]
    md += [f"| {k} | {per_family[k]} | {verify[k]:.1e} |" for k in per_family]
    for robot in ("rtr6", "ur5", "panda"):
        md += ["", f"## Families found on {robot}", "",
               "| family | dim | pinned | related: relation | free | members |", "|---|---|---|---|---|---|"]
        for f in out[robot]["families"]:
            pins = "; ".join(f"{j}∈{{{', '.join(v)}}}" for j, v in f["pinned"].items()) or "-"
            relation = f["closed_form"] or "; ".join(f["relations"])
            rel = (", ".join(f["related"]) + ": " + relation) if f["related"] else "-"
            free = ", ".join(f["free"]) or "-"
            md.append(f"| {f['name']} | {f['dimension']} | {pins} | {rel} | {free} | {f['members']} |")
    (RESULTS / "map_search.md").write_text("\n".join(md) + "\n")
    print("\n".join(md[:8]))


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
