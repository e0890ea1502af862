"""The compiled distances to the nonlinear families and the compiled conditioning gradient.

Oracles, independent of the kernels:

* the previous NumPy implementations, copied below as they were (``_old_relation_*``:
  ``RelationBranch.project`` / ``RelationFamily.distance``; ``_old_map_*``: ``MapFamily.project``
  with ``_onto`` / ``_refine``, on Pinocchio's Jacobian and LAPACK through ``_Kin.newton``);
* numpy's SVD of Pinocchio's Jacobian (every foot point is singular);
* finite differences (normality of the offset, ∂J/∂q_k, ∇(σ_min/σ_max)) and Pinocchio's
  kinematic Hessian;
* the closed-form relations' own residual (``RelationFamily.contains``).

Measured when written (seeded): the compiled foot points agree with the old ones where the
old ones were already normal to the family, and are nearer elsewhere — the relations by up
to 13 % (WEπ), where Gauss–Newton alone stopped short of the nearest point; the maps (1,500
configurations along the benchmark's lines) by up to 7e-6 rad on Panda and 0.013 rad on
xArm7, where the old tangent corrections stopped early — and never farther by more than
3.3e-9 rad (the tangent tolerance, 1e-6 rad, at work).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pnskit
from pnskit.avoidance import ConditioningGuard, SingularityDistance, sigma_ratio_gradient
from pnskit.avoidance.manipulability import jacobian_derivatives
from pnskit.kernel import ChainKernel, jacobian_derivative_into, rank_distance_into, sigma_ratio_gradient_into
from pnskit.kernel.rank_projection import SEED_PROJECTIONS
from pnskit.singularity import relative_min_singular_values, wrap_angle
from pnskit.singularity.complete import COMPLETE, MISSING


# ----------------------------------------------------------------------------- old algorithms (oracles)
def _old_relation_project(branch, Q, iters=100, max_step=0.25):
    """RelationBranch.project before the kernel (Gauss–Newton, |f| < 1e-15 stop, |f| < 1e-12 converged)."""
    P = Q.copy()
    for i, v in branch.pinned:
        P[:, i] = Q[:, i] - wrap_angle(Q[:, i] - v)
    mask = np.zeros(Q.shape[1], bool)
    mask[list(branch.relation.joint_idx)] = True
    for i, _ in branch.pinned:
        mask[i] = False
    for _ in range(iters):
        f = branch.relation.f(P)
        gr = branch.relation.grad(P) * mask
        n2 = np.einsum("ij,ij->i", gr, gr)
        step = np.where(n2 > 1e-300, f / np.maximum(n2, 1e-300), 0.0)
        length = np.abs(step) * np.sqrt(n2)
        step *= np.minimum(1.0, max_step / np.maximum(length, 1e-300))
        P -= step[:, None] * gr
        if np.all(np.abs(f) < 1e-15):
            break
    return P, np.abs(branch.relation.f(P)) < 1e-12


def _old_relation_distance(fam, Q):
    best_d, best_off, best_b = np.full(len(Q), np.inf), np.zeros_like(Q), np.zeros(len(Q), int)
    for k, b in enumerate(fam.branches):
        P, ok = _old_relation_project(b, Q)
        off = P - Q
        off[:, fam._revolute] = wrap_angle(off[:, fam._revolute])
        d = np.where(ok, np.linalg.norm(off, axis=1), np.inf)
        better = d < best_d
        best_d[better], best_off[better], best_b[better] = d[better], off[better], k
    return best_d, best_off, best_b


def _row_space_projection(D, x, rtol=1e-8):
    out = np.zeros_like(x)
    basis = []
    scale = max((float(np.sqrt(r @ r)) for r in D), default=0.0)
    for r in D:
        v = r.copy()
        for e in basis:
            v -= (e @ v) * e
        n = float(np.sqrt(v @ v))
        if n > rtol * scale and n > 0.0:
            e = v / n
            basis.append(e)
            out += (e @ x) * e
    return out


def _old_onto(fam, P, rel, iters, max_step, bail):
    kin = fam._kin
    hist = []
    for it in range(iters):
        s, smax, step, *_ = kin.newton(P, rel, fam.codim)
        if s <= 1e-12 * smax:
            return P, True
        hist.append(s / smax)
        if len(hist) > 4 and hist[-1] > 0.5 * hist[-5]:
            return P, False
        length = float(np.linalg.norm(step))
        if length == 0.0 or (it == 0 and length > bail):
            return P, False
        if length > max_step:
            step *= max_step / length
        P[rel] += step
    s, smax, *_ = kin.newton(P, rel, fam.codim)
    return P, bool(s <= 1e-10 * smax)


def _old_refine(fam, P, target, rel, iters=40, max_step=0.25, refine=8, tangent_tol=1e-6):
    kin = fam._kin
    rev = kin.revolute[rel]
    for _ in range(refine):
        D = kin._last_D
        o = np.where(rev, wrap_angle(target[rel] - P[rel]), target[rel] - P[rel])
        t = o - _row_space_projection(D, o)
        nt = float(np.linalg.norm(t))
        if nt <= tangent_tol:
            break
        P2 = P.copy()
        P2[rel] += t if nt <= max_step else t * (max_step / nt)
        P2, ok2 = _old_onto(fam, P2, rel, iters, max_step, np.inf)
        if not ok2:
            break
        o2 = np.where(rev, wrap_angle(target[rel] - P2[rel]), target[rel] - P2[rel])
        if float(o2 @ o2) >= float(o @ o):
            break
        P = P2
    return P


def _old_map_distance(fam, q, radius):
    """MapFamily.distance of one configuration before the kernel (cold, no warm start)."""
    kin = fam._kin
    lb = _lower_bounds(fam, q)
    best, out = np.inf, (np.inf, np.zeros(fam.nq), 0)
    for b in np.argsort(lb, kind="stable"):
        lim = min(best, radius)
        if lb[b] >= lim:
            break
        P = fam._snap(q, int(b))
        if len(fam._rel_red):
            P, ok = _old_onto(fam, P, fam._rel_red, 40, 0.25, 2.0 * lim if np.isfinite(lim) else np.inf)
            if not ok:
                continue
            P = _old_refine(fam, P, q[kin.keep], fam._rel_red)
        off = np.where(kin.revolute, wrap_angle(P - q[kin.keep]), P - q[kin.keep])
        d = float(np.linalg.norm(off))
        if d < best:
            full = np.zeros(fam.nq)
            full[kin.keep] = off
            best, out = d, (d, full, int(b))
    return out


def _lower_bounds(fam, q):
    if not len(fam._pin_full):
        return np.zeros(max(len(fam.combos), 1))
    r = wrap_angle(q[fam._pin_full][None, :] - fam._combo_arr)
    return np.sqrt(np.sum(r * r, axis=1))


# ----------------------------------------------------------------------------- helpers
def _ratio(arm, frame, q):
    """σ_min/σ_max of Pinocchio's world-aligned frame Jacobian by numpy's SVD."""
    model, data = arm.model, arm.model.createData()
    J = pin.computeFrameJacobian(model, data, q, model.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED)
    s = np.linalg.svd(J, compute_uv=False)
    return s[-1] / s[0]


def _near(fam, n, rng, scale):
    """``n`` seeded configurations near members of ``fam`` (Gaussian, ``scale`` rad in total)."""
    M = fam.members[rng.integers(fam.count, size=n)] if hasattr(fam, "members") else fam.sample(n, rng)
    return M + rng.normal(size=M.shape) * scale / np.sqrt(M.shape[1])


# ----------------------------------------------------------------------------- relation families
@pytest.mark.parametrize("fam", MISSING, ids=lambda m: m.name)
def test_relation_foot_points_agree_with_the_old_projection_and_are_normal(arm, fam):
    rng = np.random.default_rng(7)
    Q = _near(fam, 60, rng, 0.3)
    d_old, off_old, b_old = _old_relation_distance(fam, Q)
    d, off, b = fam.distance(Q)
    assert np.isfinite(d).all() and np.isfinite(d_old).all()
    assert np.array_equal(b, b_old)  # the branch of the smallest pinned residual, as before
    assert np.all(d <= d_old + 1e-12), (d - d_old).max()  # never farther than the Gauss–Newton foot point
    # the Gauss–Newton foot point alone (no tangent correction) is the old one
    for br in fam.branches[:2]:
        P_old, ok_old = _old_relation_project(br, Q)
        P, ok = br.project(Q)
        assert ok.all() and ok_old.all()
        assert np.abs(wrap_angle(P - P_old)).max() < 1e-10
    # the foot points are on the family, singular, and the offset is normal to it
    foot = Q + off
    assert fam.contains(foot, 1e-10).all()
    assert relative_min_singular_values(arm, foot).max() <= 1e-9
    free = [j for j in fam.relation.joint_idx if j not in dict(fam.branches[0].pinned)]
    g = fam.relation.grad(foot)[:, free]
    o = off[:, free]
    small = np.linalg.norm(o, axis=1) > 1e-6
    cos = np.abs(np.sum(g * o, axis=1)) / (np.linalg.norm(g, axis=1) * np.linalg.norm(o, axis=1) + 1e-300)
    assert np.all(cos[small] >= 1 - 1e-9), cos[small].min()


def test_relation_foot_point_is_locally_nearest(arm):
    """No point of the family near the foot point is nearer to q (an independent local search:
    SLSQP on the closed form, started around the foot point)."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(3)
    for fam in MISSING:
        free = [j for j in fam.relation.joint_idx if j not in dict(fam.branches[0].pinned)]
        for q in _near(fam, 4, rng, 0.3):
            d, off, b = fam.distance(q[None])
            foot = q + off[0]

            def f_free(x, foot=foot):
                p = foot.copy()
                p[free] = x
                return fam.relation.f(p[None])[0]

            best = np.inf
            for _ in range(3):
                x0 = foot[free] + rng.normal(size=len(free)) * 0.05
                r = minimize(lambda x: np.sum((x - q[free]) ** 2), x0, method="SLSQP",
                             constraints=[{"type": "eq", "fun": f_free}], options={"ftol": 1e-15, "maxiter": 200})
                if abs(f_free(r.x)) < 1e-10:
                    best = min(best, float(np.linalg.norm(r.x - q[free])))
            d_free = float(np.linalg.norm(off[0][free]))
            assert d_free <= best + 1e-7, (fam.name, d_free, best)


# ----------------------------------------------------------------------------- map families (Panda, xArm7)
def _tangential_fraction(arm, fam, q, off, h=1e-6):
    """‖tangential part‖/‖offset‖ in the related joints at the foot point: the normal space is the
    span of the ``codim`` leading right singular vectors of D_jr = u₀ᵀ ∂J/∂q_r w_j, with
    ∂J/∂q_r by central differences of Pinocchio's Jacobian and u₀, W₀ = V[:, 5:] from numpy."""
    kin = fam._kin
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId(kin.frame)
    foot = q + off

    def jac(x):
        return np.array(pin.computeFrameJacobian(model, data, x, fid, pin.LOCAL_WORLD_ALIGNED))

    U, s, Vt = np.linalg.svd(jac(foot))
    u, W = U[:, 5], Vt[5:].T
    rel_full = kin.keep[fam._rel_red]
    D = np.empty((W.shape[1], len(rel_full)))
    for c, j in enumerate(rel_full):
        e = np.zeros(arm.nq)
        e[j] = h
        D[:, c] = u @ ((jac(foot + e) - jac(foot - e)) / (2 * h)) @ W
    N = np.linalg.svd(D)[2][: fam.codim].T
    o = off[rel_full]
    t = o - N @ (N.T @ o)
    return float(np.linalg.norm(t) / max(np.linalg.norm(o), 1e-300))


@pytest.mark.parametrize("name", ["panda", "xarm7"])
def test_map_foot_points_agree_with_the_old_projection(name, singular_map):
    arm, m = singular_map(name)
    rng = np.random.default_rng(5)
    for fam in m.families:
        Q = _near(fam, 10, rng, 0.2)
        d, off, b = fam.distance(Q, radius=0.3)
        for i, q in enumerate(Q):
            d_old, off_old, b_old = _old_map_distance(fam, q, 0.3)
            assert np.isfinite(d[i]) == np.isfinite(d_old), (fam.name, i, d[i], d_old)
            if not np.isfinite(d_old):
                continue
            # never farther (to the tangent tolerance); nearer where the old corrections stopped short
            assert d[i] <= d_old + 1e-8, (fam.name, i, d[i], d_old)
            assert _ratio(arm, m.frame, q + off[i]) <= 1e-9
            if fam.related and d[i] > 1e-6:
                assert _tangential_fraction(arm, fam, q, off[i]) <= 1e-4, (fam.name, i)


def test_map_distance_batch_and_hot_path_agree(singular_map):
    """SingularMap.distance_batch (one compiled call per family), MapFamily.distance_into (the
    control loop's) and SingularityDistance.nearest_batch give the same nearest distance."""
    arm, m = singular_map("panda")
    rng = np.random.default_rng(2)
    Q = np.vstack([_near(f, 5, rng, 0.2) for f in m.families])
    names, d, D = m.distance_batch(Q)
    sd = SingularityDistance(m)
    n2, d2, D2 = sd.nearest_batch(Q)
    assert np.array_equal(d, d2) and np.array_equal(D, D2)
    off = np.empty(arm.nq)
    for q, dq, name in zip(Q, d, names):
        d1, _ = m[name].distance_into(np.ascontiguousarray(q), np.inf, off)
        assert d1 == dq


# ----------------------------------------------------------------------------- determinism and bounds
def test_distances_are_deterministic_and_history_free(singular_map):
    """The same configuration gives bit-identical answers, whatever was asked before (queries in
    forward and in reverse order, a fresh distance object)."""
    arm, m = singular_map("xarm7")
    rng = np.random.default_rng(4)
    walk = _near(m.families[0], 1, rng, 0.15) + np.linspace(0, 0.3, 40)[:, None] * rng.normal(size=arm.nq) / 3
    for maps in (m, tuple(COMPLETE)):
        Qw = walk if maps is m else _near(MISSING[2], 1, rng, 0.1) + np.linspace(0, 0.3, 40)[:, None] * 0.2
        sd = SingularityDistance(maps)
        fwd = [sd.query(q, 0.3) for q in Qw]
        bwd = [sd.query(q, 0.3) for q in Qw[::-1]][::-1]
        fresh = [SingularityDistance(maps).query(q, 0.3) for q in Qw]
        for a, b_, c in zip(fwd, bwd, fresh):
            for x, y, z in zip(a, b_, c):
                assert np.array_equal(x, y) and np.array_equal(x, z)
    f = m.families[0]
    Q = _near(f, 8, rng, 0.2)
    first = f.distance(Q, radius=0.3)
    second = f.distance(Q, radius=0.3)
    assert all(np.array_equal(x, y) for x, y in zip(first, second))
    for fam in MISSING:
        Qr = _near(fam, 8, rng, 0.2)
        a, b_ = fam.distance(Qr), fam.distance(Qr)
        assert all(np.array_equal(x, y) for x, y in zip(a, b_))


def test_the_projection_has_a_bounded_cost(singular_map):
    """Uniform configurations (mostly far from the family), no radius: the J + SVD evaluations per
    row never exceed the caps (Gauss–Newton ≤ iters + 1, corrections ≤ refine, polish ≤ iters + 1)."""
    arm, m = singular_map("xarm7")
    f = m.families[0]
    kin = f._kin
    Q = np.random.default_rng(0).uniform(-np.pi, np.pi, size=(40, arm.nq))
    for i in range(len(Q)):
        d, off, b = np.empty(1), np.empty((1, arm.nq)), np.empty(1, np.int64)
        # from q alone; then with the other starts: 2R screening evaluations and SEED_PROJECTIONS more projections
        for seed_radius, projections, screens in ((0.0, 1, 0), (0.3, 1 + SEED_PROJECTIONS, 2 * len(f._rel64))):
            evals = rank_distance_into(Q[i : i + 1], np.full(1, np.inf), kin.chain, f._keep64, kin.revolute,
                                       f._pin64, f._combo_k, f._rel64, f.codim, 40, 0.25, 12, 1e-6, seed_radius, -1,
                                       d, off, b, np.empty((1, kin.n)))
            assert evals <= len(f._combo_k) * (projections * (2 * 41 + 12) + screens)


# ----------------------------------------------------------------------------- ∂J/∂q and ∇(σ_min/σ_max)
@pytest.mark.parametrize("name", ["rtr6", "panda", "xarm7", "ur5"])
def test_jacobian_derivative_matches_pinocchio_and_differences(name):
    arm = pnskit.load_arm() if name == "rtr6" else pnskit.load_robot(name)
    fid = arm.frame_id(arm.end_frame)
    ck = ChainKernel.from_model(arm.model, fid)
    rng = np.random.default_rng(8)
    h = 1e-6
    for _ in range(3):
        q = rng.uniform(-2, 2, arm.nq)
        J, dJ = np.empty((6, arm.nq)), np.empty((arm.nq, 6, arm.nq))
        jacobian_derivative_into(q, ck.chain, J, dJ)
        Jp, dJp = jacobian_derivatives(arm, q)
        assert np.abs(J - Jp).max() < 1e-12 and np.abs(dJ - dJp).max() < 1e-12
        fd = np.array([(arm.frame_jacobian(q + h * e, fid) - arm.frame_jacobian(q - h * e, fid)) / (2 * h)
                       for e in np.eye(arm.nq)])
        assert np.abs(dJ - fd).max() < 1e-8


@pytest.mark.parametrize("name", ["rtr6", "panda", "xarm7"])
def test_sigma_ratio_gradient_matches_differences_and_the_guard(name):
    arm = pnskit.load_arm() if name == "rtr6" else pnskit.load_robot(name)
    fid = arm.frame_id(arm.end_frame)
    ck = ChainKernel.from_model(arm.model, fid)
    guard = ConditioningGuard(arm)
    rng = np.random.default_rng(9)
    h = 1e-6

    def ratio(x):
        s = np.linalg.svd(arm.frame_jacobian(x, fid), compute_uv=False)
        return s[-1] / s[0]

    for _ in range(4):
        q = rng.uniform(-2, 2, arm.nq)
        r, g = sigma_ratio_gradient(arm, q)
        r2, g2 = sigma_ratio_gradient(ck, q)
        assert r == r2 and np.array_equal(g, g2)
        r_old, g_old = guard.ratio_gradient(q)
        assert abs(r - r_old) < 1e-14 and np.abs(g - g_old).max() < 1e-12
        assert abs(r - ratio(q)) < 1e-14
        fd = np.array([(ratio(q + h * e) - ratio(q - h * e)) / (2 * h) for e in np.eye(arm.nq)])
        assert np.abs(g - fd).max() < 1e-7
        out = np.empty(arm.nq)
        assert sigma_ratio_gradient_into(q, ck.chain, out) == r and np.array_equal(out, g)  # deterministic


@pytest.mark.parametrize("which", ["complete", "panda"])
def test_compiled_query_equals_the_full_evaluation(which, singular_map):
    """``query`` (one compiled pass over the stacked members and the wrist relations, then the
    map's families) returns exactly the members that ``all_distances`` (every member, in full)
    puts within the radius, with the same distances; ``sd(q)`` the nearest of them."""
    maps = tuple(COMPLETE) if which == "complete" else singular_map("panda")[1]
    fams = [m for m in (maps if which == "complete" else maps.families) if not hasattr(m, "matrix")]
    rng = np.random.default_rng(12)
    Q = np.vstack([_near(f, 6, rng, 0.35) for f in fams])
    sd = SingularityDistance(maps)
    D, off, _ = sd.all_distances(Q)
    for q, dq, oq in zip(Q, D, off):
        idx, d, o = SingularityDistance(maps).query(q, 0.3)
        want = np.flatnonzero(dq < 0.3)
        assert sorted(idx.tolist()) == want.tolist()
        order = np.argsort(idx)
        assert np.allclose(d[order], dq[want], rtol=0, atol=1e-12)
        assert np.allclose(o[order], oq[want], rtol=0, atol=1e-12)
        name, dn, _ = sd(q)
        assert dn == pytest.approx(dq.min(), abs=1e-12) and name == sd.names[int(np.argmin(dq))]
