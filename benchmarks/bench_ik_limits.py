"""IK inside the joint limits (``BatchIK.solve_within``, one proxsuite QP a Newton step) against the
unconstrained batched iteration (``BatchIK.solve``), from the same seeded random starts.

Per arm: 200 targets (E's poses at uniform random configurations inside the limits), 200 random starts
inside the limits. Counted: rows that converge (pose error ≤ 1e-9 m and rad) *and* end inside the limits —
the rows a planner can use. Timed: the whole call [s] and, for ``solve_within``, every QP step [µs]
(p50 / p99 / max: wall time, and the thread's CPU time, which a shared machine's scheduling does not
inflate), with ProxQP's iterations. One step of each arm is also checked against scipy's
bounded-variable least squares (BVLS) of the same problem: the largest difference of the steps.

Usage::

    python bench_ik_limits.py
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import lsq_linear

from _common import write_results

ARMS = ("rtr6", "panda", "xarm7", "ur5")
N = 200


def _arm(name: str):
    import pnskit

    return pnskit.load_arm() if name == "rtr6" else pnskit.load_robot(name)


def main() -> None:
    from pnskit.plan import ik as ikm

    rows = []
    for name in ARMS:
        arm = _arm(name)
        ik = ikm.BatchIK(arm)
        rng = np.random.default_rng(1)
        _, P, R = ik.kinematics(arm.random_configuration(rng, N))
        seeds = arm.random_configuration(rng, N)
        t = time.perf_counter()
        free = ik.solve(seeds, P, R, iterations=60)
        t_free = time.perf_counter() - t
        steps: list[float] = []
        cpu: list[float] = []
        iters: list[int] = []
        original = ikm._BoxStepQP.step

        def timed(self, *a, _orig=original, steps=steps, cpu=cpu, iters=iters):
            t0, c0 = time.perf_counter_ns(), time.thread_time_ns()
            x = _orig(self, *a)
            cpu.append((time.thread_time_ns() - c0) / 1e3)
            steps.append((time.perf_counter_ns() - t0) / 1e3)
            iters.append(int(self._qp.results.info.iter))
            return x

        ikm._BoxStepQP.step = timed  # type: ignore[method-assign]
        try:
            t = time.perf_counter()
            lim = ik.solve_within(seeds, P, R, arm.lower, arm.upper, iterations=60)
            t_lim = time.perf_counter() - t
        finally:
            ikm._BoxStepQP.step = original  # type: ignore[method-assign]

        def usable(res, arm=arm):
            return int((res.converged & ((res.q >= arm.lower) & (res.q <= arm.upper)).all(axis=1)).sum())

        e, J, _, _ = ik.errors(seeds[:20], P[:20], R[:20])
        qp = ikm._BoxStepQP(arm.nq)
        diff = 0.0
        for i in range(20):
            lo = np.maximum(arm.lower - seeds[i], -0.3)
            hi = np.minimum(arm.upper - seeds[i], 0.3)
            x = qp.step(J[i], e[i], lo, hi)
            rho = 1e-12 * np.trace(J[i].T @ J[i])
            A = np.vstack([J[i], np.sqrt(rho) * np.eye(arm.nq)])
            b = np.r_[e[i], np.zeros(arm.nq)]
            diff = max(diff, float(np.abs(x - lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-14).x).max()))
        s, c = np.array(steps), np.array(cpu)
        rows.append({"arm": name, "rows": N, "solve: usable": usable(free), "solve_within: usable": usable(lim),
                     "solve [s]": f"{t_free:.3f}", "solve_within [s]": f"{t_lim:.3f}", "QP steps": len(s),
                     "QP step p50 / p99 / max [µs]": f"{np.median(s):.0f} / {np.percentile(s, 99):.0f} / {s.max():.0f}",
                     "its CPU time p50 / p99 / max [µs]":
                         f"{np.median(c):.0f} / {np.percentile(c, 99):.0f} / {c.max():.0f}",
                     "ProxQP iterations p50 / max": f"{np.median(iters):.0f} / {max(iters)}",
                     "step vs BVLS max |Δ|": f"{diff:.1e}"})
        print(rows[-1], flush=True)
    md = write_results("bench_ik_limits", rows, "IK inside the joint limits (proxsuite) vs the unconstrained iteration",
                       list(rows[0]))
    print(md)


if __name__ == "__main__":
    main()
