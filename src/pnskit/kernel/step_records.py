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
separate arguments. The report comes back the same way (:func:`~.control_step.control_step_fields_into`
returns a plain tuple of :class:`StepReport`'s fields: numba boxes a named tuple through a Python
call per return, ≈ 2 µs). The field order is the class's, defined here once.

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
    """One control step's problem, as every QP backend reads it (m joints, n task rows, r rows)."""

    #: (n, m) J, the true task Jacobian (n = 6).
    jacobian: np.ndarray
    #: (n,) ẋ, the commanded twist [m/s, rad/s].
    xdot: np.ndarray
    #: (m,) q̇_unc = q̇_p + N t*, the closed-form PNS command (eqs. 12–13 and criterion 6).
    qdot_unc: np.ndarray
    #: (m,) the motion preference of criterion (6), or (0,) for none (minimum norm).
    z_r: np.ndarray
    #: (m,) the diagonal of B (criterion 6).
    weights: np.ndarray
    #: σ_max of J (scales the path weight; floored at 10⁻¹² where it divides).
    sigma_max: float
    #: (m,) the envelope box's lower bound [rad/s], ≤ ``upper``.
    lower: np.ndarray
    #: (m,) the envelope box's upper bound [rad/s].
    upper: np.ndarray
    #: (r, m) the rows ``row_lower ≤ A q̇ ≤ row_upper``.
    A: np.ndarray
    #: (r,) the rows' lower bounds (−inf for a row bounded above only).
    row_lower: np.ndarray
    #: (r,) the rows' upper bounds (+inf for a row bounded below only).
    row_upper: np.ndarray
    #: (r,) int64 each row's level: 0 hard, 1 safety, 2 soft.
    level: np.ndarray
    #: ``J q̇_unc = ẋ`` (eq. 13 modified no singular value): the closed form may be the command.
    exact: bool
    #: the largest task scale s the step may take (≤ 1; the path preview's).
    scale_max: float
    #: W of the tracked joint path ``½W‖q̇ − s·v − c‖²`` [(rad/s)⁻²]; 0 for none.
    track_weight: float
    #: (m,) v, the tracked path's joint velocity at full speed [rad/s], or (0,).
    track_velocity: np.ndarray
    #: (m,) c, the tracked path's correction [rad/s], or (0,).
    track_correction: np.ndarray
    #: (m, m) V of the PNS core's SVD ``J = U Σ Vᵀ`` (**not** Vᵀ; N = ``V[:, n:]``), for the null-space
    #: solve (:attr:`StepConstants.nullspace_first`); (0, 0) for none (the q̇ problem only).
    right_vectors: np.ndarray = np.empty((0, 0))


class StepConstants(NamedTuple):
    """The step QP's weights and caps (:mod:`pnskit.pns.step_qp` defines their values and meaning)."""

    #: weight of the speed term ½W_s(1 − s)², × b̄²(1 + reach).
    w_speed: float
    #: slack weight of a relaxed task row, × b̄²(1 + reach)/σ_max², per (m/s)².
    w_path: float
    #: slack weight of a relaxed soft row, × b̄²(1 + reach), per (rad/s)² of a unit-norm row.
    w_soft: float
    #: slack weight of a relaxed safety row, likewise.
    w_safety: float
    #: slack weight of a relaxed hard row, likewise.
    w_hard: float
    #: with the task relaxed, how much more a path error costs than a speed shortfall.
    path_over_speed: float
    #: floor of ‖ẋ‖ [m/s] in the relaxed speed weight.
    speed_floor: float
    #: E slower than commanded by less than this [m/s] counts as the full task (s = 1).
    scale_atol: float
    #: the QP's iteration cap per solve; 0 for the default 4·(m + 1 + 2·rows).
    max_iter: int
    #: the task rows hold ``|J q̇ − s ẋ| ≤ task_tolerance`` per row [m/s, rad/s].
    task_tolerance: float
    #: try the step QP in null-space coordinates first (:func:`~.nullspace_qp.solve_nullspace_step`) where it
    #: is the same problem (:mod:`.control_step`), the q̇ problem as its fallback.
    nullspace_first: bool = False


class StepBuffers(NamedTuple):
    """Where a control step writes its command (m joints, r rows)."""

    #: (m,) the command [rad/s], inside the tightened box exactly.
    qdot: np.ndarray
    #: (r,) int64 per row: ``FLAG_ACTIVE`` (binds), ``FLAG_RELAXED`` (not met after a relaxation),
    #: ``FLAG_YIELDED`` (a single-joint row clamped by a higher level), or'ed.
    flags: np.ndarray
    #: (m,) the lower bound of the envelope box tightened by the single-joint hard and safety rows.
    lower: np.ndarray
    #: (m,) its upper bound.
    upper: np.ndarray


class StepReport(NamedTuple):
    """How a control step ended."""

    #: :data:`STATUS_UNSOUND` (no command), :data:`STATUS_CLOSED_FORM` (no QP), else the QP's status
    #: (``QP_OPTIMAL`` 0, ``QP_INFEASIBLE`` 1, ``QP_ITERATION_CAP`` 2, ``QP_NOT_CONVEX`` 3 of :mod:`.qp`).
    status: int
    #: the index of the first row that is not sound, or :data:`NO_ROW`.
    unsound_row: int
    #: the solver's iterations (active-set changes for the compiled method).
    iterations: int
    #: 0 every row held, 1 the soft rows relaxed, 2 the task too (E left the path), 3 the safety rows too, 4
    #: every row.
    relaxation: int
    #: the largest row violation the relaxation allowed [row units].
    slack: float
    #: s ∈ [0, 1], the share of ẋ E follows along its direction.
    task_scale: float
    #: ‖J q̇ − s ẋ‖ [m/s, rad/s mixed].
    path_error: float


class PreparedStep(NamedTuple):
    """The rows of a step sorted for the QP (stages 1–2 of :mod:`.control_step`; r rows, m joints)."""

    #: the closed form q̇_unc is the command (exact, full speed allowed, meets the box and the rows).
    closed: bool
    #: (m,) the lower bound of the envelope box tightened by the single-joint hard, then safety rows.
    lower: np.ndarray
    #: (m,) its upper bound.
    upper: np.ndarray
    #: (r,) int64 the one joint each row acts on, −1 for a row on several (or none).
    joint: np.ndarray
    #: the rows that enter the QP as rows (not box tightenings): hard, safety, then soft.
    order: np.ndarray
    #: (3,) int64 how many of ``order`` are hard, safety, soft.
    counts: np.ndarray
    #: (r,) int64 the rows' flags so far (``FLAG_YIELDED``).
    flags: np.ndarray


class StepQPData(NamedTuple):
    """The QP of :mod:`.step_qp` in ``y`` (n variables, r rows in priority order):
    ``min ½ yᵀH y + gᵀy  s.t.  lower ≤ y ≤ upper,  l ≤ A y ≤ u``."""

    #: (n, n) positive definite, the objective's Hessian while no row is relaxed.
    H: np.ndarray
    #: (n,) its linear term.
    g: np.ndarray
    #: (n, n) the Hessian of the stages after the first (the weights change once rows give way).
    H_relaxed: np.ndarray
    #: (n,) their linear term.
    g_relaxed: np.ndarray
    #: (n,) the box's lower bound (never relaxed; ≤ ``upper``).
    lower: np.ndarray
    #: (n,) the box's upper bound.
    upper: np.ndarray
    #: (r, n) the rows, highest priority first.
    A: np.ndarray
    #: (r,) their lower bounds.
    l: np.ndarray
    #: (r,) their upper bounds.
    u: np.ndarray
    #: int64 the ``relax_from`` of each stage, decreasing from r (nothing relaxed) to 0 (every row).
    stages: np.ndarray
    #: (r,) the slack weight of each row when relaxed.
    w_slack: np.ndarray


class QPReport(NamedTuple):
    """How a solve of :class:`StepQPData` ended (:func:`~.step_qp.solve_step_qp`, or a library's)."""

    #: ``QP_OPTIMAL`` 0, ``QP_INFEASIBLE`` 1, ``QP_ITERATION_CAP`` 2, ``QP_NOT_CONVEX`` 3 (:mod:`.qp`);
    #: :data:`STATUS_CLOSED_FORM` when no QP ran.
    status: int
    #: the total over the stages.
    iterations: int
    #: the first relaxed row of the stage that gave the solution (r: none relaxed).
    relax_from: int
    #: the largest slack that stage used [row units].
    slack: float
