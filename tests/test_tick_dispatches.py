"""How often a control tick enters compiled code: the step is one compiled call.

Every numba dispatcher a pnskit module outside the kernel holds is wrapped by a counter; a seeded
approach task near the map runs through the Planner with the default avoidance. A tick makes two
entries: E's kinematics with the joint path's tick (``joint_path_state_sample_into``: the reference
needs E's pose before the step), and the whole step — envelope box, distance query, force, PNS core,
sphere rows, guard row, step QP — in ``avoidance_step_into``.
"""

from __future__ import annotations

import collections
import json
import sys
from pathlib import Path

from numba.core.registry import CPUDispatcher

import pnskit
from pnskit.control import Planner
from pnskit.control.tasks import Task

DATA = Path(__file__).parent / "data" / "tasks_rtr6.json"


def test_a_tick_near_the_map_enters_compiled_code_twice_the_step_once(arm, monkeypatch):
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
    for part in ("joint_path_state_sample_into", "avoidance_step_into"):
        assert counts[part] == ticks, per_tick
    assert sum(counts.values()) <= 2 * ticks + 20, per_tick
