"""The named records of one compiled control step (:mod:`.control_step`, :mod:`.step_qp`).

A control step reads one problem (:class:`StepProblem`) and one set of constants
(:class:`StepConstants`), writes its command into buffers (:class:`StepBuffers`) and returns its
report (:class:`StepReport`); on the way it prepares the rows (:class:`PreparedStep`), assembles
the QP (:class:`StepQPData`) and solves it (:class:`QPReport`). Each record is a
``typing.NamedTuple``: numba compiles it as a struct whose fields compiled code reads by name (no
cost over separate arguments) and cache to disk (``cache=True``), and Python reads the same names.
The library backends of :mod:`pnskit.pns.step_qp` read the same :class:`StepProblem` the compiled
path does.

At the one call from Python into the compiled step (:func:`~.control_step.control_step_into`) the
records travel as plain tuples (``tuple(problem)``) and the kernel names them again
(``StepProblem(*problem)``, free in compiled code): numba's dispatcher types a plain tuple of
arrays and scalars in C, but a named tuple field by field in Python — measured (thread CPU time,
a call that does nothing) ≈ 1.8 µs more per call for the problem as a record, ≈ 1.3 µs for the
constants and ≈ 1 µs for the buffers, while the three plain tuples cost ≈ 0.1 µs more than 24
separate arguments. The field order is the class's, defined here once.

Units: joint velocities [rad/s] (or [m/s] for a prismatic joint), twists [m/s, rad/s]; the
weights are those of :mod:`pnskit.pns.step_qp` (its module doc).

Changing a field changes the types of the compiled signatures: numba's disk cache is keyed by the
functions' own source files, so clear ``kernel/__pycache__/{control_step,step_qp}.*.nb[ic]`` after
an edit here.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["StepProblem", "StepConstants", "StepBuffers", "StepReport", "PreparedStep", "StepQPData", "QPReport",
           "STATUS_CLOSED_FORM", "STATUS_UNSOUND", "NO_ROW"]

#: :attr:`StepReport.status` (and :attr:`QPReport.status`) when the closed form is the command (no QP ran).
STATUS_CLOSED_FORM = -1
#: :attr:`StepReport.status` when a row is not sound (:attr:`StepReport.unsound_row` names it): no command.
STATUS_UNSOUND = -2
#: :attr:`StepReport.unsound_row` when every row is sound.
NO_ROW = -1


class StepProblem(NamedTuple):
    """One control step's problem, as every QP backend reads it (m joints, n task rows, r rows).

    Attributes:
        jacobian: (n, m) J, the true task Jacobian (n = 6).
        xdot: (n,) ẋ, the commanded twist [m/s, rad/s].
        qdot_unc: (m,) q̇_unc = q̇_p + N t*, the closed-form PNS command (eqs. 12–13 and criterion 6).
        z_r: (m,) the motion preference of criterion (6), or (0,) for none (minimum norm).
        weights: (m,) the diagonal of B (criterion 6).
        sigma_max: σ_max of J (scales the path weight; floored at 10⁻¹² where it divides).
        lower, upper: (m,) the envelope box, ``lower ≤ upper``.
        A: (r, m) the rows ``row_lower ≤ A q̇ ≤ row_upper``.
        row_lower, row_upper: (r,) their bounds (±inf for a one-sided row).
        level: (r,) int64 each row's level: 0 hard, 1 safety, 2 soft.
        exact: ``J q̇_unc = ẋ`` (eq. 13 modified no singular value): the closed form may be the command.
        scale_max: the largest task scale s the step may take (≤ 1; the path preview's).
        track_weight: W of the tracked joint path ``½W‖q̇ − s·v − c‖²`` [(rad/s)⁻²]; 0 for none.
        track_velocity, track_correction: (m,) v (at full speed) and c [rad/s] of that path, or (0,).
    """

    jacobian: np.ndarray
    xdot: np.ndarray
    qdot_unc: np.ndarray
    z_r: np.ndarray
    weights: np.ndarray
    sigma_max: float
    lower: np.ndarray
    upper: np.ndarray
    A: np.ndarray
    row_lower: np.ndarray
    row_upper: np.ndarray
    level: np.ndarray
    exact: bool
    scale_max: float
    track_weight: float
    track_velocity: np.ndarray
    track_correction: np.ndarray


class StepConstants(NamedTuple):
    """The step QP's weights and caps (:mod:`pnskit.pns.step_qp` defines their values and meaning).

    Attributes:
        w_speed: weight of the speed term ½W_s(1 − s)², × b̄²(1 + reach).
        w_path: slack weight of a relaxed task row, × b̄²(1 + reach)/σ_max², per (m/s)².
        w_soft, w_safety, w_hard: slack weights of a relaxed soft, safety, hard row, × b̄²(1 + reach),
            per (rad/s)² of a unit-norm row.
        path_over_speed: with the task relaxed, how much more a path error costs than a speed shortfall.
        speed_floor: floor of ‖ẋ‖ [m/s] in the relaxed speed weight.
        scale_atol: E slower than commanded by less than this [m/s] counts as the full task (s = 1).
        max_iter: the QP's iteration cap per solve; 0 for the default 4·(m + 1 + 2·rows).
        task_tolerance: the task rows hold ``|J q̇ − s ẋ| ≤ task_tolerance`` per row [m/s, rad/s].
    """

    w_speed: float
    w_path: float
    w_soft: float
    w_safety: float
    w_hard: float
    path_over_speed: float
    speed_floor: float
    scale_atol: float
    max_iter: int
    task_tolerance: float


class StepBuffers(NamedTuple):
    """Where a control step writes its command (m joints, r rows).

    Attributes:
        qdot: (m,) the command [rad/s], inside the tightened box exactly.
        flags: (r,) int64 per row: ``FLAG_ACTIVE`` (binds), ``FLAG_RELAXED`` (not met after a
            relaxation), ``FLAG_YIELDED`` (a single-joint row clamped by a higher level), or'ed.
        lower, upper: (m,) the envelope box tightened by the single-joint hard and safety rows.
    """

    qdot: np.ndarray
    flags: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


class StepReport(NamedTuple):
    """How a control step ended.

    Attributes:
        status: :data:`STATUS_UNSOUND` (no command), :data:`STATUS_CLOSED_FORM` (no QP), else the QP's
            status (``QP_OPTIMAL`` 0, ``QP_INFEASIBLE`` 1, ``QP_ITERATION_CAP`` 2, ``QP_NOT_CONVEX`` 3 of
            :mod:`.qp`).
        unsound_row: the index of the first row that is not sound, or :data:`NO_ROW`.
        iterations: the solver's iterations (active-set changes for the compiled method).
        relaxation: 0 every row held, 1 the soft rows relaxed, 2 the task too (E left the path),
            3 the safety rows too, 4 every row.
        slack: the largest row violation the relaxation allowed [row units].
        task_scale: s ∈ [0, 1], the share of ẋ E follows along its direction.
        path_error: ‖J q̇ − s ẋ‖ [m/s, rad/s mixed].
    """

    status: int
    unsound_row: int
    iterations: int
    relaxation: int
    slack: float
    task_scale: float
    path_error: float


class PreparedStep(NamedTuple):
    """The rows of a step sorted for the QP (stages 1–2 of :mod:`.control_step`; r rows, m joints).

    Attributes:
        closed: the closed form q̇_unc is the command (exact, full speed allowed, meets the box and the rows).
        lower, upper: (m,) the envelope box tightened by the single-joint hard, then safety rows.
        joint: (r,) int64 the one joint each row acts on, −1 for a row on several (or none).
        order: the rows that enter the QP as rows (not box tightenings): hard, safety, then soft.
        counts: (3,) int64 how many of ``order`` are hard, safety, soft.
        flags: (r,) int64 the rows' flags so far (``FLAG_YIELDED``).
    """

    closed: bool
    lower: np.ndarray
    upper: np.ndarray
    joint: np.ndarray
    order: np.ndarray
    counts: np.ndarray
    flags: np.ndarray


class StepQPData(NamedTuple):
    """The QP of :mod:`.step_qp` in ``y`` (n variables, r rows in priority order):
    ``min ½ yᵀH y + gᵀy  s.t.  lower ≤ y ≤ upper,  l ≤ A y ≤ u``.

    Attributes:
        H, g: (n, n), (n,) the objective while no row is relaxed.
        H_relaxed, g_relaxed: the objective of the stages after the first (the weights change once rows give way).
        lower, upper: (n,) the box (never relaxed; non-empty).
        A, l, u: (r, n), (r,), (r,) the rows, highest priority first.
        stages: int64 the ``relax_from`` of each stage, decreasing from r (nothing relaxed) to 0 (every row).
        w_slack: (r,) the slack weight of each row when relaxed.
    """

    H: np.ndarray
    g: np.ndarray
    H_relaxed: np.ndarray
    g_relaxed: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    A: np.ndarray
    l: np.ndarray
    u: np.ndarray
    stages: np.ndarray
    w_slack: np.ndarray


class QPReport(NamedTuple):
    """How a solve of :class:`StepQPData` ended (:func:`~.step_qp.solve_step_qp`, or a library's).

    Attributes:
        status: ``QP_OPTIMAL`` 0, ``QP_INFEASIBLE`` 1, ``QP_ITERATION_CAP`` 2, ``QP_NOT_CONVEX`` 3
            (:mod:`.qp`); :data:`STATUS_CLOSED_FORM` when no QP ran.
        iterations: the total over the stages.
        relax_from: the first relaxed row of the stage that gave the solution (r: none relaxed).
        slack: the largest slack that stage used [row units].
    """

    status: int
    iterations: int
    relax_from: int
    slack: float
