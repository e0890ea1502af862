"""Compile (or load from the on-disk cache) every kernel once: :func:`warmup`."""

from __future__ import annotations

import math
import time

import numpy as np

from ._common import SIGMA_FLOOR
from .avoidance_step import avoidance_step_into, buffer_sizes
from .batch import gram_lambda_min_batch, jacobians_batch, min_singular_values_batch, singular_values_batch
from .cartesian_preview import bound_at, bound_table_into, rollout_into
from .chain import ROW
from .chain_kernel import ChainKernel
from .conditioning import guard_bound, guard_kind, guard_row_into, sigma_ratio_gradient_into
from .control_step import (
    assemble_step,
    control_step_fields_into,
    control_step_into,
    prepare_step,
    report_step_into,
    unsound_row,
)
from .control_tick import joint_path_tick_into
from .distance import stacked_distances
from .envelope import envelope_box_into
from .jacobian_derivative import jacobian_derivative_into, revolute_mask
from .joint_path import joint_path_sample_into, joint_path_state_sample_into, sample_layout
from .linalg import singular_values, small_svd, svd_into
from .map_query import map_query_into
from .nullspace_qp import solve_nullspace_basis_into, solve_nullspace_step
from .pns_core import handle_singular_values, modify_singular_values, pns_core
from .rank_projection import rank_distance_into, track_size, tracked_distance_into
from .ratio_bound import min_ratio_kinematics, ratio_at_least
from .relations import relation_distance_into
from .rotation import log3_row_major
from .rrt_connect import grow as rrt_grow
from .rrt_connect import seed as rrt_seed
from .speed_passes import reachability_into, speed_passes_into, velocity_curve_into
from .sphere_collision import (
    jacobian_rates_into,
    min_distances,
    min_ratio,
    motion_valid,
    motion_valid_bounded,
    near_pairs,
    pair_distances_into,
    pair_minima,
    screen_states,
    sphere_centres_into,
    sphere_rates_into,
    states_valid,
    well_conditioned,
)
from .sphere_collision import state_valid as sphere_state_valid
from .sphere_rows import braking_speed, sphere_rows_into, sphere_step_into
from .spline_eval import cubic_values_into
from .step import pns_buffer_into, step_layout
from .step_qp import solve_step_qp
from .step_records import STATUS_CLOSED_FORM, QPReport, StepBuffers, StepConstants, StepProblem, StepQPData


def _demo_chain() -> ChainKernel:
    """A 3-joint chain (revolute z, prismatic z, revolute z) of an 8-column Jacobian, for :func:`warmup`."""
    chain = np.zeros((4, ROW))
    aa = np.diag([0.0, 0.0, 1.0])
    sk = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    for k in range(3):
        chain[k, 2] = 0.1
        chain[k, 5] = 1.0
        chain[k, 33] = 1.0 if k == 1 else 0.0
        chain[k, 34] = k
        if k == 1:
            chain[k, 6:15] = np.eye(3).ravel()
        else:
            chain[k, 6:15] = aa.ravel()
            chain[k, 15:24] = (np.eye(3) - aa).ravel()
            chain[k, 24:33] = sk.ravel()
    chain[3, 2] = 0.1
    chain[3, 3:12] = np.eye(3).ravel()
    chain[3, 12] = 8
    return ChainKernel(chain)


def _warm_control_step(J: np.ndarray, x: np.ndarray, w: np.ndarray) -> None:
    """Both ends of :func:`control_step_into` (the closed form and the QP), and its library path,
    with the records' types :class:`~pnskit.pns.step_qp.StepQP` passes (plain tuples into the
    compiled call, the records themselves into the stages)."""
    consts = StepConstants(1e8, 1e12, 1e10, 1e16, 1e20, 1e6, 1e-4, 1e-7, 0, 1e-6, True)
    V = small_svd(J)[2]
    A = np.vstack([np.eye(8)[:1], np.ones((1, 8)) / math.sqrt(8.0)])
    lo_r, hi_r, level = np.array([-0.1, -0.1]), np.array([0.1, np.inf]), np.array([0, 1], np.int64)
    none = np.empty(0)
    out = StepBuffers(np.empty(8), np.empty(2, np.int64), np.empty(8), np.empty(8))
    for lim in (10.0, 1e-3):
        box = np.full(8, lim)
        closed = StepProblem(J, x, np.zeros(8), none, w, 1.0, -box, box, A, lo_r, hi_r, level, True, 1.0, 0.0, none,
                             none, V)
        qp = closed._replace(z_r=w, exact=False, scale_max=0.5, track_weight=1.0, track_velocity=w,
                             track_correction=w)
        for problem in (closed, qp, qp._replace(exact=True, right_vectors=np.zeros((0, 0)))):
            control_step_into(tuple(problem), tuple(consts), tuple(out))
            control_step_fields_into(tuple(problem), tuple(consts), tuple(out))
    unsound_row(A, lo_r, hi_r)
    prep = prepare_step(closed)
    data = assemble_step(closed, prep, consts)
    y, on = np.empty(9), np.empty(data.l.shape[0])
    solve_nullspace_step(data, 1, 6, V, 6, closed.qdot_unc, 0, y, on)
    solve_nullspace_basis_into(J, x, V, 6, closed.qdot_unc, data.H, data.g, data.H_relaxed, data.g_relaxed,
                               data.lower, data.upper, data.A, data.l, data.u, data.w_slack, 1, 6, 0, np.empty(8),
                               np.empty(7))
    report_step_into(closed, prep, np.zeros(9), np.zeros(8), QPReport(0, 0, 8, 0.0), consts, out)
    report_step_into(closed, prep, np.zeros(8), none, QPReport(STATUS_CLOSED_FORM, 0, 0, 0.0), consts, out)


_WARM = False


def warmup() -> float:
    """Compile (or load from the on-disk cache) every kernel once per process, so that no control
    step loads or compiles code (a first call of a cached kernel costs 20–70 ms); returns the
    seconds it took (0 once done)."""
    global _WARM
    if _WARM:
        return 0.0
    t0 = time.perf_counter()
    _warm_all()
    _WARM = True
    return time.perf_counter() - t0


def warm_part(part: int) -> float:
    """Compile one of the two halves of :func:`warmup` (0: the step — SVD, eqs. 12–13, chain, step QP;
    1: the map — batches, distances, envelope), so that two processes can fill the on-disk cache
    side by side (``make`` does, on a fresh machine); returns the seconds it took."""
    if part not in (0, 1):
        raise ValueError(f"part must be 0 or 1, got {part!r}")
    t0 = time.perf_counter()
    (_warm_step if part == 0 else _warm_map)()
    return time.perf_counter() - t0


def _warm_all() -> None:
    _warm_step()
    _warm_map()


def _warm_step() -> None:
    J = np.arange(48, dtype=float).reshape(6, 8) / 48.0 + np.eye(6, 8)
    small_svd(J)
    small_svd(np.ascontiguousarray(J[:, :5]))
    singular_values(J)
    handle_singular_values(np.array([2.0, 1.0, 0.0]), 1e-3, SIGMA_FLOOR)
    modify_singular_values(np.array([2.0, 1.0, 0.0]), 0.1)
    x = np.ones(6)
    w = np.ones(8)
    none = np.empty(0)
    pns_core(J, x, 1e-3, SIGMA_FLOOR, none, w, True)
    pns_core(J, x, 1e-3, SIGMA_FLOOR, w, w, False)
    ck = _demo_chain()
    q = np.zeros(8)
    ck.jacobian(q)
    ck.kinematics(q)
    ck.step_core(q, x, 1e-3, none, w, True)
    ck.step_into(q, x, 1e-3, none, w, True, np.empty(step_layout(8)["size"][0]))
    pns_buffer_into(ck.jacobian(q), x, 1e-3, SIGMA_FLOOR, none, w, True, np.empty(step_layout(8)["size"][0]))
    joint_path_sample_into(0.5, 1.0, q, w, 1.0, ck.chain, q, np.zeros(3), np.eye(3),
                           np.empty(sample_layout(8)["size"].start))
    joint_path_state_sample_into(0.5, 1.0, q, w, 1.0, ck.chain, q, np.empty((6, 8)), np.empty(3), np.empty((3, 3)),
                                 np.empty(sample_layout(8)["size"].start))
    rows = np.ones((1, 8)) / math.sqrt(8.0)
    solve_step_qp(StepQPData(np.eye(8), -w, np.eye(8), -w, -w, w, rows, np.full(1, -0.1), np.full(1, np.inf),
                             np.array([1, 0]), np.ones(1)), 100, np.empty(8), np.empty(1))
    _warm_control_step(J, x, w)
    _warm_avoidance_step(ck)
    qd = np.zeros((2, 8))
    rollout_into(q.copy(), np.ascontiguousarray(ck.chain), np.zeros((2, 3)), np.tile(np.eye(3), (2, 1, 1)),
                 np.zeros((2, 6)), 0, 0.0, 0, 1, 1.0, 0.01, 5e-3, -w, w, qd)
    sb2 = np.empty(2)
    bound_at(0.0, 0.0, 0.01, 1, sb2, bound_table_into(qd, 2, 0.01, w, w, 0.5, sb2))


def _warm_avoidance_step(ck: ChainKernel) -> None:
    """The one-call control step (:mod:`.avoidance_step`) with the argument types
    :class:`pnskit.avoidance.fused.FusedTerms` and the solver pass (a map of one stacked member far from q,
    no mapped family, the guard on; from q alone and from a given J, with and without a tracked path).
    ``tests/test_reproducible.py`` checks that a run compiles no other signature."""
    m, M = 8, 1
    e = np.ones(m)
    i64 = np.int64
    consts = (1e8, 1e12, 1e10, 1e16, 1e20, 1e6, 1e-4, 1e-7, 0, 4e-7, True)
    C = np.zeros((1, m))
    C[0, 1] = 1.0
    query = (True, C, np.array([2.5]), np.ones((1, 1)), np.zeros((1, 1), i64), np.zeros(1, i64), 1,
             np.zeros((0, 15), i64), np.zeros((0, 11)), np.ones(m, np.bool_), 30, 0.25, 32, True, 1e-9, np.zeros(m + 2))
    families = (np.ascontiguousarray(ck.chain), np.zeros(0, i64), np.zeros(0, np.bool_), np.zeros(0, i64), np.zeros(0),
                np.zeros(0, i64), np.zeros((0, 12), i64), 40, 0.25, 12, 1e-6, 0.3, np.zeros(0), 2)
    joints = np.array([1, 2], i64)
    sphere = (e.copy(), 0.3, 0.1, 0.9, 5.0, 0.5, 0.05, 0.2, True, 1.0, 0.1, 2.0, joints, np.ones(2), np.ones(2), M,
              1e-12)
    guard = (True, np.ones(m, np.bool_), 3.0, 5e-3, 0.2, 5.0, 0.1, 0.5, e.copy())
    terms = (sphere, (0.3, 0.5), guard)
    q = np.full(m, 0.3)
    x = np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    for J, track in ((np.zeros((0, 0)), (0.0, np.zeros(0), np.zeros(0), e.copy())),
                     (ck.jacobian(q), (1.0, np.zeros(m), np.zeros(m), e * math.sqrt(2.0)))):
        kept, kept_i, scratch, scratch_i = buffer_sizes(m, M, len(joints), 1)
        work = (np.empty(kept), np.empty(kept_i, i64), np.empty(scratch), np.empty(scratch_i, i64))
        core, box = (1e-3, SIGMA_FLOOR, e.copy(), True), (e.copy(), e.copy(), -e, e.copy(), True, True, True)
        avoidance_step_into(q, np.ascontiguousarray(J), np.ascontiguousarray(ck.chain), x, np.zeros(m), 1e-3, 1.0,
                            track, core, box, query, families, terms, consts, work)
    sample = np.empty(sample_layout(m)["size"].start)
    joint_path_tick_into((0.5, 1.0, q, e.copy(), 1.0, ck.chain), q, np.empty((6, m)), np.empty(3), np.empty((3, 3)),
                         sample, 1e4, (1.0, e * math.sqrt(2.0)), np.ascontiguousarray(ck.chain), np.zeros(m), 1e-3, 1.0,
                         core, box, query, families, terms, consts, work)
    log3_row_major(sample[9:18])


def _warm_map() -> None:
    ck = _demo_chain()
    e8 = np.ones(8)
    braking_speed(0.1, 1.0, 1e-3)
    sphere_rows_into(np.array([0.05, 0.095, 0.2]), np.ones((3, 8)) * 0.05, np.ones(8), e8, 1e-12, 0.3, 0.1, 0.9, 5.0,
                     0.5, 0.05, 1e-3, np.empty((6, 8)), np.empty(6), np.empty(6, np.int64), np.empty(6, np.int64))
    sphere_step_into(np.array([0.05, 0.095, 0.2]), np.ones((3, 8)) * 0.05, np.ones(8), e8, 1e-12, 0.3, 0.1, 0.9, 5.0,
                     0.5, 0.05, 1e-3, 0.05, 2.0, 0.02, 3, np.empty((6, 8)), np.empty(6), np.empty(6, np.int64),
                     np.empty(6, np.int64), np.empty(1))
    stacked_distances(np.zeros(8), np.ones((2, 8)), np.zeros(2), np.ones((1, 2)), np.zeros((1, 1), np.int64),
                      np.empty(2), np.empty(1), np.empty(1, np.int64))
    envelope_box_into(np.zeros(8), np.empty(0), 1e-3, e8, e8, -e8, e8, True, True, True, np.empty(8), np.empty(8))
    Q = np.zeros((4, 8))
    for par in (True, False):
        jacobians_batch(Q, ck.chain, par)
        min_singular_values_batch(Q, ck.chain, par)
        singular_values_batch(Q, ck.chain, par)
    gram_lambda_min_batch(np.eye(6)[None])
    _warm_distances(ck)
    _warm_spheres(ck)
    speed_passes_into(np.full(3, 1.0), np.ones((3, 2)), np.ones((3, 2)), np.full(2, 0.5), np.zeros(3))
    reachability_into(np.ones((3, 2)), np.zeros((3, 2)), np.ones(2), np.ones(3), np.full(2, 0.5), np.zeros((3, 2)),
                      np.zeros(3))


def _warm_spheres(ck: ChainKernel) -> None:
    """The compiled sphere checks (the planners' validity for spherized arms)."""
    spheres = np.array([[1.0, 0.0, 0.0, 0.1, 0.05], [3.0, 0.0, 0.0, 0.1, 0.05], [3.0, 0.0, 0.0, 0.1, 0.1]])
    obstacles = np.zeros((3, 16))
    obstacles[:, 0] = (0.0, 1.0, 2.0)
    obstacles[:, 1] = 1.0
    obstacles[:, 4:13] = np.eye(3).ravel()
    obstacles[:, 13:16] = 0.1
    pairs = np.array([[0, 1], [0, 3], [1, 4], [1, 5]], np.int64)
    groups = np.array([[0, 1, 2, 2], [1, 4, 2, 2]], np.int64)
    q, q1 = np.zeros(8), np.full(8, 0.1)
    lo, hi = np.full(8, -1.0), np.full(8, 1.0)
    C = np.empty((3, 3))
    sphere_centres_into(q, ck.chain, spheres, np.empty((len(ck.chain), 12)), C)
    pair_distances_into(C, spheres, obstacles, pairs, np.empty(4))
    min_distances(q[None], ck.chain, spheres, obstacles, pairs, np.empty(1))
    near_pairs(q[None], ck.chain, spheres, obstacles, pairs, 0.02, np.empty((1, 4), np.bool_))
    sphere_state_valid(q, lo, hi, ck.chain, ck.chain, spheres, obstacles, pairs, groups, 0.0, 1e-3)
    states_valid(q[None], lo, hi, ck.chain, ck.chain, spheres, obstacles, pairs, groups, 0.0, 1e-3,
                 np.empty(1, np.bool_))
    well_conditioned(np.eye(6, 8), 1e-3)
    min_ratio(np.zeros((3, 8)), ck.chain, 2)
    ratio_at_least(np.eye(6, 8), 1e-3)
    velocity_curve_into(np.ones((2, 2)), np.ones((2, 2)), np.ones(2), np.ones(2), np.empty(2), np.empty((2, 2)),
                        np.empty((2, 2)))
    cubic_values_into(np.zeros((4, 1, 2)), np.array([0.0, 1.0]), np.array([0.5]), np.empty((1, 2)), np.empty((1, 2)),
                      np.empty((1, 2)))
    min_ratio_kinematics(np.zeros((3, 8)), ck.chain, 2, np.empty((3, 6, 8)), np.empty((3, 3)), np.empty((3, 3, 3)))
    pair_minima(q[None], ck.chain, spheres, obstacles, pairs, np.empty(4))
    screen_states(q[None], lo, hi, ck.chain, ck.chain, spheres, obstacles, pairs, np.arange(4), groups, 0.02, 1e-3,
                  np.zeros(4, np.bool_), np.empty(1, np.int8), np.zeros((1, 4), np.bool_))
    motion_valid(q, q1, 0.01, lo, hi, ck.chain, ck.chain, spheres, obstacles, pairs, groups, 0.0, 1e-3, 1e-3)
    rates, jrates = np.empty((len(spheres), len(ck.chain) - 1)), np.empty(8)
    sphere_rates_into(ck.chain, spheres, lo, hi, rates)
    jacobian_rates_into(ck.chain, lo, hi, jrates)
    motion_valid_bounded(q, q1, 0.01, lo, hi, ck.chain, ck.chain, spheres, obstacles, pairs, groups, 0.0, 1e-3, 1e-3,
                         rates, jrates)
    rrt_seed(0)
    nodes = np.zeros((2, 4, 8))
    nodes[1, 0] = q1
    rrt_grow(nodes, np.full((2, 4), -1, np.int64), np.ones(2, np.int64), np.zeros(2, np.int64), 1, 1.5, 0.01, lo, hi,
             ck.chain, ck.chain, spheres, obstacles, pairs, groups, 0.0, 1e-3)


def _warm_distances(ck: ChainKernel) -> None:
    """The nonlinear families' distances and the conditioning gradient, with the argument types
    the distance layer and the guard pass."""
    q = np.linspace(0.1, 0.8, 8)
    Q = q[None, :].copy()
    i64 = np.int64
    d, b = np.empty(1), np.empty(1, i64)
    off = np.empty((1, 8))
    relation_distance_into(Q, 0, np.array([0.3, 0.4, 0.25]), np.array([2, 3, 4, 5], i64),
                           np.array([False, True, True, True]), np.array([2, 6], i64), np.zeros((1, 2)),
                           np.ones(8, np.bool_), 100, 0.25, 32, d, off, b)
    rank_distance_into(Q, np.full(1, 0.3), ck.chain, np.arange(8, dtype=i64), np.ones(8, np.bool_),
                       np.array([0], i64), np.zeros((1, 1)), np.array([2, 3], i64), 1, 40, 0.25, 12, 1e-6, 0.3, -1,
                       d, off, b, np.empty((1, 8)))
    tracked_distance_into(q, 0.3, ck.chain, np.arange(8, dtype=i64), np.ones(8, np.bool_), np.array([0], i64),
                          np.zeros((1, 1)), np.array([2, 3], i64), 1, 40, 0.25, 12, 1e-6, 0.3, 2,
                          np.zeros(track_size(8, 1, 8)), np.empty(8))
    rel_int = np.array([[1, 1, 0, 2, 3, 4, 5, 0, 1, 1, 1, 1, 2, 2, 6]], i64)
    out = (np.empty(2, i64), np.empty(2), np.empty((2, 8)), np.empty(2, i64))
    for nearest in (False, True):
        map_query_into(q, 0.3, nearest, np.eye(8)[:2].copy(), np.zeros(2), np.ones((2, 2)),
                       np.zeros((2, 1), i64), np.array([0, 1], i64), 1, rel_int, np.array([[0.3, 0.4, 0.25, 0.0, 0.0]]),
                       np.ones(8, np.bool_), 100, 0.25, 32, np.empty(2), *out)
    J = np.empty((6, 8))
    jacobian_derivative_into(q, ck.chain, J, np.empty((8, 6, 8)))
    sigma_ratio_gradient_into(q, ck.chain, np.empty(8))
    U, s, V = np.empty((6, 6)), np.empty(6), np.empty((8, 8))
    svd_into(J, True, U, s, V)
    rev, ones, row, box = revolute_mask(ck.chain, 8), np.ones(8), np.empty(8), np.ones(8)
    for has_box in (True, False):
        guard_row_into(J, U, s, V, rev, -box, box, has_box, False, 5e-3, 0.2, 5.0, 1e-3, 0.1, 0.5, ones, row,
                       np.empty(2))
    guard_kind(0.01, -0.1, row, -box, box, True, False, 5e-3, 0.2)
    guard_bound(0.01, 1.0, row, 5e-3, 5.0, -1.0, 0.1, 0.5, ones)


