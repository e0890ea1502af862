"""Compiled per-step numerics of PNS and the batched σ_min of the mapper (numba).

The lowest layer of pnskit: it imports numpy, numba and :mod:`pnskit.errors`
only (Pinocchio is touched solely by :meth:`ChainKernel.from_model`, which reads
a model once). Every kernel is ``@njit(cache=True)``: compiled on its first
call (or by :func:`warmup`) and cached on disk next to these files, so a fresh
process loads the machine code instead of compiling it.

**Inputs are assumed validated** (finite, float64, C-contiguous, the shapes
stated). The kernels do not check for NaN/inf: a non-finite input gives
non-finite or meaningless output, never an exception — validate first
(:mod:`pnskit.validation`), as every public entry point of pnskit does.

Contents
--------
* :func:`small_svd` — full SVD of a small dense matrix (rows and columns ≤ ~12),
  ``J = U diag(s) Vᵀ``, by Householder QR with column pivoting of Jᵀ followed by
  one-sided (Hestenes) Jacobi on Rᵀ (the preconditioned Jacobi SVD of
  Drmač–Veselić). Full, orthonormal ``U`` and ``V`` also for rank-deficient J.
* :func:`pns_core` — one PNS step given J: detection and handling (eqs. 12–13),
  the particular solution, the null-space basis and the unconstrained optimum of
  criterion (6) (eq. 5 with handled σ).
* :class:`ChainKernel` — forward kinematics and the Jacobian of eq. (1) of a serial
  chain of 1-DOF joints; :func:`chain_step_into` (``ChainKernel.step_into`` /
  ``ChainKernel.step`` with a :class:`StepBuffer`) = Jacobian + frame placement +
  :func:`pns_core` in one compiled call, into one buffer — the fast path of a step (from
  Python, returning arrays costs ~0.3–0.5 µs each; ``step_core`` does it for convenience).
* :func:`min_singular_values_batch` — σ_min(J(q)) for many configurations (numba threads).

The disk cache does not follow a call into another module: a kernel is recompiled when its own
file changes, not when a kernel it calls does. An edit of one module must therefore also change
every module whose kernels call into it (:mod:`.qp` → :mod:`.step_qp` → :mod:`.control_step` and
:mod:`.nullspace_qp`, and :mod:`.step_records`, whose records are in their signatures;
:mod:`.pns_core` → :mod:`.step`, :mod:`.sphere_collision` → :mod:`.rrt_connect`), or a cached caller keeps
the old code; or clear the cache
(``*.nbi``/``*.nbc`` under ``__pycache__``).

Division and the square root meet no zero or negative argument on the control path: each
denominator is guarded where it could be zero (a documented floor, or a test that takes the
limit's branch), so no ``ZeroDivisionError`` (numba's default ``error_model="python"``, kept so an
unguarded division fails loudly instead of sending an inf or NaN on) and no inf/NaN leaves a kernel.

Threads: the batch kernels run on numba's threads when called from the main thread
(``numba.set_num_threads``); the threading layer is set to ``"forksafe"`` unless
``NUMBA_THREADING_LAYER`` is set, because GNU OpenMP aborts a process that forks after
using it (the mapper's process pools fork).

Modules (one concern each; this package re-exports their public entries)
-------------------------------------------------------------------------
* :mod:`.linalg` — the small SVD (:func:`small_svd`, :func:`svd_into`, :func:`singular_values`).
* :mod:`.pns_core` — eqs. 12–13 and the PNS core (:func:`pns_core`, :func:`pns_into`).
* :mod:`.chain` — chain kinematics (:func:`chain_jacobian`, :func:`chain_kinematics`).
* :mod:`.step` — J + PNS core into one buffer (:func:`chain_step_into`, :class:`StepBuffer`).
* :mod:`.batch` — batched Jacobians and σ (:func:`min_singular_values_batch`).
* :mod:`.chain_kernel` — :class:`ChainKernel`, a Pinocchio chain read once.
* :mod:`.qp` — a dense strictly convex QP by the dual active-set method (:func:`active_set_qp`).
* :mod:`.step_qp` — the control step's QP assembled and solved in one call (:func:`solve_step_qp`).
* :mod:`.control_step` — the whole control step from the rows to the command in one call
  (:func:`~.control_step.control_step_into`), and its stages for the library backends.
* :mod:`.step_records` — the named records the step reads and returns (:class:`~.step_records.StepProblem`,
  :class:`~.step_records.StepConstants`, :class:`~.step_records.StepReport`, …), by name in compiled code and in Python.
* :mod:`.nullspace_qp` — the step QP in null-space coordinates q̇ = s q̇_p + N t (``solve_nullspace_into``;
  ``solve_nullspace_step``, the control step's first attempt).
* :mod:`.envelope` — the envelope box (:func:`envelope_box_into`).
* :mod:`.distance` — distances to a stacked map (:func:`stacked_distances`).
* :mod:`.map_query` — the control loop's query of a whole map, stacked and wrist members (:func:`map_query_into`).
* :mod:`.relations` — distances to the RTR⁶ wrist relations W0, W90, WE0, WEπ (:func:`relation_distance_into`).
* :mod:`.rank_projection` — distances to a mapped family, σ_min(J) = 0 (:func:`rank_distance_into`; the control
  loop's, tracked over a run: :func:`tracked_distance_into`).
* :mod:`.sphere_rows` — the braking-aware safety sphere's radial rows of a step (:func:`sphere_rows_into`).
* :mod:`.jacobian_derivative` — ∂J/∂q_k of a chain from J (:func:`jacobian_derivative_into`).
* :mod:`.conditioning` — σ_min/σ_max of a chain's J and its gradient (:func:`sigma_ratio_gradient_into`).
* :mod:`.repulsion` — the repulsive force of eq. (10) from one distance query (``repulsion_into``).
* :mod:`.avoidance_step` — a control step with the singularity-distance layer in one call (envelope box,
  distance query, force, PNS core, sphere and guard rows, step QP: ``avoidance_step_into``).
* :mod:`.cartesian_preview` — the Cartesian preview's prediction of a task-space reference, a few samples a
  call, and its speed bounds (:func:`~.cartesian_preview.rollout_into`; :mod:`pnskit.control.preview`).
* :mod:`.rrt_connect` — a balanced RRT-Connect on the sphere checks of :mod:`.sphere_collision`
  (:func:`~.rrt_connect.grow`; ``plan_motion``'s search on the compiled checks).
* :mod:`.warmup` — compile or load every kernel (:func:`warmup`).
"""

from ._common import ACCURATE_BELOW, SIGMA_FLOOR
from .batch import gram_lambda_min_batch, jacobians_batch, min_singular_values_batch, singular_values_batch
from .chain import chain_jacobian, chain_kinematics
from .chain_kernel import ChainKernel
from .conditioning import sigma_ratio_gradient_into
from .distance import stacked_distances
from .envelope import envelope_box_into
from .jacobian_derivative import jacobian_derivative_into
from .linalg import singular_values, small_svd, svd_into
from .map_query import map_query_into
from .pns_core import critical_sigma, handle_singular_values, modify_singular_values, pns_core, pns_into
from .qp import active_set_qp
from .rank_projection import rank_distance_into, track_size, tracked_distance_into
from .relations import relation_distance_into
from .sphere_rows import sphere_rows_into
from .step import StepBuffer, chain_step_core, chain_step_into, pns_buffer_into, step_layout
from .step_qp import solve_step_qp
from .warmup import warmup

__all__ = [
    "SIGMA_FLOOR",
    "ACCURATE_BELOW",
    "small_svd",
    "svd_into",
    "singular_values",
    "critical_sigma",
    "modify_singular_values",
    "handle_singular_values",
    "pns_core",
    "pns_into",
    "pns_buffer_into",
    "active_set_qp",
    "solve_step_qp",
    "envelope_box_into",
    "stacked_distances",
    "relation_distance_into",
    "map_query_into",
    "rank_distance_into",
    "tracked_distance_into",
    "track_size",
    "jacobian_derivative_into",
    "sigma_ratio_gradient_into",
    "ChainKernel",
    "chain_jacobian",
    "chain_kinematics",
    "chain_step_core",
    "chain_step_into",
    "step_layout",
    "StepBuffer",
    "jacobians_batch",
    "min_singular_values_batch",
    "gram_lambda_min_batch",
    "singular_values_batch",
    "sphere_rows_into",
    "warmup",
]
