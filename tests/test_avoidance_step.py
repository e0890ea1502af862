"""The one-call control step (``kernel.avoidance_step``) against the composed step, field by field.

``PNS(arm, avoid_singularities=True).step(q, ẋ, qdot_prev=…, dt=…)`` runs the whole step in one compiled
call where its terms are the distance layer's and the inputs are clean; ``solve(build_problem(...))``
composes the same step term by term (the reference). On seeded runs of every arm — approach tasks
through the Planner, steps from the home pose and from members of the map's families, random steps with
tracked joint paths and previews — every field of the result, its diagnostics and status, and what the
step leaves on the state (its memo and terms) are the composed step's bit for bit.
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

import pnskit
import pnskit.pns.solver as solver_module
from pnskit.avoidance.defaults import map_for_arm
from pnskit.avoidance.distance import SingularityDistance
from pnskit.control import Planner
from pnskit.control.tasks import approach_tasks
from pnskit.errors import InputError
from pnskit.pns.constraint import Rows
from pnskit.pns.envelope import Envelope
from pnskit.state import ArmState

ARRAYS = ("qdot", "qdot_particular", "qdot_unconstrained", "null_space_basis", "t", "singular_values",
          "singular_values_modified", "modified", "jacobian", "xdot")
VALUES = ("sigma_crit", "task_scale", "active_constraints", "dropped_constraints", "status", "algorithm")
DIAGNOSTICS = ("solver", "qp_outcome", "qp_iterations", "relaxation", "envelope", "box_repaired", "drop_reasons",
               "path_error", "terms")


def _arm(name: str) -> pnskit.Arm:
    return pnskit.load_arm() if name == "rtr6" else pnskit.load_robot(name)


def _same(a, b, where: str) -> None:
    """Every field of two step results equal, bit for bit (``a`` the one-call step's)."""
    assert type(a).__name__ == "_FusedResult", where
    assert type(b).__name__ != "_FusedResult", where
    for f in ARRAYS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), (where, f, x, y)
    for f in VALUES:
        assert getattr(a, f) == getattr(b, f), (where, f, getattr(a, f), getattr(b, f))
    da, db = a.diagnostics, b.diagnostics
    for f in DIAGNOSTICS:
        assert getattr(da, f) == getattr(db, f), (where, f, getattr(da, f), getattr(db, f))
    for x, y in zip(da.bounds, db.bounds, strict=True):
        assert np.array_equal(x, y), (where, "bounds")
    sa, sb = a.state, b.state
    assert sa.dt == sb.dt and sa.diagnostics == sb.diagnostics, where
    assert np.array_equal(sa.box[0], sb.box[0]) and np.array_equal(sa.box[1], sb.box[1]), where
    assert np.array_equal(sa.translation, sb.translation) and np.array_equal(sa.rotation, sb.rotation), where
    # the keys name their owners (the twin solvers' own terms): compared by their other parts, in order
    assert [k[1:] for k in sa.memo] == [k[1:] for k in sb.memo], where
    for va, vb in zip(sa.memo.values(), sb.memo.values(), strict=True):
        if isinstance(va, tuple):
            assert all(np.array_equal(x, y) for x, y in zip(va, vb, strict=True)), where
        else:
            assert va == vb, where


class _Twin:
    """A solver for the Planner that runs both steps each tick, checks them equal and passes the composed
    one on (the run follows the reference path)."""

    def __init__(self, arm) -> None:
        self.fused = pnskit.PNS(arm, avoid_singularities=True)
        self.composed = pnskit.PNS(arm, avoid_singularities=True)
        self.frame = self.fused.frame
        self.arm = arm
        self.ticks = 0
        self.solves = 0

    def step(self, q, xdot, qdot_prev=None, dt=None, qdot_ref=None, qdot_correction=None, scale_max=1.0):
        kw = dict(qdot_prev=qdot_prev, dt=dt, qdot_ref=qdot_ref, qdot_correction=qdot_correction, scale_max=scale_max)
        a = self.fused.step(q.copy(), xdot, **kw)
        b = self.composed.solve(self.composed.build_problem(q.copy(), xdot, **kw))
        _same(a, b, f"tick {self.ticks}")
        self.ticks += 1
        self.solves += a.diagnostics.solver != "closed_form"
        return b


@pytest.mark.parametrize("name", ["rtr6", "panda", "xarm7"])
def test_approach_tasks_match_the_composed_step(name):
    arm = _arm(name)
    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    task = approach_tasks(arm, sd, 2, seed=4)[1]
    twin = _Twin(arm)
    log = Planner(arm, twin, monitor=None).run(task.q_start, task.reference(arm), duration=0.6)
    assert twin.ticks == len(log.t) > 500
    assert twin.solves > 50  # the runs reach the step QP, not only the closed form


def _starts(arm, rng) -> list[np.ndarray]:
    """The home pose (bundled arm), a member of each family of the arm's map (sampled, or the mapper's first
    member), random configurations."""
    out = [arm.random_configuration(rng) for _ in range(3)]
    if arm.nq == 8:
        out.append(np.r_[0.0, 0.3, np.zeros(6)])  # on five families at once
    for fam in map_for_arm(arm) or ():
        sample = getattr(fam, "sample", None)
        S = np.atleast_2d(sample(20, rng=3)) if sample is not None else getattr(fam, "members", np.zeros((0, arm.nq)))
        if len(S):
            inside = S[np.all((S >= arm.lower) & (S <= arm.upper), axis=1)]
            if len(inside):
                out.append(np.ascontiguousarray(inside[0], dtype=float))
    return out


@pytest.mark.parametrize("name", ["rtr6", "panda", "xarm7", "ur5"])
def test_random_steps_match_the_composed_step(name):
    """Seeded steps from singular and random starts: random twists (both signs), previous commands at the
    limits, tracked joint paths, previews below 1, periods from 0.5 to 4 ms."""
    arm = _arm(name)
    rng = np.random.default_rng(21)
    fused = pnskit.PNS(arm, avoid_singularities=True)
    composed = pnskit.PNS(arm, avoid_singularities=True)
    n = 0
    for q in _starts(arm, rng):
        for _ in range(12):
            x = rng.normal(size=6) * rng.choice([0.01, 0.1, 1.0])
            kw = dict(qdot_prev=rng.uniform(-1, 1, arm.nq) * arm.velocity_limit, dt=float(rng.choice([5e-4, 1e-3, 4e-3])),
                      scale_max=float(rng.choice([1.0, rng.uniform()])))
            if rng.uniform() < 0.5:
                kw["qdot_ref"] = rng.normal(size=arm.nq) * 0.2
                kw["qdot_correction"] = rng.normal(size=arm.nq) * 0.01
            a = fused.step(q.copy(), x, **kw)
            b = composed.solve(composed.build_problem(q.copy(), x, **kw))
            _same(a, b, f"q={q.tolist()} x={x.tolist()}")
            n += 1
    assert n >= 36


def _count_dispatches(monkeypatch) -> list[str]:
    """Every call into a numba dispatcher from Python, by the function's name (calls between compiled
    functions do not pass through Python and are not counted)."""
    calls: list[str] = []
    base = CPUDispatcher.__call__

    def counted(self, *a, **k):
        calls.append(self.py_func.__name__)
        return base(self, *a, **k)

    monkeypatch.setattr(CPUDispatcher, "__call__", counted)
    return calls


def test_a_control_step_is_one_compiled_call(monkeypatch):
    arm = pnskit.load_arm()
    solver = pnskit.PNS(arm, avoid_singularities=True)
    rng = np.random.default_rng(2)
    qs = [np.r_[0.0, 0.3, np.zeros(6)]] + [arm.random_configuration(rng) for _ in range(19)]
    xs = [rng.normal(size=6) * 0.1 for _ in qs]
    for q, x in zip(qs, xs, strict=True):  # first calls (imports, caches) before counting
        solver.step(q, x, qdot_prev=np.zeros(8), dt=1e-3)
    calls = _count_dispatches(monkeypatch)
    for q, x in zip(qs, xs, strict=True):
        solver.step(q, x, qdot_prev=np.zeros(8), dt=1e-3)  # J from the solver's chain
        state = ArmState(arm, q, arm.frame_id(arm.end_frame), jacobian=arm.jacobian(q))
        calls.clear()
        solver.step(state, x, qdot_prev=np.zeros(8), dt=1e-3, qdot_ref=np.zeros(8), scale_max=0.5)
        assert calls == ["avoidance_step_into"]
    calls.clear()
    for q, x in zip(qs, xs, strict=True):
        solver.step(q, x, qdot_prev=np.zeros(8), dt=1e-3)
    assert calls == ["avoidance_step_into"] * len(qs)


class _Extra:
    """A constraint of the user's: one row on the first joint."""

    def rows(self, q, qdot):
        return Rows.at_most(np.eye(8)[:1], np.array([0.01]), ("extra",), "safety")


def test_other_inputs_and_terms_take_the_composed_path():
    arm = pnskit.load_arm()
    solver = pnskit.PNS(arm, avoid_singularities=True)
    reference = pnskit.PNS(arm, avoid_singularities=True)
    q = np.r_[0.1, 0.4, 0.3 * np.ones(6)]
    x = np.array([0.05, 0.0, -0.02, 0.0, 0.1, 0.0])
    prev = np.zeros(8)
    # another layout or a read-only array: a float64 copy, the same step (the twins see the same sequence:
    # the distance query's Lipschitz skip remembers the last evaluation)
    ro = q.copy()
    ro.flags.writeable = False
    for qi in (np.repeat(q, 2)[::2], ro):
        want = reference.solve(reference.build_problem(q, x, qdot_prev=prev, dt=1e-3))
        _same(solver.step(qi, x, qdot_prev=prev, dt=1e-3), want, "copied input")
    # not finite: the composed path's error, naming the joint
    bad = q.copy()
    bad[3] = np.nan
    with pytest.raises(InputError, match="UA"):
        solver.step(bad, x, qdot_prev=prev, dt=1e-3)
    # a huge twist: a control step solves the same direction slower (pns.solver.TWIST_CAP), in one call
    # as in the composed step, and reports the scale of the twist as given
    huge = x * 1e120
    want = reference.solve(reference.build_problem(q, huge, qdot_prev=prev, dt=1e-3))
    got = solver.step(q, huge, qdot_prev=prev, dt=1e-3)
    _same(got, want, "huge twist")
    assert np.isfinite(got.qdot).all() and got.xdot is huge and 0.0 < got.task_scale < 1e-120
    # extra rows for one step, an explicit z_r, or a solver whose terms changed: composed
    extra = _Extra()
    assert type(solver.step(q, x, constraints=[extra], qdot_prev=prev, dt=1e-3)).__name__ != "_FusedResult"
    assert type(solver.step(q, x, np.zeros(8), qdot_prev=prev, dt=1e-3)).__name__ != "_FusedResult"
    solver.add(constraints=[extra])
    assert type(solver.step(q, x, qdot_prev=prev, dt=1e-3)).__name__ != "_FusedResult"
    solver.constraints.pop()
    assert type(solver.step(q, x, qdot_prev=prev, dt=1e-3)).__name__ == "_FusedResult"
    # an envelope replaced after construction: the step packs anew and matches the composed step with it
    # (fresh twins: a new pack's query has no last evaluation for its Lipschitz skip)
    twins = [pnskit.PNS(arm, avoid_singularities=True) for _ in range(2)]
    for s_ in twins:
        s_.step(q, x, qdot_prev=prev, dt=1e-3)
        s_.envelope = Envelope(arm, velocity=True, acceleration=False, position=True)
    want = twins[1].solve(twins[1].build_problem(q + 0.5, x, qdot_prev=prev, dt=1e-3))
    _same(twins[0].step(q + 0.5, x, qdot_prev=prev, dt=1e-3), want, "replaced envelope")
    # a library QP backend, the paper's step: composed
    assert pnskit.PNS(arm, avoid_singularities=True, qp="proxqp")._fused_pack() is None
    assert pnskit.PNS.paper(arm, avoid_singularities=True)._fused_pack() is None


def test_deferred_fields_read_in_any_order_copy_and_pickle():
    arm = pnskit.load_arm()
    solver = pnskit.PNS(arm, avoid_singularities=True)
    reference = pnskit.PNS(arm, avoid_singularities=True)
    q = np.r_[0.0, 0.3, np.zeros(6)]
    x = np.array([0.03, 0.02, -0.01, 0.0, 0.0, 0.0])
    want = reference.solve(reference.build_problem(q, x, qdot_prev=np.zeros(8), dt=1e-3))
    orders = (ARRAYS, ARRAYS[::-1], ("status",) + ARRAYS, ("diagnostics",) + ARRAYS)
    for order in orders:
        got = solver.step(q, x, qdot_prev=np.zeros(8), dt=1e-3)
        for f in order:
            getattr(got, f)
        _same(got, want, f"order {order[0]}")
    got = solver.step(q, x, qdot_prev=np.zeros(8), dt=1e-3)
    copies = [copy.copy(got), copy.deepcopy(got)]
    got.state = None  # its memo holds the map's compiled relations, which do not pickle (composed likewise)
    copies.append(pickle.loads(pickle.dumps(got)))
    for clone in copies:
        for f in ARRAYS:
            assert np.array_equal(getattr(clone, f), getattr(want, f)), f
        assert clone.status == want.status and clone.diagnostics.solver == want.diagnostics.solver
    got = solver.step(q, x, qdot_prev=np.zeros(8), dt=1e-3)
    got.t = np.zeros(2)  # a written field stays written (the others are made first)
    assert np.array_equal(got.t, np.zeros(2)) and np.array_equal(got.qdot_unconstrained, want.qdot_unconstrained)


def test_planner_logs_match_with_and_without_the_one_call_step(monkeypatch):
    """The same seeded Planner run, once with the one-call step and once with it switched off: the logs
    are equal bit for bit."""
    arm = pnskit.load_robot("panda")
    sd = SingularityDistance(map_for_arm(arm), joint_names=arm.joint_names)
    task = approach_tasks(arm, sd, 1, seed=7)[0]

    def run():
        log = Planner(arm, pnskit.PNS(arm, avoid_singularities=True), monitor=None).run(
            task.q_start, task.reference(arm), duration=0.5)
        return np.concatenate([log.q.ravel(), log.qdot.ravel(), np.asarray(log.task_scale, float).ravel()])

    fused = run()
    monkeypatch.setattr(solver_module.PNS, "_fused_step", lambda self, *a: None)
    monkeypatch.setattr(solver_module.PNS, "path_step", lambda self, *a: None)  # the one-call tick is one too
    calls = []
    composed_entry = solver_module.StepQP.solve

    def counted(self, *a, **k):
        calls.append(1)
        return composed_entry(self, *a, **k)

    monkeypatch.setattr(solver_module.StepQP, "solve", counted)
    assert np.array_equal(fused, run())
    assert len(calls) > 100  # the second run took the composed step
