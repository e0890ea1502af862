"""A control tick on a straight joint path in one compiled call: the reference's sample, then the step.

The Planner's tick with a :class:`~pnskit.control.reference.JointPath` reference and the distance layer
(``PNS(arm, avoid_singularities=True)``) was two compiled calls with Python between them: the path's sample
with E's kinematics at q (:func:`.joint_path.joint_path_state_sample_into`, then the orientation feedback
``K log(R_d Rᵀ)`` in Python), and the step (:func:`.avoidance_step.avoidance_step_into`).
:func:`joint_path_tick_into` makes them one: the sample (J, E's placement, ẋ_ff + K (p_d − p), p_d,
R_d Rᵀ, the joint path u̇ Δ and its feedback K (q(τ) − q)), the orientation feedback
(:func:`.rotation.log3_row_major`), and the step at that twist tracking that path — the same kernels on
the same inputs in the same order as the two calls.

Where the twist or the tracked velocity has an entry beyond the step's twist cap (the step then scales
time, ``pnskit.pns.solver``), or one that is not finite, the step is not taken (status
:data:`~.avoidance_step.STATUS_NOT_CLEAN`): the caller steps the sample it got by the composed path.
"""

from __future__ import annotations

from numba import njit

from .avoidance_step import STATUS_NOT_CLEAN, avoidance_step_into
from .joint_path import joint_path_state_sample_into
from .rotation import log3_row_major

__all__ = ["joint_path_tick_into"]


@njit(cache=True)
def _within(a, first, stop, cap):
    """``|a[i]| ≤ cap`` for i in [first, stop) (false for NaN)."""
    for i in range(first, stop):
        if not abs(a[i]) <= cap:
            return False
    return True


@njit(cache=True)
def joint_path_tick_into(path, q, J, position, rotation, sample, cap, track, chain, qdot_prev, dt, scale_max,
                         core, box, query, families, terms, constants, work):
    """One tick (module doc).

    Args:
        path: ``(s, ds, q_a, Δ, K, E's chain)``: the path parameter u(τ) and its rate [1/s], the path's
            start and step [rad], its feedback gain [1/s] and the compiled chain of E
            (:func:`.joint_path.joint_path_sample_into`).
        q: (m,) the measured configuration; ``J`` (6, m), ``position`` (3,), ``rotation`` (3, 3): E's
            kinematics at q, written; ``sample``: the path's sample (:func:`.joint_path.sample_layout`),
            written, its twist with the orientation feedback.
        cap: the step's twist cap [m/s, rad/s] (``pnskit.pns.solver.TWIST_CAP``).
        track: ``(W, √(B² + W))`` of the tracked path (:func:`.avoidance_step.avoidance_step_into`).
        chain, qdot_prev, dt, scale_max, core, box, query, families, terms, constants, work: the step's
            (:func:`.avoidance_step.avoidance_step_into`).

    Returns:
        :func:`.avoidance_step.avoidance_step_into`'s tuple; status :data:`~.avoidance_step.STATUS_NOT_CLEAN`
        with nothing stepped where the sample is outside the cap or not finite.
    """
    s, ds, q_start, delta, gain, path_chain = path
    m = q.shape[0]
    joint_path_state_sample_into(s, ds, q_start, delta, gain, path_chain, q, J, position, rotation, sample)
    if gain != 0.0:
        w0, w1, w2 = log3_row_major(sample[9:18])
        sample[3] = sample[3] + gain * w0
        sample[4] = sample[4] + gain * w1
        sample[5] = sample[5] + gain * w2
    if not (_within(sample, 0, 6, cap) and _within(sample, 18, 18 + m, cap)):
        return (0.0, True, 0.0, -1, 0, 0, 0, 0, 0, 0, STATUS_NOT_CLEAN, -1, 0, 0, 0.0, 0.0, 0.0)
    tw, track_w = track
    return avoidance_step_into(q, J, chain, sample[0:6], qdot_prev, dt, scale_max,
                               (tw, sample[18:18 + m], sample[18 + m:18 + 2 * m], track_w), core, box, query,
                               families, terms, constants, work)
