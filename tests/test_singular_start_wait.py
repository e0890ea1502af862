"""Leaving an exact singularity: E stays on the path while the reference waits (docs/limitations.md).

From a member of a family of the bundled arm's complete map (``COMPLETE``; σ_min/σ_max ≈ 0, checked
by numpy's SVD of Pinocchio's J) the task is time-scaled to s = 0 while the null space leaves the
map. The escape rows (the sphere's ``sphere_escape`` and the guard's ``guard:escape``) are soft: below
the task. They were kept, with their slack, in the QP stages that relax the task, and there traded
their slack against the path error: E moved at 1–3 cm/s while s = 0 and left 5 cm lines by up to
8.7 mm (A6). Now the stages that relax the task leave the soft rows out
(:func:`pnskit.kernel.control_step.task_penalised`).

The lines are the worst of the seeded sweep of the limitations page (14 starts: the home pose and the
first in-limit member of each family's ``sample(60, rng=3)``; 4 directions each from
``default_rng(0)``, in that order; ``StraightLine`` of 5 cm in 1 s, gain 100, through the ``Planner``
with ``monitor=None, max_delay=3.0``), run to the reference's end (so through the whole wait). Checked
with independent evidence only — Pinocchio's FK of every logged q and the arm's limits: E within 1 mm
of the segment, E's speed from consecutive FK positions ≤ 10⁻⁴ m/s on every tick with s = 0, and
the envelope. The bare ``PNS`` has no escape rows; its lines that left the path (the greedy time
scale carried the arm fast along a nearly lost direction into a joint-limit brake) stay on it with
the planner's Cartesian preview, which a test runs on the bare and the guarded controller.
≈ 13 000 ticks in all, and 150 random steps (~10 s single core).
"""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from oracles import envelope, positions, sigma_ratios
from pnskit.control import Planner, StraightLine
from pnskit.control.preview import PreviewOptions
from pnskit.singularity import COMPLETE

ARM = pnskit.load_arm()
HOME = np.r_[0.0, 0.3, np.zeros(6)]
LENGTH = 0.05  # [m]
DURATION = 1.0  # [s]
PATH_TOL = 1e-3  # [m]
WAIT_SPEED = 1e-4  # [m/s]: the band (< 1e-6) and one step's second-order drift, far below the 1–3e-2 of the defect


def _lines() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The sweep's lines by name ``family/k``: (q0, unit direction), drawn as the sweep draws them."""
    starts = [("home", HOME)]
    for family in COMPLETE:
        inside = [q for q in family.sample(60, rng=3) if np.all(q >= ARM.lower) and np.all(q <= ARM.upper)]
        if inside:
            starts.append((family.name, inside[0]))
    rng = np.random.default_rng(0)
    out = {}
    for name, q0 in starts:
        for k in range(4):
            d = rng.normal(size=3)
            out[f"{name}/{k}"] = (q0, d / np.linalg.norm(d))
    return out


LINES = _lines()


def _run(line: str, solver, preview: PreviewOptions | None = None) -> tuple[float, float]:
    """(E's largest distance from the segment [m], E's largest speed while s = 0 [m/s])."""
    q0, d = LINES[line]
    assert sigma_ratios(ARM, q0[None])[0] < 1e-8, line  # a singular start
    p0 = ARM.position(q0)
    ref = StraightLine(duration=DURATION, start=ARM.placement(q0), end=p0 + LENGTH * d, gain=100.0)
    log = Planner(ARM, solver, monitor=None, max_delay=3.0, preview=preview).run(q0, ref)
    assert log.fault is None
    dt = 1.0 / log.rate
    vmax, amax, inside = envelope(ARM, log.t, log.q)
    assert inside and vmax <= 1.0 + 1e-9 and amax <= 1.0 + 1e-6, (line, vmax, amax)
    Q = np.vstack([log.q, log.q[-1] + dt * log.qdot[-1]])
    P = positions(ARM, Q, ARM.end_frame) - p0
    along = np.clip(P @ d, 0.0, LENGTH)
    off = float(np.max(np.linalg.norm(P - np.outer(along, d), axis=1)))
    speed = np.linalg.norm(np.diff(P, axis=0), axis=1) / dt  # tick k's command moves E from P[k] to P[k + 1]
    waiting = np.asarray(log.task_scale) == 0.0
    return off, float(speed[waiting].max(initial=0.0))


@pytest.mark.parametrize("line", ["A6/0", "A1/2", "A3/0"])
def test_the_escape_waits_on_the_path(line):
    """The guarded controller's worst lines (8.7, 2.5 and 2.4 mm off before): on the path, E still
    while s = 0."""
    off, wait_speed = _run(line, pnskit.PNS(ARM, avoid_singularities=True))
    assert off <= PATH_TOL, (line, off)
    assert wait_speed <= WAIT_SPEED, (line, wait_speed)


@pytest.mark.parametrize("avoid, line", [(False, "A6/1"), (True, "W0/1")], ids=["bare-A6/1", "avoid-W0/1"])
def test_with_the_preview_both_controllers_keep_the_path(avoid, line):
    """The worst line of the bare PNS (4.1 mm without the preview) and one the guarded controller
    still leaves without it (3.3 mm: the envelope's braking, no escape row): within 1 mm with it."""
    off, wait_speed = _run(line, pnskit.PNS(ARM, avoid_singularities=avoid), PreviewOptions())
    assert off <= PATH_TOL, (line, off)
    assert wait_speed <= WAIT_SPEED, (line, wait_speed)


def test_a_soft_row_never_moves_a_command_that_relaxes_the_task():
    """On seeded random steps whose box (q̇_prev ± a·dt) may miss the task (``test_nullspace_qp``'s
    generator): wherever the task is relaxed (relaxation ≥ 2) the command, the scale and the path
    error are those of the same step with its soft rows deleted, bit for bit — the soft rows rank
    below the task and have no say once it gives; where they do not bind they change nothing."""
    from pnskit.kernel.control_step import control_step_into
    from pnskit.kernel.step_records import StepBuffers, StepProblem
    from test_nullspace_qp import CONSTS, _random_problem

    def step(p):
        m, r = p.jacobian.shape[1], len(p.row_lower)
        out = StepBuffers(np.empty(m), np.empty(r, np.int64), np.empty(m), np.empty(m))
        return control_step_into(tuple(p), tuple(CONSTS), tuple(out)), out.qdot

    rng = np.random.default_rng(22)
    compared = 0
    for _ in range(150):
        J, xdot, qdot_unc, zr, w, lo, hi, A, lo_r, hi_r, level, smax, track = _random_problem(rng, True)
        soft = level == 2
        if not soft.any():
            continue
        tw, tv, tc = (0.0, np.zeros(0), np.zeros(0)) if track is None else track
        sigma_max = float(np.linalg.svd(J, compute_uv=False)[0])
        p = StepProblem(J, xdot, qdot_unc, zr, w, sigma_max, lo, hi, A, lo_r, hi_r, level, False, float(smax),
                        float(tw), tv, tc, np.zeros((0, 0)))
        rep, qdot = step(p)
        if rep.relaxation < 2:
            continue
        keep = ~soft
        rep_hard, qdot_hard = step(p._replace(A=np.ascontiguousarray(A[keep]), row_lower=lo_r[keep],
                                              row_upper=hi_r[keep], level=level[keep]))
        assert np.array_equal(qdot, qdot_hard)
        assert (rep.relaxation, rep.task_scale, rep.path_error) == (rep_hard.relaxation, rep_hard.task_scale,
                                                                    rep_hard.path_error)
        compared += 1
    assert compared >= 20, compared  # seed 22: 43 of the 150
