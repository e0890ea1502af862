"""Per-query cost of the distance to the singular map (the control loop's query) and of the
conditioning gradient, old implementation against new, on the bundled arm, Panda and xArm7.

Sequences (seeded, the same for both implementations): for every family of the arm's map
(:func:`pnskit.avoidance.defaults.map_for_arm`: the complete map of the bundled arm, the
SingularMap of Panda and xArm7), ``--lines`` straight joint-space lines q(s) = p + δw + su,
p a member of the family, u a random unit direction of the revolute joints, w ⟂ u a unit
offset with δ uniform in [0.05, 0.3] rad, s from −0.3 to 0.3 rad in steps of ``--step`` rad
(1 mrad: 1 rad/s at 1 kHz) — a control loop passing within 0.05–0.3 rad of the family. Each
configuration is one call of ``SingularityDistance.query(q, d_safe = 0.3)``, in order, as the
control loop calls it (its Lipschitz skip sees the previous query, as in a run).

Timed per call: wall time (``perf_counter_ns``) and the thread's CPU time (``thread_time_ns``);
p50 / p99 / max over all calls of an arm. On a shared machine the wall time's tail includes
the scheduler's time slices (≈ 4 ms on this kernel) whenever the cores are oversubscribed;
the CPU time does not. The old implementation is the source tree of ``--baseline`` (default:
the commit before the compiled distances), extracted once to ``~/.cache/pnskit/bench-baseline``
and run in a subprocess with its own (cached) numba kernel on the same sequences and the same
cached maps; the answers are compared too (members within d_safe and their distances).

r = σ_min/σ_max and ∇r: ``ConditioningGuard.ratio_gradient`` (Pinocchio's kinematic Hessian,
numpy's SVD; unchanged in both trees) against ``avoidance.sigma_ratio_gradient`` (arm, validated)
and the raw kernel ``kernel.sigma_ratio_gradient_into`` on every 5th configuration.

Writes ``results/bench_distance.{json,md}`` (with the date, machine, commit and load average). Usage:
``python bench_distance.py [--lines N] [--step S] [--baseline REV | --no-baseline]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import write_results

ROOT = Path(__file__).resolve().parents[1]
#: The last commit before the compiled distances (the "old" implementation).
BASELINE = "85bc352"
ARMS = ("rtr6", "panda", "xarm7")
D_SAFE = 0.3


def _arm(name: str):
    import pnskit

    return pnskit.load_arm() if name == "rtr6" else pnskit.load_robot(name)


def _families(arm):
    from pnskit.avoidance.defaults import map_for_arm

    m = map_for_arm(arm)
    return m, list(m.families if hasattr(m, "families") else m)


def sequences(name: str, lines: int, step: float, seed: int = 0) -> np.ndarray:
    """The configurations of one arm's lines, (N, nq), in the order they are queried."""
    arm = _arm(name)
    _, fams = _families(arm)
    rng = np.random.default_rng([seed, ARMS.index(name)])
    rev = np.flatnonzero(np.array(arm.joint_types) == "revolute")
    s = np.arange(-0.3, 0.3 + 1e-12, step)
    out = []
    for f in fams:
        members = f.members if hasattr(f, "members") else f.sample(lines, rng)
        for k in range(lines):
            p = members[rng.integers(len(members))] if hasattr(f, "members") else members[k]
            u = np.zeros(arm.nq)
            u[rev] = rng.normal(size=len(rev))
            u /= np.linalg.norm(u)
            w = np.zeros(arm.nq)
            w[rev] = rng.normal(size=len(rev))
            w -= (w @ u) * u
            w /= np.linalg.norm(w)
            out.append(p + rng.uniform(0.05, 0.3) * w + s[:, None] * u)
    return np.vstack(out)


def time_queries(name: str, Q: np.ndarray) -> dict:
    """Wall and CPU ns of ``SingularityDistance.query`` per row of ``Q``, and its answers."""
    from pnskit.avoidance import SingularityDistance

    arm = _arm(name)
    m, _ = _families(arm)
    sd = SingularityDistance(m)
    for q in Q[:: max(1, len(Q) // 200)]:  # load / compile everything once
        sd.query(q, D_SAFE)
    sd = SingularityDistance(m)
    wall = np.empty(len(Q))
    cpu = np.empty(len(Q))
    answers = []
    clock, tclock = time.perf_counter_ns, time.thread_time_ns
    for i, q in enumerate(Q):
        c0 = tclock()
        t0 = clock()
        idx, d, _ = sd.query(q, D_SAFE)
        wall[i] = clock() - t0
        cpu[i] = tclock() - c0
        answers.append(dict(zip(idx.tolist(), d.tolist(), strict=True)))
    return {"wall": wall.tolist(), "cpu": cpu.tolist(), "answers": answers}


def _worker(args) -> None:
    """Run :func:`time_queries` on the sequences of ``args.inp`` (another source tree's pnskit)."""
    import pnskit

    assert str(Path(pnskit.__file__).resolve()).startswith(os.environ["PYTHONPATH"]), pnskit.__file__
    data = np.load(args.inp)
    out = {name: time_queries(name, data[name]) for name in ARMS if name in data}
    Path(args.out).write_text(json.dumps(out))


def _baseline_tree(rev: str) -> Path | None:
    """``src/`` (and the bundled ``robot/``) of ``rev``, extracted once (its numba cache then persists
    next to it)."""
    try:
        full = subprocess.run(["git", "rev-parse", rev], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (subprocess.CalledProcessError, FileNotFoundError):
        return None
    dest = Path.home() / ".cache" / "pnskit" / "bench-baseline" / full[:12]
    if not (dest / "src" / "pnskit").is_dir():
        dest.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile() as tmp:
            subprocess.run(["git", "archive", full, "src", "robot"], cwd=ROOT, stdout=tmp, check=True)
            tmp.seek(0)
            with tarfile.open(fileobj=tmp) as tar:
                tar.extractall(dest, filter="data")
    return dest / "src"


def _run_baseline(rev: str, seqs: dict) -> dict | None:
    src = _baseline_tree(rev)
    if src is None:
        print(f"baseline {rev} not found: old implementation not measured")
        return None
    with tempfile.TemporaryDirectory() as tmp:
        inp, out = Path(tmp) / "seq.npz", Path(tmp) / "out.json"
        np.savez(inp, **seqs)
        env = dict(os.environ, PYTHONPATH=str(src))
        print(f"old implementation ({rev}) in a subprocess (compiles its kernel on the first run) ...", flush=True)
        subprocess.run([sys.executable, __file__, "--worker", "--inp", str(inp), "--out", str(out)], env=env,
                       check=True, cwd=Path(__file__).parent)
        return json.loads(out.read_text())


def _stats(ns) -> dict:
    a = np.asarray(ns) / 1e3
    return {"p50": round(float(np.percentile(a, 50)), 1), "p99": round(float(np.percentile(a, 99)), 1),
            "max": round(float(a.max()), 1)}


def _agreement(new: list[dict], old: list[dict]) -> tuple[float, float, float, int]:
    """(fraction of queries with the same members within d_safe, the largest d_new − d_old and
    d_old − d_new over members in both [rad], queries whose members differ)."""
    same, farther, nearer, differ = 0, 0.0, 0.0, 0
    for a, b in zip(new, old, strict=True):
        a = {int(k): v for k, v in a.items()}
        b = {int(k): v for k, v in b.items()}
        same += a.keys() == b.keys()
        differ += a.keys() != b.keys()
        for k in a.keys() & b.keys():
            farther = max(farther, a[k] - b[k])
            nearer = max(nearer, b[k] - a[k])
    return same / max(len(new), 1), farther, nearer, differ


def _ratio_rows(name: str, Q: np.ndarray) -> list[dict]:
    """r, ∇r: the guard's Pinocchio path against the compiled ones, wall µs per call."""
    from pnskit.avoidance import ConditioningGuard, sigma_ratio_gradient
    from pnskit.kernel import ChainKernel, sigma_ratio_gradient_into

    arm = _arm(name)
    guard = ConditioningGuard(arm)
    chain = ChainKernel.from_model(arm.model, arm.frame_id(arm.end_frame)).chain
    grad = np.empty(arm.nq)
    Q = np.ascontiguousarray(Q[::5])
    impls = {"old: ConditioningGuard.ratio_gradient (Pinocchio Hessian + numpy SVD)": guard.ratio_gradient,
             "new: avoidance.sigma_ratio_gradient(arm, q)": lambda q: sigma_ratio_gradient(arm, q),
             "new: kernel.sigma_ratio_gradient_into(q, chain, grad)": lambda q: sigma_ratio_gradient_into(q, chain,
                                                                                                          grad)}
    rows = []
    worst = 0.0
    for label, fn in impls.items():
        for q in Q[:50]:
            fn(q)
        wall = np.empty(len(Q))
        for i, q in enumerate(Q):
            t0 = time.perf_counter_ns()
            fn(q)
            wall[i] = time.perf_counter_ns() - t0
        rows.append({"arm": name, "what": "r, ∇r", "impl": label, "calls": len(Q),
                     **{f"wall {k}": v for k, v in _stats(wall).items()}})
    for q in Q[:200]:
        r0, g0 = guard.ratio_gradient(q)
        r1, g1 = sigma_ratio_gradient(arm, q)
        worst = max(worst, abs(r1 - r0), float(np.abs(g1 - g0).max()))
    rows[-1]["agreement"] = f"max |Δ| {worst:.1e}"
    return rows


def _calibration() -> dict:
    """The machine's speed right now: ``small_svd`` of a 6 × 8 matrix from Python, the same
    case as ``bench_kernel.py`` (5.1 µs median on the Xeon of the README tables)."""
    from pnskit.kernel import small_svd

    J = np.arange(48, dtype=float).reshape(6, 8) / 48.0 + np.eye(6, 8)
    for _ in range(200):
        small_svd(J)
    wall = np.empty(3000)
    for i in range(len(wall)):
        t0 = time.perf_counter_ns()
        small_svd(J)
        wall[i] = time.perf_counter_ns() - t0
    return {"arm": "-", "what": "calibration", "impl": "kernel.small_svd 6×8 (bench_kernel: 5.1 µs on the Xeon)",
            "calls": len(wall), **{f"wall {k}": v for k, v in _stats(wall).items()}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lines", type=int, default=3, help="lines per family")
    ap.add_argument("--step", type=float, default=1e-3, help="step along a line [rad]")
    ap.add_argument("--baseline", default=BASELINE, help="git revision of the old implementation")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--inp", help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        _worker(args)
        return
    load0 = os.getloadavg()
    seqs = {name: sequences(name, args.lines, args.step) for name in ARMS}
    old = None if args.no_baseline else _run_baseline(args.baseline, seqs)
    rows = []
    for name in ARMS:
        new = time_queries(name, seqs[name])
        row = {"arm": name, "what": "query(q, 0.3)", "impl": "new", "calls": len(seqs[name])}
        row |= {f"wall {k}": v for k, v in _stats(new["wall"]).items()}
        row |= {f"cpu {k}": v for k, v in _stats(new["cpu"]).items()}
        if old is not None:
            o = old[name]
            frac, farther, nearer, differ = _agreement(new["answers"], o["answers"])
            row["agreement"] = (f"{frac:.2%} same members; d_new − d_old ≤ {farther:.1e}, "
                                f"d_old − d_new ≤ {nearer:.1e} rad")
            orow = {"arm": name, "what": "query(q, 0.3)", "impl": f"old ({args.baseline})", "calls": len(seqs[name])}
            orow |= {f"wall {k}": v for k, v in _stats(o["wall"]).items()}
            orow |= {f"cpu {k}": v for k, v in _stats(o["cpu"]).items()}
            rows.append(orow)
        rows.append(row)
        print(rows[-1], flush=True)
    ratio = [r for name in ARMS for r in _ratio_rows(name, seqs[name])] + [_calibration()]
    for r in ratio:
        print(r)
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                                check=True).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "src"], cwd=ROOT, capture_output=True,
                                    text=True).stdout.strip())
    except (subprocess.CalledProcessError, FileNotFoundError):
        commit, dirty = "unknown", False
    load1 = os.getloadavg()
    extra = {"commit": commit + ("+dirty" if dirty else ""), "baseline": None if old is None else args.baseline,
             "load_average_1min": [round(load0[0], 2), round(load1[0], 2)], "lines_per_family": args.lines,
             "step_rad": args.step, "d_safe": D_SAFE}
    cols = ["arm", "what", "impl", "calls", "wall p50", "wall p99", "wall max", "cpu p50", "cpu p99", "cpu max",
            "agreement"]
    md = write_results("bench_distance", rows + ratio,
                       "Distance to the singular map (control-loop query) and σ_min/σ_max with its gradient: "
                       "µs per call", cols, extra)
    print(md)
    print(f"commit {extra['commit']}, load average {load0[0]:.2f} → {load1[0]:.2f} (2 cores shared)")


if __name__ == "__main__":
    main()
