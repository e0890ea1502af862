"""Per-call cost of the compiled kernel (pnskit.kernel) against LAPACK and Pinocchio.

Median µs per call from Python (many repetitions in batches, the median over batches) of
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
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import median_time, write_results  # noqa: E402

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
    model, data = arm.model, arm.data
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    @njit
    def floor_svd(J, n):
        U = np.empty((6, 6))
        s = np.empty(6)
        V = np.empty((8, 8))
        for _ in range(n):
            K._svd_into(J, U, s, V)
        return s[0]

    @njit
    def floor_jac(q, chain, n):
        J = np.empty((6, 8))
        pos = np.empty(3)
        rot = np.empty((3, 3))
        for _ in range(n):
            K._fk_into(q, chain, J, pos, rot)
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

    def inner(fn):
        import time

        ts = []
        for _ in range(7):
            t0 = time.perf_counter()
            fn()
            ts.append((time.perf_counter() - t0) / n_in)
        return float(np.median(ts))

    cases = [
        ("small_svd 6×8 (U, s, V)", "kernel", lambda: K.small_svd(J)),
        ("singular_values 6×8", "kernel", lambda: K.singular_values(J)),
        ("dgesvd 6×8 full (scipy.linalg.lapack)", "LAPACK", lambda: lapack.dgesvd(JT, compute_uv=1, full_matrices=1, lwork=lwork)),
        ("numpy.linalg.svd 6×8 full", "LAPACK", lambda: np.linalg.svd(J)),
        ("pns_core (tuple of 12)", "kernel", lambda: K.pns_core(J, x, 1e-3, floor, none, w, True)),
        ("Jacobian (compiled)", "kernel", lambda: ck.jacobian(q)),
        ("Jacobian, chain_jacobian direct", "kernel", lambda: K.chain_jacobian(q, chain)),
        ("computeFrameJacobian LWA", "Pinocchio", lambda: pin.computeFrameJacobian(model, data, q, fid, lwa)),
        ("step_core (Jacobian + pns_core, tuple of 13)", "kernel", lambda: ck.step_core(q, x, 1e-3, none, w, True)),
        ("step_into (Jacobian + pns_core, one buffer)", "kernel",
         lambda: K.chain_step_into(q, chain, x, 1e-3, floor, none, w, True, buf)),
    ]
    rows = []
    for name, impl, fn in cases:
        t = min(median_time(fn, repeat=args.repeat, warmup=500, batch=50) for _ in range(args.rounds))
        rows.append({"case": name, "impl": impl, "median_us": round(t * 1e6, 2)})
        print(f"{name:50s} {t * 1e6:8.2f} µs", flush=True)
    for name, fn in [("SVD 6×8, inside compiled code", lambda: floor_svd(J, n_in)),
                     ("Jacobian, inside compiled code", lambda: floor_jac(q, chain, n_in)),
                     ("step_into, inside compiled code", lambda: floor_step(q, chain, x, none, w, buf, n_in))]:
        t = min(inner(fn) for _ in range(args.rounds))
        rows.append({"case": name, "impl": "kernel (no Python call)", "median_us": round(t * 1e6, 2)})
        print(f"{name:50s} {t * 1e6:8.2f} µs", flush=True)

    with tempfile.TemporaryDirectory() as d:
        cold_total, cold = _fresh_process(d)
        warm = [_fresh_process(d) for _ in range(3)]
    warm_total = min(a for a, _ in warm)
    warm_only = min(b for _, b in warm)
    rows.append({"case": "warmup() cold (empty cache, fresh process)", "impl": "numba", "median_us": round(cold * 1e6)})
    rows.append({"case": "warmup() warm (cache loaded, fresh process)", "impl": "numba", "median_us": round(warm_only * 1e6)})
    rows.append({"case": "import pnskit.kernel + warmup(), warm", "impl": "numba", "median_us": round(warm_total * 1e6)})
    print(f"warmup cold {cold:.2f} s (with import {cold_total:.2f} s); warm {warm_only:.3f} s (with import {warm_total:.3f} s)")
    md = write_results(
        "bench_kernel", rows, "Compiled kernel: median µs per call (RTR⁶ arm, 6×8 Jacobian)",
        ["case", "impl", "median_us"],
        extra={"repeat": args.repeat, "rounds": args.rounds, "load_average": os.getloadavg(),
               "note": "smallest of --rounds medians; the machine is shared, so numbers are noisy"},
    )
    print(md)


if __name__ == "__main__":
    main()
