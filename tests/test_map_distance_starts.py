"""The numerical map's distance from several starts: a singular point near q is not missed.

A projection from q alone finds a locally nearest point of a family; where the family folds it
can settle on a far part, or bail out, while a near part is within the avoidance zone (the Z1
case of ``docs/limitations.md``: 0.6–0.69 rad reported, 0.18–0.40 rad true, until it jumped to
the near part too fast to brake). The kernel's "Several starts" repeat it from q ± ρ e_r.

Independent oracle, on UR5 (6 joints: σ_min = 0 ⇔ det J = 0): rays from q in 48 seeded
directions of the family's related joints (shoulder F2: joints 2–4), det J of Pinocchio's
Jacobian every 5 mrad up to 0.4 rad, the first sign change bisected — a singular
configuration at a known distance from q. Asserted on seeded configurations 0.05–0.35 rad
from F2 members: the map's distance (min over its families, the control loop's query at the
radius 0.3) is never more than 2 mrad above the nearest ray zero wherever that is within
0.27 rad (0.9 of the zone); every reported foot point is singular by numpy's SVD; and with the
single start (``SEED_RADIUS = 0``) the same check fails on some of them (the test can fail).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import pnskit.singularity.singular_map as sm
from oracles import sigma_ratios
from pnskit.avoidance import SingularityDistance

RAYS = 48
REACH = 0.4
STEP = 5e-3


def _ray_zero(arm, q, dirs) -> float:
    """Distance [rad] to the nearest det J = 0 along the rays q + t u (u in ``dirs``), t ≤ REACH."""
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId(arm.end_frame)

    def det(x):
        return float(np.linalg.det(pin.computeFrameJacobian(model, data, x, fid, pin.LOCAL_WORLD_ALIGNED)))

    d0, best = det(q), np.inf
    ts = np.arange(STEP, REACH + 1e-12, STEP)
    for u in dirs:
        prev_t, prev = 0.0, d0
        for t in ts:
            if t >= best:
                break
            cur = det(q + t * u)
            if cur == 0.0 or np.sign(cur) != np.sign(prev):
                lo, hi, flo = prev_t, t, prev
                for _ in range(30):
                    mid = 0.5 * (lo + hi)
                    fm = det(q + mid * u)
                    if np.sign(fm) == np.sign(flo):
                        lo, flo = mid, fm
                    else:
                        hi = mid
                best = min(best, 0.5 * (lo + hi))
                break
            prev_t, prev = t, cur
    return best


def _samples(arm, fam, rng, n):
    rel = [arm.joint_names.index(j) for j in fam.related]
    out = []
    while len(out) < n:
        p = fam.members[rng.integers(len(fam.members))].copy()
        w = np.zeros(arm.nq)
        w[rel] = rng.normal(size=len(rel))
        q = p + rng.uniform(0.05, 0.35) * w / np.linalg.norm(w)
        if np.all(q > arm.lower) and np.all(q < arm.upper):
            out.append(q)
    return out, rel


def _query(smap, arm, Q):
    sd = SingularityDistance(smap, joint_names=arm.joint_names)
    d, feet = [], []
    for q in Q:
        _, dq, off = sd.query(q, 0.3)
        if len(dq):
            k = int(np.argmin(dq))
            d.append(float(dq[k]))
            feet.append(q + off[k])
        else:
            d.append(np.inf)
    return np.array(d), np.array(feet)


def test_several_starts_find_the_singular_points_a_ray_search_finds(singular_map, monkeypatch):
    arm, smap = singular_map("ur5")
    fam = next(f for f in smap.families if len(f.related) == 3)
    rng = np.random.default_rng(7)
    Q, rel = _samples(arm, fam, rng, 80)
    dirs = rng.normal(size=(RAYS, len(rel)))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    U = np.zeros((RAYS, arm.nq))
    U[:, rel] = dirs
    truth = np.array([_ray_zero(arm, q, U) for q in Q])
    near = truth < 0.27
    assert near.sum() >= 40

    d, feet = _query(smap, arm, Q)
    assert np.all(sigma_ratios(arm, feet, arm.end_frame) <= 1e-9)  # every foot point is singular
    over = d[near] - truth[near]
    assert np.all(over <= 2e-3), np.round(np.c_[truth[near], d[near]], 4)

    monkeypatch.setattr(sm, "SEED_RADIUS", 0.0)
    d1, _ = _query(smap, arm, Q)
    assert np.all(d <= d1 + 1e-12)  # the other starts never report a farther point
    missed = d1[near] - truth[near] > 2e-3
    print(f"{near.sum()} within 0.27 rad of a ray zero; single start above it by > 2 mrad on {missed.sum()} "
          f"(worst {np.max(d1[near] - truth[near]):.3f} rad), several starts worst {over.max():.4f} rad")
    assert missed.sum() >= 1  # the single start misses some
