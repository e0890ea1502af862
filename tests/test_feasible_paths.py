"""Feasible paths: E motions that a conditioned joint path realises, on which the pseudo-inverse fails.

The tasks (``tests/data/tasks_rtr6.json``, written by ``benchmarks/make_tasks.py`` with a seeded
search, :func:`pnskit.control.tasks.feasible_paths`): E follows the motion of a straight joint
path q_a → q_b (a :class:`~pnskit.control.JointPath`, timed within 0.8 of the arm's limits). The
file is data, not an answer: every task's qualifying property is checked again here with oracles
of its own —

* the joint path is conditioned: σ_min/σ_max ≥ 5·10⁻³ at samples 5 mrad apart, from numpy's SVD of
  Pinocchio's Jacobian (so a controller that keeps the path *can* keep the arm conditioned);
* the pseudo-inverse walks into the map on it: ``pnskit.PseudoInverse`` through the Planner at
  500 Hz reaches σ_min/σ_max < 10⁻³.

Asserted for the default controllers (``PNS(arm)`` and ``PNS(arm, avoid_singularities=True)``,
1 kHz, every step of the log): E within 1 mm of the reference, σ_min/σ_max ≥ 10⁻³ (numpy's SVD of
Pinocchio's J at the logged q), the envelope (speed, acceleration from consecutive commands,
position), and the reference finished (late is allowed: the task is time-scaled, not bent).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import pnskit
from oracles import sigma_ratios
from pnskit.control import Planner
from pnskit.control.preview import PreviewOptions
from pnskit.control.reference import PosesOnly
from pnskit.control.tasks import Task

ARM = pnskit.load_arm()
TASKS = [Task.from_dict(d) for d in json.loads(
    (Path(__file__).parent / "data" / "tasks_rtr6.json").read_text())["feasible"]]
CHUNKS = 4


def _envelope(log, dt: float = 1e-3) -> None:
    v, a = ARM.velocity_limit, ARM.acceleration_limit
    assert np.isfinite(log.q).all() and np.isfinite(log.qdot).all()
    assert np.all(np.abs(log.qdot) <= v * (1 + 1e-12) + 1e-15)
    qdd = np.diff(np.vstack([np.zeros(ARM.nq), log.qdot]), axis=0) / dt  # from rest
    assert np.all(np.abs(qdd) <= a * (1 + 1e-9) + 1e-9)
    q_next = log.q + dt * log.qdot
    assert np.all(q_next >= ARM.lower - 1e-12) and np.all(q_next <= ARM.upper + 1e-12)


def test_there_are_enough_tasks():
    assert len(TASKS) >= 20


@pytest.mark.parametrize("chunk", range(CHUNKS))
def test_every_task_qualifies_by_its_own_oracle(chunk):
    for task in TASKS[chunk::CHUNKS]:
        n = int(np.ceil(np.max(np.abs(task.q_end - task.q_start)) / 5e-3)) + 1
        Q = task.q_start + np.linspace(0.0, 1.0, n)[:, None] * (task.q_end - task.q_start)
        assert sigma_ratios(ARM, Q, ARM.end_frame).min() >= 5e-3
        pinv = Planner(ARM, pnskit.PseudoInverse(ARM), rate=500.0, monitor=None).run(task.q_start,
                                                                                     task.reference(ARM))
        assert sigma_ratios(ARM, pinv.q, ARM.end_frame).min() < 1e-3


@pytest.mark.parametrize("avoid", [False, True], ids=["pns", "pns+avoidance"])
@pytest.mark.parametrize("chunk", range(CHUNKS))
def test_the_default_controllers_keep_every_feasible_path(chunk, avoid):
    worst = []
    for task in TASKS[chunk::CHUNKS]:
        solver = pnskit.PNS(ARM, avoid_singularities=avoid)
        log = Planner(ARM, solver, rate=1000.0, monitor=None, max_delay=3.0 * task.duration).run(
            task.q_start, task.reference(ARM))
        _envelope(log)
        # the logged E is Pinocchio's FK of the logged q (the error below is measured on it)
        fk = np.array([ARM.placement(q).translation for q in log.q[::50]])
        np.testing.assert_allclose(fk, log.position[::50], atol=1e-9)
        track = float(np.nanmax(log.tracking_error))
        ratio = float(sigma_ratios(ARM, log.q, ARM.end_frame).min())
        worst.append((round(track * 1e3, 3), round(ratio, 4), round(float(log.t[-1] - task.duration), 2)))
        assert track <= 1e-3, worst  # E within 1 mm of the reference at every step
        assert ratio >= 1e-3, worst
        assert log.completed, worst  # late, not stopped
    print("(max path error [mm], min σ ratio, delay [s]):", worst)


def _opaque(task: Task, speedup: float) -> tuple[Task, PosesOnly]:
    fast = dataclasses.replace(task, duration=task.duration * speedup)
    inner = fast.reference(ARM)
    return fast, PosesOnly.of(inner)


@pytest.mark.parametrize("index", [9, 12])
def test_opaque_references_are_slowed_not_relaxed(index):
    """The feasible paths given as opaque references (target and twist only), timed at 0.6 of their
    duration so that the joint limits bind (the joint path then needs up to 1.33× the speed limits):
    the Cartesian preview (:mod:`pnskit.control.preview`) slows E down ahead, and E stays within 1 mm
    of the path, conditioned, inside the envelope, finished late. Tasks 9 and 12 of the 27 (without
    the preview: 5.1 mm and 1.2 mm off the path; 11 and 7 also leave it, by 15.8 and 2.9 mm — all
    27 at 0.6 and at 1.0 are measured in ``benchmarks/bench_preview.py``). Without the preview
    (``preview=None``, the default) task 9 fails here."""
    task, ref = _opaque(TASKS[index], 0.6)
    log = Planner(ARM, pnskit.PNS(ARM, avoid_singularities=True), rate=1000.0, monitor=None,
                  max_delay=3.0 * task.duration, preview=PreviewOptions()).run(task.q_start, ref)
    _envelope(log)
    track = float(np.nanmax(log.tracking_error))
    assert track <= 1e-3, track
    assert float(sigma_ratios(ARM, log.q[::5], ARM.end_frame).min()) >= 1e-3
    assert log.completed
    # the task was slowed (the preview engaged), not only at the end
    assert float(log.task_scale.min()) < 0.9


def test_a_bent_opaque_path_on_the_panda_keeps_e_within_a_millimetre():
    """A conditioned, bent joint curve of the Panda (σ ratio ≥ 0.03 along it, never nearer than 0.37 rad to the
    map, timed within 0.6 of the limits), shown to the controller as poses and twists only (a probe's seed):
    its self-motion brings the arm to 0.275 rad of the map, inside d_safe. The paper's radial profile there
    is a soft row (below the task); as a safety row it had made the step leave the path by 19.7 mm."""
    from pnskit.control.reference import Reference, quintic

    panda = pnskit.load_robot("panda")
    qa = np.array([1.290328780566142, -0.3754482101804064, 2.2684623473945007, -2.1363158916842666,
                   -0.7194827134333455, 2.839741357887632, -0.12486616797702554])
    qb = np.array([2.185437478523321, -0.3417505286585016, 1.3031051498153858, -2.507207910287931,
                   -0.9577102128372265, 3.0659706329915464, -0.22584727038931124])
    bend = np.array([-0.004437007858719054, -0.18898761628142594, 0.24669302033499133, 0.1993533388505364,
                     0.1103487437870342, 0.011963648032064789, -0.08514643536266103])
    duration = 2.6701541429904205

    def curve(t):
        s, ds = quintic(t, duration)
        return (qa + s * (qb - qa) + np.sin(np.pi * s) * bend,
                ds * ((qb - qa) + np.pi * np.cos(np.pi * s) * bend))

    @dataclasses.dataclass
    class Opaque(Reference):
        def target(self, t):
            M = panda.placement(curve(t)[0])
            return M.translation.copy(), M.rotation.copy()

        def twist(self, t):
            q, qd = curve(t)
            return panda.jacobian(q, panda.end_frame) @ qd

    Q = np.array([curve(t)[0] for t in np.linspace(0.0, duration, 600)])
    assert sigma_ratios(panda, Q, panda.end_frame).min() >= 0.03  # the curve qualifies, by numpy's SVD
    log = Planner(panda, pnskit.PNS(panda, avoid_singularities=True), max_delay=3 * duration, monitor=None).run(
        qa, Opaque(duration=duration, gain=20.0))
    assert log.completed
    assert np.nanmax(log.tracking_error) <= 1e-3
    assert sigma_ratios(panda, log.q[::5], panda.end_frame).min() >= 1e-3
