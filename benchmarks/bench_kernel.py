"""Per-call cost of the compiled kernel (pnskit.kernel) against LAPACK and Pinocchio.

Median µs per call from Python (batches of calls; the median over batches of the wall
clock and, separately, of this process's CPU time — on a shared machine the wall clock also
counts the time other processes hold the core, the CPU time does not) of
* the SVD of a 6×8 Jacobian of the RTR⁶ arm: kernel ``small_svd`` and ``singular_values``
  vs LAPACK ``dgesvd`` through scipy (as the solver calls it) and ``numpy.linalg.svd``;
* ``pns_core`` (SVD + eqs. 12–13 + particular solution + null-space optimum);
* the compiled Jacobian vs ``pinocchio.computeFrameJacobian`` (LOCAL_WORLD_ALIGNED);
* ``step_core`` (Jacobian + pns_core, tuple of arrays) and ``step_into`` (one buffer);
and the same kernels looped inside compiled code (no Python call or boxing: the compiled
floor), plus the time of ``warmup()`` in a fresh process with an empty cache (cold compile)
and with the cache filled (warm load).

Writes benchmarks/results/bench_kernel.json and .md.
Usage: .venv/bin/python benchmarks/bench_kernel.py [--repeat 20000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_results  # noqa: E402

_CHILD = "import time; t=time.perf_counter(); import pnskit.kernel as K; w=K.warmup(); print(time.perf_counter()-t, w)"


def _fresh_process(cache_dir: str) -> tuple[float, float]:
    """(import + warmup, warmup alone) seconds in a fresh interpreter using ``cache_dir``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, check=True)
    total, warm = map(float, out.stdout.split())
    return total, warm


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=3, help="independent medians; the smallest is reported")
    args = ap.parse_args()

    import pinocchio as pin
    import scipy.linalg.lapack as lapack
    from numba import njit

    import pnskit
    from pnskit import kernel as K
    from pnskit.kernel.chain import fk_into

    K.warmup()
    arm = pnskit.load_arm()
    fid = arm.frame_id("E")
    ck = K.ChainKernel.from_model(arm.model, fid)
    chain = ck.chain
    q = arm.random_configuration(np.random.default_rng(1))
    J = arm.jacobian(q)
    JT = J.T
    lwork = int(lapack.dgesvd_lwork(8, 6, compute_uv=1, full_matrices=1)[0])
    x = np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    w = np.ones(8)
    none = np.empty(0)
    floor = K.SIGMA_FLOOR
    buf = np.empty(K.step_layout(8)["size"][0])
    sb = K.StepBuffer(8)
    model, data = arm.model, arm.data
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    @njit
    def floor_svd(J, n):
        U = np.empty((6, 6))
        s = np.empty(6)
        V = np.empty((8, 8))
        for _ in range(n):
            K.svd_into(J, True, U, s, V)
        return s[0]

    @njit
    def floor_jac(q, chain, n):
        J = np.empty((6, 8))
        pos = np.empty(3)
        rot = np.empty((3, 3))
        for _ in range(n):
            fk_into(q, chain, J, pos, rot)
        return J[0, 0]

    @njit
    def floor_step(q, chain, x, none, w, buf, n):
        acc = 0.0
        for _ in range(n):
            acc += K.chain_step_into(q, chain, x, 1e-3, 1e-300, none, w, True, buf)
        return acc

    n_in = 20000
    floor_svd(J, 10)
    floor_jac(q, chain, 10)
    floor_step(q, chain, x, none, w, buf, 10)

    def timed(fn, calls: int, rounds: int = 15) -> tuple[float, float]:
        """(wall, CPU) seconds per call: medians over ``rounds`` batches of ``calls`` calls."""
        walls, cpus = [], []
        for _ in range(rounds):
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in range(calls):
                fn()
            walls.append((time.perf_counter() - t0) / calls)
            cpus.append((time.process_time() - c0) / calls)
        return float(np.median(walls)), float(np.median(cpus))

    cases = [
        ("small_svd 6×8 (U, s, V)", "kernel", lambda: K.small_svd(J)),
        ("singular_values 6×8", "kernel", lambda: K.singular_values(J)),
        ("dgesvd 6×8 full (scipy.linalg.lapack)", "LAPACK",
         lambda: lapack.dgesvd(JT, compute_uv=1, full_matrices=1, lwork=lwork)),
        ("numpy.linalg.svd 6×8 full", "LAPACK", lambda: np.linalg.svd(J)),
        ("pns_core (tuple of 12)", "kernel", lambda: K.pns_core(J, x, 1e-3, floor, none, w, True)),
        ("Jacobian, ChainKernel.jacobian", "kernel", lambda: ck.jacobian(q)),
        ("Jacobian, chain_jacobian direct", "kernel", lambda: K.chain_jacobian(q, chain)),
        ("computeFrameJacobian LWA", "Pinocchio", lambda: pin.computeFrameJacobian(model, data, q, fid, lwa)),
        ("step_core (Jacobian + pns_core, tuple of 13)", "kernel", lambda: ck.step_core(q, x, 1e-3, none, w, True)),
        ("step_into (Jacobian + pns_core, one buffer)", "kernel",
         lambda: K.chain_step_into(q, chain, x, 1e-3, floor, none, w, True, buf)),
        ("ChainKernel.step into a StepBuffer (named views)", "kernel",
         lambda: ck.step(q, x, 1e-3, none, w, True, sb)),
        ("SVD 6×8, looped inside compiled code", "kernel (no Python call)", lambda: floor_svd(J, n_in)),
        ("Jacobian, looped inside compiled code", "kernel (no Python call)", lambda: floor_jac(q, chain, n_in)),
        ("step_into, looped inside compiled code", "kernel (no Python call)",
         lambda: floor_step(q, chain, x, none, w, buf, n_in)),
    ]
    rows = []
    for name, impl, fn in cases:
        inner = "compiled code" in name
        calls = 1 if inner else max(args.repeat // 15, 100)
        best = min((timed(fn, calls) for _ in range(args.rounds)), key=lambda t: t[1])
        wall, cpu = (best[0] / n_in, best[1] / n_in) if inner else best
        rows.append({"case": name, "impl": impl, "wall_us": round(wall * 1e6, 2), "cpu_us": round(cpu * 1e6, 2)})
        print(f"{name:50s} wall {wall * 1e6:8.2f} µs   CPU {cpu * 1e6:8.2f} µs", flush=True)

    with tempfile.TemporaryDirectory() as d:
        cold_total, cold = _fresh_process(d)
        warm = [_fresh_process(d) for _ in range(3)]
    warm_total = min(a for a, _ in warm)
    warm_only = min(b for _, b in warm)
    rows.append({"case": "warmup() cold: compile all (empty cache, fresh process) [s]", "impl": "numba",
                 "wall_us": round(cold, 2)})
    rows.append({"case": "warmup() warm: load the cache (fresh process) [s]", "impl": "numba",
                 "wall_us": round(warm_only, 3)})
    rows.append({"case": "import pnskit.kernel + warmup(), warm [s]", "impl": "numba", "wall_us": round(warm_total, 3)})
    print(f"warmup cold {cold:.2f} s (with import {cold_total:.2f} s); "
          f"warm {warm_only:.3f} s (with import {warm_total:.3f} s)")
    md = write_results(
        "bench_kernel", rows, "Compiled kernel: median µs per call (RTR⁶ arm, 6×8 Jacobian)",
        ["case", "impl", "wall_us", "cpu_us"],
        extra={"repeat": args.repeat, "rounds": args.rounds, "load_average": os.getloadavg(),
               "note": "per case the round with the smallest CPU median; the machine is shared, so wall "
                       "numbers are noisy; the warmup rows are in seconds"},
    )
    print(md)


if __name__ == "__main__":
    main()
