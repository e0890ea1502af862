"""Throughput of pnskit.singularity.min_singular_values vs a per-configuration Pinocchio loop.

Measures configurations/s for
* the batched path (compiled kernel: Jacobian, Gram matrix and Laguerre's λ_min per
  configuration, the compiled SVD of J near singular configurations) on one thread,
  on 2 numba threads, and in 2 single-threaded processes;
* the baseline: pinocchio.computeFrameJacobian + numpy.linalg.svd per configuration,
  in one process and in 2 processes;
on uniform random configurations of the RTR⁶ arm, and (batched) on a near-singular
set (members of the complete map), where every row takes the LAPACK fallback.
It also records the worst disagreement with the per-configuration SVD.

Writes benchmarks/results/bench_min_singular_values.json and .md.
Usage: .venv/bin/python benchmarks/bench_min_singular_values.py [--n 400000]
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from _common import run_metadata

RESULTS = Path(__file__).resolve().parent / "results"


@functools.lru_cache(maxsize=1)
def _arm():
    from pnskit.arm import load_arm

    return load_arm()


def batched(Q: np.ndarray, threads: int = 1) -> float:
    """Seconds for min_singular_values on Q, on ``threads`` numba threads (1: the serial kernel)."""
    import numba

    from pnskit.singularity import min_singular_values

    arm = _arm()
    numba.set_num_threads(max(threads, 1))
    min_singular_values(arm, Q[:100], parallel=threads > 1)  # warm-up (builds the chain cache)
    t = time.perf_counter()
    min_singular_values(arm, Q, parallel=threads > 1)
    return time.perf_counter() - t


def batched_2threads(Q: np.ndarray) -> float:
    return batched(Q, 2)


def batched_cpu(Q: np.ndarray) -> float:
    """CPU seconds of this process for the single-threaded call (what an idle core would take:
    on a shared machine the wall clock also counts the time other processes hold the core)."""
    from pnskit.singularity import min_singular_values

    arm = _arm()
    t = time.process_time()
    min_singular_values(arm, Q, parallel=False)
    return time.process_time() - t


def pin_loop(Q: np.ndarray) -> float:
    import pinocchio as pin

    arm = _arm()
    model, data = arm.model, arm.model.createData()
    fid = arm.frame_id("E")
    ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    out = np.empty(len(Q))
    t = time.perf_counter()
    for i, q in enumerate(Q):
        J = pin.computeFrameJacobian(model, data, q, fid, ref)
        out[i] = np.linalg.svd(J, compute_uv=False)[-1]
    return time.perf_counter() - t


def _timed_worker(args) -> float:
    """Worker: build the arm and its data first, start at the agreed wall-clock time, return the end time."""
    which, n, seed, t0 = args
    arm = _arm()
    Q = arm.random_configuration(np.random.default_rng(seed), n)
    fn = batched if which == "batched" else pin_loop
    fn(Q[:200])  # warm-up
    while time.time() < t0:
        time.sleep(0.001)
    fn(Q)
    return time.time()


def two_processes(which: str, n_total: int) -> float:
    """Wall-clock seconds for 2 processes to do n_total configurations (n_total/2 each, started together)."""
    with ProcessPoolExecutor(2) as pool:
        t0 = time.time() + 3.0
        ends = list(pool.map(_timed_worker, [(which, n_total // 2, s, t0) for s in (1, 2)]))
    return max(ends) - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=400_000, help="configurations for the batched path")
    ap.add_argument("--n-loop", type=int, default=40_000, help="configurations for the Pinocchio loop")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from pnskit.singularity import min_singular_values
    from pnskit.singularity.complete import COMPLETE

    arm = _arm()
    from pnskit import kernel

    kernel.warmup()
    rng = np.random.default_rng(0)
    Q = arm.random_configuration(rng, args.n)
    Ql = Q[: args.n_loop]
    Qs = np.vstack([m.sample(max(args.n // 200 // len(COMPLETE), 100), 1) for m in COMPLETE])

    best = lambda f, X: min(f(X) for _ in range(args.repeat))  # noqa: E731
    rows = {
        "batched_1thread": args.n / best(batched, Q),
        "batched_1thread_cpu_time": args.n / best(batched_cpu, Q),
        "batched_2threads": args.n / best(batched_2threads, Q),
        "batched_2proc_1thread_each": args.n / min(two_processes("batched", args.n) for _ in range(args.repeat)),
        "pinocchio_loop_1proc": args.n_loop / best(pin_loop, Ql),
        "pinocchio_loop_2proc": args.n_loop / min(two_processes("loop", args.n_loop) for _ in range(args.repeat)),
        "batched_1proc_near_singular": len(Qs) / best(batched, Qs),
    }
    # accuracy against the per-configuration SVD
    check = np.vstack([Q[:20000], Qs])
    ref = np.array([np.linalg.svd(arm.jacobian(q), compute_uv=False)[-1] for q in check])
    err = float(np.abs(min_singular_values(arm, check) - ref).max())
    result = {
        "configurations_per_second": rows,
        "speedup_1thread": rows["batched_1thread"] / rows["pinocchio_loop_1proc"],
        "scaling_2threads": rows["batched_2threads"] / rows["batched_1thread"],
        "scaling_2proc": rows["batched_2proc_1thread_each"] / rows["batched_1thread"],
        "max_abs_error_vs_svd": err,
        "n_batched": args.n,
        "n_loop": args.n_loop,
        "n_near_singular": len(Qs),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "load": os.getloadavg()},
        "note": "best of --repeat runs; the machine may be shared (load average above), so numbers are noisy",
        "meta": run_metadata(),
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_min_singular_values.json").write_text(json.dumps(result, indent=2))
    md = ["# min_singular_values throughput (RTR⁶ arm, frame E)", "", "| path | configurations/s |", "|---|---|"]
    md += [f"| {k} | {v:,.0f} |" for k, v in rows.items()]
    md += ["", f"speed-up over the Pinocchio loop (1 thread): {result['speedup_1thread']:.1f}×; "
           f"scaling of the batched path on 2 threads: {result['scaling_2threads']:.2f}×, "
           f"in 2 processes: {result['scaling_2proc']:.2f}×; "
           f"max |σ_min − σ_min(SVD)| = {err:.1e} over {len(check)} configurations "
           f"(incl. {len(Qs)} singular ones); load average {os.getloadavg()[0]:.2f}."]
    (RESULTS / "bench_min_singular_values.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
