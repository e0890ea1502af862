"""Solvers, their results and run logs pickle (``multiprocessing``, ``dask.distributed``) and step the same after.

A solver with the distance layer holds the arm's singular map: on the bundled arm the wrist
relations' closed forms (``pnskit.singularity.complete``), on the Panda its numerical map.
Each is pickled, unpickled and stepped from seeded configurations and twists; the commands
must equal the original's bit for bit, and so must a Planner run's log.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import pnskit
from pnskit.control import JointPath, Planner


def _requests(arm, n: int, seed: int):
    rng = np.random.default_rng(seed)
    return [(arm.random_configuration(rng), np.r_[rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.1])
            for _ in range(n)]


@pytest.mark.parametrize("name", ["rtr6", "panda"])
def test_solver_pickles_and_steps_the_same(name):
    arm = pnskit.load_arm() if name == "rtr6" else pnskit.load_robot(name)
    solver = pnskit.PNS(arm, avoid_singularities=True)
    copy = pickle.loads(pickle.dumps(solver))
    assert copy is not solver
    for q, x in _requests(arm, 12, seed=7):
        a = solver.step(q, x, qdot_prev=np.zeros(arm.nq), dt=1e-3)
        b = copy.step(q, x, qdot_prev=np.zeros(arm.nq), dt=1e-3)
        assert np.array_equal(a.qdot, b.qdot)
        assert np.array_equal(a.singular_values, b.singular_values)
        r = pickle.loads(pickle.dumps(a))  # a result, with its state and deferred fields
        assert np.array_equal(r.qdot, a.qdot) and r.status == a.status


def test_planner_log_pickles():
    arm = pnskit.load_arm()
    q0 = np.r_[0.0, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
    ref = JointPath(duration=0.2, arm=arm, q_start=q0, q_end=q0 + 0.05)
    log = Planner(arm, pnskit.PNS(arm, avoid_singularities=True)).run(q0, ref)
    back = pickle.loads(pickle.dumps(log))
    assert np.array_equal(back.q, log.q) and np.array_equal(back.qdot, log.qdot)
