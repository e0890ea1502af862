"""The compiled control path divides by nothing that can be zero (issue 21, defect 1).

numba (``error_model="python"``) raises ``ZeroDivisionError`` on a float ``x/0`` where numpy gives
inf or NaN; each guarded site of the step is exercised here at the input that used to meet the
zero: the step of the home-pose reproduction (stored inputs of the tick that raised), a zero
constraint row, a braking bound without deceleration, J = 0 with a zero σ floor, a zero period.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pnskit.kernel import envelope_box_into, pns_core
from pnskit.kernel.control_step import control_step_into
from pnskit.kernel.sphere_rows import braking_speed
from pnskit.kernel.step_records import StepBuffers, StepConstants, StepProblem

DATA = Path(__file__).parent / "data" / "step_degenerate_home.npz"
#: The stored inputs' names → the problem record's fields (``has_zr`` is the length of ``zr``).
FIELDS = {"J": "jacobian", "xdot": "xdot", "qdot_unc": "qdot_unc", "zr": "z_r", "w": "weights",
          "sigma_max": "sigma_max", "lo_env": "lower", "hi_env": "upper", "A": "A", "lo_r": "row_lower",
          "hi_r": "row_upper", "level": "level", "exact": "exact", "scale_max": "scale_max", "track_w": "track_weight",
          "track_v": "track_velocity", "track_c": "track_correction"}


def _step(args: dict):
    m = args["J"].shape[1]
    assert bool(args.get("has_zr", len(args["zr"]) > 0)) == (len(args["zr"]) > 0)
    vals = {f: args[k].item() if isinstance(args[k], np.ndarray) and args[k].ndim == 0 else args[k]
            for k, f in FIELDS.items()}
    problem = StepProblem(**vals)
    c = np.asarray(args["consts"], dtype=float)  # stored in the record's field order
    consts = StepConstants(*(int(v) if f == "max_iter" else float(v) for f, v in zip(StepConstants._fields, c)))
    out = StepBuffers(np.empty(m), np.empty(len(args["lo_r"]), np.int64), np.empty(m), np.empty(m))
    report = control_step_into(tuple(problem), tuple(consts), tuple(out))
    return out.qdot, report, out.lower, out.upper


def test_the_step_that_divided_by_zero_at_the_home_pose():
    """Tick 139 of issue 21's reproduction: the QP met a violated row whose normal lies, to
    rounding, in the span of the active ones (nᵀz = 0 with ‖z‖² = 1.2e-31 > ε²): a dual step now."""
    args = dict(np.load(DATA))
    qdot, report, lo, hi = _step(args)
    assert np.isfinite(qdot).all() and np.isfinite(report).all()
    assert report.status == 0  # the QP's optimum (after relaxing), not an error status
    assert np.all(qdot >= lo) and np.all(qdot <= hi)
    assert np.all(lo >= args["lo_env"] - 1e-15) and np.all(hi <= args["hi_env"] + 1e-15)
    # the rows kept hard (level 0) hold unless the report says hard rows were relaxed (4)
    A, lo_r, hi_r, level = args["A"], args["lo_r"], args["hi_r"], args["level"]
    v = A @ qdot
    hard = level == 0
    if report.relaxation < 4:
        assert np.all(v[hard] >= lo_r[hard] - 1e-9) and np.all(v[hard] <= hi_r[hard] + 1e-9)
    # the reported path error is ‖J q̇ − s ẋ‖ at the reported scale (numpy)
    assert abs(np.linalg.norm(args["J"] @ qdot - report.task_scale * args["xdot"]) - report.path_error) <= 1e-12


def test_a_zero_row_neither_divides_nor_blocks_the_step():
    """A row with A_j = 0 (e.g. a guard's vanishing gradient): met when lo ≤ 0 ≤ hi, else relaxed;
    through the closed form's check (exact) and through the QP (not exact)."""
    rng = np.random.default_rng(21)
    J = rng.normal(size=(6, 8))
    xdot = 0.05 * rng.normal(size=6)
    qdot_unc = np.linalg.pinv(J) @ xdot
    a = {"J": J, "xdot": xdot, "qdot_unc": qdot_unc, "zr": np.empty(0), "has_zr": False, "w": np.ones(8),
         "sigma_max": float(np.linalg.svd(J, compute_uv=False)[0]), "lo_env": -np.ones(8), "hi_env": np.ones(8),
         "scale_max": 1.0, "track_w": 0.0, "track_v": np.empty(0), "track_c": np.empty(0),
         "consts": dict(np.load(DATA))["consts"], "level": np.array([0, 2], np.int64)}
    a["A"] = np.vstack([np.eye(8)[:1], np.zeros((1, 8))])
    for exact in (True, False):
        for lo0, hi0 in ((-1.0, 1.0), (0.5, np.inf)):
            a["lo_r"], a["hi_r"], a["exact"] = np.array([-2.0, lo0]), np.array([2.0, hi0]), exact
            qdot, report, lo, hi = _step(a)
            assert np.isfinite(qdot).all() and np.isfinite(report).all()
            assert np.all(qdot >= lo) and np.all(qdot <= hi)
            if lo0 <= 0.0 and exact:  # met: the closed form (the other row does not bind either)
                np.testing.assert_allclose(qdot, qdot_unc, atol=1e-12)
            elif lo0 <= 0.0:  # met: the QP keeps the task (to its band of ±4e-7 per row) at full speed
                assert report.task_scale == 1.0 and np.abs(J @ qdot - xdot).max() <= 1e-6


def test_braking_without_deceleration_is_a_stop():
    assert braking_speed(0.1, 0.0, 1e-3) == 0.0
    assert braking_speed(0.1, 5e-324, 1e-3) == braking_speed(0.1, 5e-324, 1e-3)  # finite, no NaN
    assert 0.0 < braking_speed(0.1, 2.0, 1e-3) < np.sqrt(2 * 2.0 * 0.1)  # the held command's bound


def test_zero_jacobian_with_a_zero_floor_gives_a_zero_particular_solution():
    J = np.zeros((6, 8))
    out = pns_core(J, np.ones(6), 1e-3, 0.0, np.empty(0), np.ones(8), True)
    assert np.all(out[7] == 0.0)  # q̇_p: no direction of J, no component


def test_a_zero_period_gives_no_nan_in_the_box():
    n = 3
    q = np.array([0.0, 1.0, -1.0])
    lo, hi = np.empty(n), np.empty(n)
    lim = np.ones(n)
    envelope_box_into(q, np.empty(0), 0.0, lim, lim, -lim, lim, True, False, True, lo, hi)
    assert not np.isnan(lo).any() and not np.isnan(hi).any() and np.all(lo <= hi)


def test_a_zero_period_in_the_guard_bound_is_no_period():
    """guard_bound at dt = 0 (raised ZeroDivisionError in 0.5/dt): γ uncapped, as dt < 0 (no
    period), finite, and equal to the continuous bound."""
    from pnskit.kernel.conditioning import guard_bound

    ghat = np.array([0.6, 0.8, 0.0])
    inv_acc = np.array([0.1, 0.1, 0.1])
    for r in (0.02, 0.004):
        at_zero = guard_bound(r, 2.0, ghat, 5e-3, 5.0, 0.0, 0.1, 0.5, inv_acc)
        continuous = guard_bound(r, 2.0, ghat, 5e-3, 5.0, -1.0, 0.1, 0.5, inv_acc)
        assert np.isfinite(at_zero) and at_zero == continuous
