"""How often a control tick enters compiled code: once, the path's sample and the step together.

Every numba dispatcher a pnskit module outside the kernel holds is wrapped by a counter; a seeded
approach task near the map runs through the Planner with the default avoidance. A tick makes one
entry, ``joint_path_tick_into``: E's kinematics and the joint path's sample with its orientation
feedback, then the whole step — envelope box, distance query, force, PNS core, sphere rows, guard
row, step QP. And that one call is the two-call tick (the path's ``sample_state``, then ``step``)
bit for bit: the logs of both are byte-identical.
"""

from __future__ import annotations

import collections
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

import pnskit
import pnskit.pns.solver as solver_module
from pnskit import PNS
from pnskit.avoidance.defaults import map_for_arm
from pnskit.avoidance.distance import SingularityDistance
from pnskit.control import JointPath, Planner
from pnskit.control.tasks import Task, approach_tasks
from pnskit.state import ArmState
from test_reproducible import digest

DATA = Path(__file__).parent / "data" / "tasks_rtr6.json"


def test_a_tick_near_the_map_enters_compiled_code_once(arm, monkeypatch):
    task = Task.from_dict(json.loads(DATA.read_text())["approach"][3])
    solver = pnskit.PNS(arm, avoid_singularities=True)  # imports every module a step uses
    counts: collections.Counter[str] = collections.Counter()

    def counted(name, f):
        def call(*a, **k):
            counts[name] += 1
            return f(*a, **k)
        return call

    for modname, mod in list(sys.modules.items()):
        if modname.startswith("pnskit.") and not modname.startswith("pnskit.kernel.") or modname == \
                "pnskit.kernel.chain_kernel":
            for name, obj in list(vars(mod).items()):
                if isinstance(obj, CPUDispatcher):
                    monkeypatch.setattr(mod, name, counted(name, obj))
    log = Planner(arm, solver, monitor=None).run(task.q_start, task.reference(arm), duration=None)
    ticks = len(log.t)
    assert ticks > 100 and log.fault is None  # an approach task may end late (it stops before the map)
    per_tick = {name: n / ticks for name, n in counts.items()}
    # a few calls outside the ticks (the run's start and its end)
    assert all(n <= ticks + 10 for n in counts.values()), per_tick
    assert counts["joint_path_tick_into"] == ticks, per_tick
    assert sum(counts.values()) <= ticks + 20, per_tick


@pytest.mark.parametrize("name", ["rtr6", "xarm7"])
def test_the_one_call_tick_is_the_two_call_tick_bit_for_bit(name, arm, monkeypatch):
    """Seeded approach tasks (seed 5, not the suite's others) with the one-call tick and with the tick the
    Planner took before (the path's ``sample_state``, then ``step``: ``path_step`` declining): byte-identical
    logs; and the one-call tick was taken (its dispatch counted)."""
    robot = arm if name == "rtr6" else pnskit.load_robot(name)
    sd = SingularityDistance(map_for_arm(robot), joint_names=robot.joint_names)
    one_call = solver_module.joint_path_tick_into
    calls = collections.Counter()

    def counted(*a):
        calls["tick"] += 1
        return one_call(*a)

    for task in approach_tasks(robot, sd, 2, seed=5):
        digests = []
        for declined in (False, True):
            if declined:
                monkeypatch.setattr(PNS, "path_step", lambda self, *a: None)
            else:
                monkeypatch.setattr(solver_module, "joint_path_tick_into", counted)
            log = Planner(robot, PNS(robot, avoid_singularities=True), monitor=None).run(
                task.q_start, task.reference(robot))
            monkeypatch.undo()
            assert log.fault is None and len(log.t) > 100
            digests.append(digest(log))
        assert digests[0] == digests[1]
    assert calls["tick"] > 1000


def test_path_step_is_step_of_its_sample(arm):
    """``PNS.path_step`` against ``PNS.step`` of the sample it wrote: the same command, σ and rows, bit for bit —
    for a tick inside the one-call range and for one whose twist exceeds the step's twist cap (×10⁵ the path's
    speed: the step scales time, by its own path)."""
    rng = np.random.default_rng(11)
    solver = PNS(arm, avoid_singularities=True)
    inside = (arm.lower + 0.05, arm.upper - 0.05)
    q_a = np.clip(arm.neutral() + rng.uniform(-0.4, 0.4, arm.nq), *inside)
    path = JointPath(arm=arm, q_start=q_a, q_end=np.clip(q_a + rng.uniform(-0.3, 0.3, arm.nq), *inside), duration=1.0)
    for rate_factor in (1.0, 1e5):
        st = ArmState(arm, q_a + 0.01, solver._fid)
        args = path.tick_arguments(0.4, st)
        assert args is not None
        args = (args[0], args[1] * rate_factor, *args[2:])
        sample = np.empty(path.sample_size)
        prev = rng.uniform(-0.05, 0.05, arm.nq)
        res = solver.path_step(st, args, sample, prev, 1e-3, 0.9)
        assert st.has_jacobian
        xdot, _, (v, c) = path.unpack_tick(sample)
        if rate_factor > 1.0:
            assert np.abs(xdot).max() > solver_module.TWIST_CAP
        again = solver.step(ArmState(arm, q_a + 0.01, solver._fid), xdot.copy(), qdot_prev=prev, dt=1e-3,
                            qdot_ref=v.copy(), qdot_correction=c.copy(), scale_max=0.9)
        assert np.array_equal(res.qdot, again.qdot)
        assert np.array_equal(res.singular_values, again.singular_values)
        assert res.task_scale == again.task_scale
        assert res.active_constraints == again.active_constraints
