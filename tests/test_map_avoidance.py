"""Avoidance on arms without an analytic map: PNS + force + braking-aware sphere on the arm's SingularMap.

Tasks (seeded): a uniform configuration inside the joint limits (shrunk by the path's
half-length) is moved onto its nearest point q_s of the map; E is commanded along the motion
of the straight joint-space line through q_s along the map's normal there (q_s ∓ 0.4 rad
along the direction of the distance), which starts ≥ d_safe from the map. A task is kept only
if the pseudo-inverse really walks into the map on it (oracle d ≤ 0.01 rad).

Runs: ``pnskit.Planner`` (500 Hz) with ``PNS(arm, avoid_singularities=True)`` on the arm's
map: the default envelope (speed, acceleration, position limits), the repulsive force, the
braking-aware sphere and the conditioning guard. The oracle is independent of the solver's
bookkeeping: the map's distance evaluated cold on every logged configuration, and numpy's SVD
of pinocchio's Jacobian. Bar (issue 10): min d ≥ 0.9 d_circ and σ_min/σ_max ≥ 1e-3 along
every run, on ≥ 4 tasks per arm.

The test can fail: with the paper's sphere row (``avoidance_options={"braking": None}``) the same
four tasks give min d = 0.083–0.094 / 0.100 / 0.079 / 0.112 rad on Panda and 0.070 / 0.104–0.131 /
0.062 / 0.081 rad on xArm7 (ranges: two runs; the closed loop near the map is not bit-reproducible;
the envelope outranks the row, so a fast approach passes d_circ); with the
braking rows but without the joint-speed cap (``slide_speed=None``) xArm7 reaches 0.071 rad on
two of five tasks of this seed. The seed was not chosen: seeds 2–7 (30 tasks per arm, measured
outside the suite) give min d ≥ 0.100 rad (Panda) and ≥ 0.093 rad (xArm7), σ_min/σ_max ≥ 2.8e-3.

By construction these tasks lead the path through a singular configuration, and with one
redundant DOF there is often no way around it: the arm then stops in front of the map (the
task is time-scaled to s ≈ 0) instead of passing d_circ. The test asserts safety, not
completion (other tests cover tracking).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pnskit
from pnskit.avoidance import DEFAULT_D_CIRC, DEFAULT_D_SAFE
from pnskit.control import JointPath, Planner

RATE = 500.0
HALF_LENGTH = 0.4  # rad, q_s ∓ HALF_LENGTH along the normal
MARGIN = 0.05  # rad from the joint limits along the whole path


def _ratios(arm, frame, Q):
    """σ_min/σ_max of pinocchio's world-aligned frame Jacobian, by numpy's SVD (the oracle)."""
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId(frame)
    out = np.empty(len(Q))
    for i, q in enumerate(Q):
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        s = np.linalg.svd(J, compute_uv=False)
        out[i] = s[-1] / s[0]
    return out


def _pinv_walks_in(arm, m, ref, q0, dt=2e-3) -> float:
    """Min cold map distance of the pseudo-inverse along ``ref`` (bare steps, no envelope)."""
    solver = pnskit.PseudoInverse(arm, frame=m.frame)
    q = q0.copy()
    Q = []
    for k in range(int(round(ref.duration / dt)) + 1):
        M = arm.placement(q, m.frame)
        xd, _ = ref.command_at(k * dt, M.translation, M.rotation)
        q = q + dt * solver.step(q, xd).qdot
        Q.append(q.copy())
    return float(m.distance_batch(np.array(Q)[::2])[1].min())


def _make_tasks(arm, m, n, seed, tries=30):
    """Up to ``n`` seeded tasks (module doc) with the pseudo-inverse's min distance."""
    rng = np.random.default_rng(seed)
    lo, hi = arm.lower + HALF_LENGTH + MARGIN, arm.upper - HALF_LENGTH - MARGIN
    out = []
    for _ in range(tries * n):
        if len(out) == n:
            break
        q_r = rng.uniform(lo, hi)
        _, d, D = m.distance(q_r)
        if not (np.isfinite(d) and 0.02 < d < 1.0):
            continue
        q_s = q_r + d * D  # on the map; D is its normal there
        q0, q1 = q_s - HALF_LENGTH * D, q_s + HALF_LENGTH * D
        if np.any(np.minimum(q0, q1) < arm.lower + MARGIN) or np.any(np.maximum(q0, q1) > arm.upper - MARGIN):
            continue
        if m.distance_batch(q0[None])[1][0] < DEFAULT_D_SAFE:
            continue
        ref = JointPath(duration=1.0, gain=50.0, arm=arm, q_start=q0, q_end=q1)
        d_pinv = _pinv_walks_in(arm, m, ref, q0)
        if d_pinv <= 0.01:
            out.append((ref, q0, d_pinv))
    return out


def run_task(arm, m, ref, q0):
    """One Planner run with the default avoidance on the map; (log, oracle d, oracle σ ratio)."""
    solver = pnskit.PNS(arm, avoid_singularities=True, avoidance_options={"manifolds": m})
    log = Planner(arm, solver, rate=RATE, monitor=None).run(q0, ref)
    d = m.distance_batch(log.q)[1]
    return log, d, _ratios(arm, m.frame, log.q)


@pytest.mark.parametrize("name", ["panda", "xarm7"])
def test_safety_sphere_keeps_the_map_distance(name, singular_map):
    arm, m = singular_map(name)
    tasks = _make_tasks(arm, m, 4, seed=1)
    assert len(tasks) == 4
    results = []
    for ref, q0, d_pinv in tasks:
        log, d, r = run_task(arm, m, ref, q0)
        s = log.summary(arm)
        results.append((round(d_pinv, 4), round(float(d.min()), 4), float(r.min()), s["envelope_violations"]))
    print(name, "(pinv d, pns d, pns σ ratio, envelope violations):", results)
    for d_pinv, d_min, r_min, viol in results:
        assert d_pinv <= 0.01  # the task does lead into the map
        assert viol == 0  # the envelope outranks everything
        assert d_min >= 0.9 * DEFAULT_D_CIRC, results
        assert d_min < DEFAULT_D_SAFE, results  # the sphere was entered: the run was a real approach
        assert r_min >= 1e-3, results


def test_pns_avoid_singularities_uses_the_cached_map(singular_map, tmp_path, monkeypatch):
    """``PNS(arm, avoid_singularities=True)`` on Panda takes the arm's map from the disk cache
    (pre-filled here with the session's map) for the force and the sphere; without a cached
    file it computes one (a tiny search here) and stores it."""
    import pnskit.singularity.mapper as ma
    from pnskit.avoidance import RepulsiveForce, SafetySphere
    from pnskit.singularity.singular_map import SingularMap

    arm, m = singular_map("panda")
    monkeypatch.setenv("PNSKIT_MAP_CACHE", str(tmp_path))
    path = ma.map_cache_path(arm)
    assert path.parent == tmp_path
    m.save(path)

    def no_search(*a, **k):
        raise AssertionError("the cached map should have been used")

    monkeypatch.setattr(ma, "map_arm", no_search)
    solver = pnskit.PNS(arm, frame=m.frame, avoid_singularities=True)
    spheres = [c for c in solver.constraints if isinstance(c, SafetySphere)]
    forces = [p for p in solver.preferences if isinstance(p, RepulsiveForce)]
    assert spheres and forces and spheres[0].distance.names == m.names
    assert spheres[0].braking is not None  # a SingularMap gets the braking-aware sphere by default
    # no file yet for another frame: computed on first use, stored, then read back
    monkeypatch.undo()
    monkeypatch.setenv("PNSKIT_MAP_CACHE", str(tmp_path))
    m2 = ma.map_for(arm, frame="panda_link8", starts=20, max_rounds=1, closed_forms=False)
    stored = ma.map_cache_path(arm, frame="panda_link8", starts=20)
    assert stored.is_file() and SingularMap.load(stored, arm).to_dict() == m2.to_dict()


def test_a_stale_cache_file_is_replaced(tmp_path):
    import json

    import pnskit.singularity.mapper as ma

    arm = pnskit.load_robot("ur5")
    path = ma.map_cache_path(arm, cache_dir=tmp_path, starts=20)
    path.write_text(json.dumps({"format": "pnskit-singular-map", "version": 0}))
    m = ma.map_for(arm, cache_dir=tmp_path, starts=20, max_rounds=1, closed_forms=False)
    assert json.loads(path.read_text())["version"] == 1 and len(m.families) >= 1


class _Terminal:
    """A stand-in stderr that says it is a terminal and keeps what is written to it."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def isatty(self) -> bool:
        return True

    def write(self, s: str) -> int:
        self.lines.append(s)
        return len(s)

    def flush(self) -> None:
        pass


def test_first_use_mapping_tells_a_terminal(tmp_path, monkeypatch):
    """map_for's minute of work shows progress on a terminal (what, where it is kept, each round);
    on a pipe (the case of every other test) it stays quiet."""
    import sys

    import pnskit.singularity.mapper as ma

    arm = pnskit.load_robot("ur5")
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    ma.map_for(arm, cache_dir=tmp_path, starts=20, max_rounds=1, closed_forms=False)
    text = "".join(term.lines)
    assert "mapping the singular set of 'ur5'" in text and str(tmp_path) in text and "round 1" in text
    term.lines.clear()
    ma.map_for(arm, cache_dir=tmp_path, starts=20, max_rounds=1, closed_forms=False)  # from the cache: nothing
    assert term.lines == []
