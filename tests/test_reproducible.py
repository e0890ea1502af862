"""No hidden state: a run depends on its inputs only.

The same seeded tasks run twice in this process (with other runs in between, on other arms and
tasks, so that any cache, warm start or pool a run leaves behind would be used by the next) and
once in a fresh interpreter; the logs are compared byte for byte (every array's bytes, every
label). And no kernel is compiled or loaded from the disk cache during a run: the Planner loads
them all before the first tick (a first call of a cached kernel costs 20–70 ms, a step's budget
many times over), checked by the dispatchers' signatures in a fresh interpreter.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

import pnskit
from pnskit.control import Planner, StraightLine
from pnskit.control.tasks import Task

DATA = Path(__file__).parent / "data" / "tasks_rtr6.json"


def digest(log) -> str:
    """sha256 over every field of a log: array bytes (with dtype and shape), labels, scalars."""
    h = hashlib.sha256()
    for f in dataclasses.fields(log):
        v = getattr(log, f.name)
        h.update(f.name.encode())
        if isinstance(v, np.ndarray):
            h.update(str((v.dtype, v.shape)).encode())
            h.update(np.ascontiguousarray(v).tobytes())
        elif hasattr(v, "__len__") and not isinstance(v, str):
            h.update(repr(list(v)).encode())
        else:
            h.update(repr(v).encode())
    return h.hexdigest()


def run_tasks() -> list[str]:
    """The digests of the seeded runs: two tasks near the map with the default avoidance, one
    from the singular home pose."""
    arm = pnskit.load_arm()
    data = json.loads(DATA.read_text())
    out = []
    for task in (Task.from_dict(data["approach"][3]), Task.from_dict(data["feasible"][2])):
        log = Planner(arm, pnskit.PNS(arm, avoid_singularities=True), rate=1000.0).run(task.q_start,
                                                                                      task.reference(arm))
        out.append(digest(log))
    home = arm.neutral()
    home[arm.joint_index("TL")] = 0.3
    line = StraightLine(duration=0.5, start=arm.placement(home), end=arm.position(home) + [0.0, 0.025, 0.0],
                        gain=10.0, profile="constant")
    out.append(digest(Planner(arm, pnskit.PNS(arm, avoid_singularities=True)).run(home, line)))
    return out


def _fresh(code: str) -> str:
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         cwd=Path(__file__).parent)
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout.strip().splitlines()[-1]


def test_identical_inputs_give_identical_logs_in_this_process_and_in_a_fresh_one():
    first = run_tasks()
    # other work in between: other tasks, another arm, another backend
    arm = pnskit.load_arm()
    data = json.loads(DATA.read_text())
    for d in data["approach"][:2]:
        t = Task.from_dict(d)
        Planner(arm, pnskit.PNS(arm, avoid_singularities=True, qp="daqp")).run(t.q_start, t.reference(arm))
    panda = pnskit.load_robot("panda")
    q = panda.neutral()
    Planner(panda, pnskit.PNS(panda)).run(q, lambda t: np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.1]), duration=0.2)
    second = run_tasks()
    assert first == second
    fresh = _fresh("import json, test_reproducible as t; print(json.dumps(t.run_tasks()))")
    assert json.loads(fresh) == first


def test_no_kernel_is_compiled_or_loaded_during_a_run():
    code = """
import importlib, json, pkgutil
import numpy as np
from numba.core.registry import CPUDispatcher
import pnskit, pnskit.kernel as K
from pnskit.control import Planner
from pnskit.control.tasks import Task

def signatures():
    out = {}
    for mi in pkgutil.iter_modules(K.__path__):
        mod = importlib.import_module("pnskit.kernel." + mi.name)
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == mod.__name__:
                out[mi.name + "." + name] = sorted(map(str, obj.signatures))
    return out

arm = pnskit.load_arm()
data = json.load(open("data/tasks_rtr6.json"))
tasks = [Task.from_dict(d) for d in data["approach"][4:8] + data["feasible"][:2]]
Planner(arm, pnskit.PNS(arm)).run(tasks[0].q_start, tasks[0].reference(arm), duration=None)
before = signatures()
for t in tasks:
    for avoid in (False, True):
        Planner(arm, pnskit.PNS(arm, avoid_singularities=avoid), rate=1000.0).run(t.q_start, t.reference(arm))
home = arm.neutral(); home[1] = 0.3
Planner(arm, pnskit.PNS(arm, avoid_singularities=True)).run(home, lambda t: np.array([0.05, 0, 0, 0, 0, 0.0]),
                                                            duration=0.5)
after = signatures()
new = {k: [s for s in v if s not in before.get(k, [])] for k, v in after.items()}
print(json.dumps({k: v for k, v in new.items() if v}))
"""
    assert json.loads(_fresh(code)) == {}
