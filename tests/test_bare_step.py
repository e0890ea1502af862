"""The bare kinematic query's direct path (``PNS.step(q, ẋ)``: one compiled call, no Problem) against
the general path ``solve(build_problem(q, ẋ))`` — bit for bit, field by field — and its input errors."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import pnskit
from pnskit.errors import InputError
from pnskit.pns import PNS, StepStatus

ARM = pnskit.load_arm()
SOLVERS = {
    "paper": PNS.paper(ARM),
    "default": PNS(ARM),
    "weighted": PNS(ARM, weights=np.linspace(0.5, 2.0, ARM.nq)),
    "epsilon": PNS.paper(ARM, epsilon=0.05),
}


def _requests(n: int, seed: int):
    """Seeded configurations (any: near-singular ones too, where eq. 13 modifies σ) and twists,
    plus the home pose and a pose on a singularity."""
    rng = np.random.default_rng(seed)
    Q = [ARM.random_configuration(rng) for _ in range(n)]
    Q += [np.zeros(ARM.nq), np.r_[0.0, 0.3, np.zeros(ARM.nq - 2)]]
    return [(q, rng.normal(size=6) * rng.uniform(0.01, 3.0)) for q in Q]


def _fields(r) -> list:
    st = r.state
    arrays = [r.qdot, r.qdot_particular, r.qdot_unconstrained, r.null_space_basis, r.t, r.singular_values,
              r.singular_values_modified, r.modified, r.jacobian, r.xdot, st.translation, st.rotation,
              st.singular_values, *st.singular_vectors]
    return ([(a.dtype, a.shape, a.tobytes()) for a in arrays]
            + [r.sigma_crit, r.status, r.algorithm, r.task_scale, r.active_constraints, r.dropped_constraints,
               repr(r.diagnostics), r.qp_status, r.envelope, repr(r), st.dt, st.qdot_prev, st.box])


@pytest.mark.parametrize("name", list(SOLVERS))
def test_the_direct_path_returns_the_general_paths_result_bit_for_bit(name):
    solver = SOLVERS[name]
    modified = 0
    for q, x in _requests(60, seed=11):
        direct = solver.step(q, x)
        general = solver.solve(solver.build_problem(q, x))
        assert _fields(direct) == _fields(general)
        assert direct.diagnostics.terms is direct.state.diagnostics
        modified += bool(direct.modified.any())
    assert modified > 0  # the handled (eq. 13) branch is among the requests


def test_the_direct_result_reads_and_writes_as_a_step_result():
    q, x = _requests(1, seed=3)[0]
    r = SOLVERS["paper"].step(q, x)
    assert r.status is StepStatus.CLOSED_FORM and r.diagnostics.solver == "closed_form"
    back = pickle.loads(pickle.dumps(r))
    assert _fields(back) == _fields(r)
    d = r.diagnostics
    r.diagnostics = type(d)(solver="x")
    assert r.diagnostics.solver == "x"


def test_inputs_the_direct_path_does_not_take_get_the_general_paths_errors_and_results():
    solver = SOLVERS["paper"]
    q, x = _requests(1, seed=5)[0]
    with pytest.raises(InputError, match="q"):
        solver.step(np.full(ARM.nq, np.nan), x)
    with pytest.raises(InputError, match="xdot"):
        solver.step(q, np.r_[x[:5], np.inf])
    with pytest.raises(InputError, match="xdot"):
        solver.step(q, x[:5])
    # huge twists: the scaled path (diagnostics.scaled), as before
    huge = solver.step(q, x * 1e120)
    assert huge.diagnostics.scaled and np.all(np.isfinite(huge.qdot))
    # a list and float32 are converted; the same command as the float64 array
    assert np.array_equal(solver.step(list(q), x).qdot, solver.step(q, x).qdot)
    assert np.array_equal(solver.step(q.astype(np.float32), x).qdot,
                          solver.step(q.astype(np.float32).astype(float), x).qdot)


def test_step_diagnostics_init_keeps_the_dataclass_fields_order_and_defaults():
    """StepDiagnostics' hand-written __init__ (outcome.py) against its dataclass fields."""
    import dataclasses
    import inspect

    from pnskit.pns.outcome import StepDiagnostics

    params = list(inspect.signature(StepDiagnostics.__init__).parameters.values())[1:]
    fs = dataclasses.fields(StepDiagnostics)
    assert [p.name for p in params] == [f.name for f in fs]
    for p, f in zip(params, fs, strict=True):
        if f.default is not dataclasses.MISSING:
            assert p.default == f.default
    d = StepDiagnostics()
    assert d.terms == {} and d.terms is not StepDiagnostics().terms
    values = {f.name: object() for f in fs}
    made = StepDiagnostics(**values)
    assert all(getattr(made, k) is v for k, v in values.items())
    with pytest.raises(dataclasses.FrozenInstanceError):
        made.solver = "x"  # type: ignore[misc]
    assert dataclasses.replace(made, solver="y").solver == "y"


def test_every_step_result_field_is_set_on_the_direct_result():
    """The direct path stores StepResult's fields one by one: none may be left unset."""
    import dataclasses

    from pnskit.pns import StepResult

    q, x = _requests(1, seed=9)[0]
    direct = SOLVERS["default"].step(q, x)
    general = SOLVERS["default"].solve(SOLVERS["default"].build_problem(q, x))
    for f in dataclasses.fields(StepResult):
        a, b = getattr(direct, f.name), getattr(general, f.name)
        assert type(a) is type(b), f.name


def test_every_step_result_field_is_set_on_a_control_steps_result():
    """PNS._result stores StepResult's fields one by one too."""
    import dataclasses

    from pnskit.pns import StepResult

    q, x = _requests(1, seed=10)[0]
    r = SOLVERS["default"].step(q, x, qdot_prev=np.zeros(ARM.nq), dt=1e-3)
    assert isinstance(r, StepResult)
    for f in dataclasses.fields(StepResult):
        getattr(r, f.name)


def test_a_control_steps_diagnostics_and_status_are_the_same_whichever_is_read_or_written_first():
    """A control step's diagnostics and status are made when first read (PNS._control_step): any
    order of access, a diagnostics written before either is read, and a pickle give the same values,
    and the status is step_status of the step's own diagnostics — on steps that hit the envelope."""
    import copy

    from pnskit.pns.outcome import step_status

    solver = PNS(ARM, avoid_singularities=True)
    seen = set()
    for q, x in _requests(12, seed=14):
        x = x * 20.0  # fast: the box and the rows bind, the task is scaled or relaxed on some
        args = dict(qdot_prev=np.zeros(ARM.nq), dt=1e-3)
        first = solver.step(q, x, **args)
        status, diag = first.status, repr(first.diagnostics)
        assert status is step_status(first.diagnostics, first.task_scale)
        second = solver.step(q, x, **args)
        assert repr(second.diagnostics) == diag and second.status is status
        third = solver.step(q, x, **args)
        third.diagnostics = type(third.diagnostics)(solver="x")  # written before the status is read
        assert third.status is status and third.diagnostics.solver == "x"
        assert copy.copy(solver.step(q, x, **args)).status is status
        # pickled (on a solver without the distance layer: its state's memo holds the map's closures)
        plain = SOLVERS["default"].step(q, x, **args)
        back = pickle.loads(pickle.dumps(SOLVERS["default"].step(q, x, **args)))
        assert back.status is plain.status and repr(back.diagnostics) == repr(plain.diagnostics)
        seen.add(status)
    assert len(seen) > 1, seen


def test_the_direct_results_deferred_fields_are_the_same_whichever_is_read_or_written_first():
    """The fields made from the buffer on first read (PNS._bare_step): any first access, a write
    before any read, copy and dataclasses.replace give the general path's values."""
    import copy
    import dataclasses

    solver = SOLVERS["weighted"]
    q, x = _requests(1, seed=12)[0]
    general = _fields(solver.solve(solver.build_problem(q, x)))
    assert _fields(solver.step(q, x)) == general
    for name in ("state", "t", "modified", "diagnostics", "status"):
        r = solver.step(q, x)
        getattr(r, name)
        assert _fields(r) == general, name
    r = solver.step(q, x)
    t_new = np.arange(float(solver.k))
    r.t = t_new  # written before anything was made: kept, the others made as before
    assert r.t is t_new and r.qdot_particular.tobytes() == general[1][2]
    r = solver.step(q, x)
    assert _fields(copy.copy(r)) == general
    replaced = dataclasses.replace(r, task_scale=0.5)
    assert replaced.task_scale == 0.5 and _fields(replaced)[:10] == general[:10]


def test_every_problem_field_is_set_by_build_problem():
    """PNS._from_buffer stores Problem's fields one by one: none may be left unset."""
    import dataclasses

    from pnskit.pns import Problem

    q, x = _requests(1, seed=13)[0]
    for solver in SOLVERS.values():
        pr = solver.build_problem(q, x)
        for f in dataclasses.fields(Problem):
            getattr(pr, f.name)
