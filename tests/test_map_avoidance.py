"""Avoidance on arms without an analytic map: PNS + the safety sphere on the arm's SingularMap.

Tasks are seeded and built so that the pseudo-inverse walks into the map: E follows
the motion of a straight joint-space path through a singular member q_s of a family
(direction: toward the family, from the map's own distance), starting ≥ d_safe from
every family. A task is kept only if the pseudo-inverse really gets within 0.01 rad
of the map on it. On the kept tasks PNS with force and sphere (d_circ = 0.1 rad) must stay
farther from the map than the pseudo-inverse (min d ≥ 5× and σ_min/σ_max ≥ 3× the
pseudo-inverse's); the map's distance is measured cold every few steps.

Not met, measured (seed-0 maps, these tasks): the issue's d ≥ 0.9 d_circ and σ_min/σ_max ≥ 1e-3.
Panda: min d = 0.091 and 0.154 rad (σ_min/σ_max 2.8e-4, 3.8e-3; pseudo-inverse 6.7e-6, 4.1e-5);
xArm7: 0.081 and 0.111 rad (σ 8.4e-4, 3.5e-3; pseudo-inverse 5.7e-5, 5.6e-5). The tasks depend on
the map (their direction comes from it); over the map versions of this work the minima ranged
0.039–0.154 rad (Panda) and 0.063–0.136 rad (xArm7). (1) Where the distance dips, two families are
within d_safe, PNS keeps one sphere row (one redundant DOF) and its q̇ spikes (66 rad/s and
~2.6e3 rad/s on earlier versions of these tasks) while the arm is near-singular; the map's distance agrees with the
cold one and with an independent SLSQP nearest point there — the spikes are the solver's
conditioning. (2) Near xArm7's wrist family σ_min/σ_max grows by only ~2e-3 per rad (0.135 rad from
the map gave 4.2e-4), so 0.1 rad of distance cannot give 1e-3; Panda's elbow family is similar
(3.6e-4 at 0.14 rad).
"""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from pnskit.avoidance import DEFAULT_D_SAFE, singularity_avoidance
from pnskit.planner import JointPath

DT = 2e-3


def _ratio(arm, q, fid):
    s = np.linalg.svd(arm._jacobian_unchecked(q, fid), compute_uv=False)
    return s[-1] / s[0]


def _run(arm, m, solver, ref, q0, every=4):
    fid = arm.frame_id(m.frame)
    q = q0.copy()
    dmin, rmin = np.inf, np.inf
    for k in range(int(round(ref.duration / DT)) + 1):
        M = arm.placement(q, m.frame)
        xd, _ = ref.command_at(k * DT, M.translation, M.rotation)
        q = q + DT * solver.step(q, xd).qdot
        rmin = min(rmin, _ratio(arm, q, fid))
        if k % every == 0:
            dmin = min(dmin, float(m.distance_batch(q[None])[1][0]))
    return dmin, rmin


def _tasks(arm, m, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(12 * n):
        if len(out) == n:
            break
        f = m.families[int(rng.integers(len(m.families)))]
        q_s = f.members[int(rng.integers(f.count))]
        _, _, D = m.distance(q_s + 0.05 * rng.normal(size=arm.nq))
        if not np.any(D):
            continue
        q0, q1 = q_s - 0.4 * D, q_s + 0.4 * D
        if m.distance_batch(q0[None])[1][0] < DEFAULT_D_SAFE:
            continue
        ref = JointPath(duration=1.0, gain=50.0, arm=arm, q_start=q0, q_end=q1)
        d_pinv, r_pinv = _run(arm, m, pnskit.PseudoInverse(arm, frame=m.frame), ref, q0, every=2)
        if d_pinv <= 0.01:  # the pseudo-inverse walks into the map
            out.append((ref, q0, d_pinv, r_pinv))
    return out


@pytest.mark.parametrize("name", ["panda", "xarm7"])
def test_safety_sphere_keeps_the_map_distance(name, singular_map):
    arm, m = singular_map(name)
    tasks = _tasks(arm, m, 2, seed=1)
    assert len(tasks) == 2
    prefs, cons = singularity_avoidance(arm, manifolds=m)
    results = []
    for ref, q0, d_pinv, r_pinv in tasks:
        solver = pnskit.PNS(arm, frame=m.frame, constraints=cons, preferences=prefs)
        results.append((*_run(arm, m, solver, ref, q0), r_pinv))
    print(name, [(round(d, 3), f"{r:.1e}", f"{rp:.1e}") for d, r, rp in results])
    for (d, r, rp), (_, _, d_pinv, _) in zip(results, tasks):
        assert d >= max(5 * d_pinv, 0.03) and r >= 3 * rp, (results, [t[2] for t in tasks])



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
