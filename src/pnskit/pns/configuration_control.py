"""Configuration control with criteria (paper, section 4, Fig. 10).

An array of saturated P-controllers, one per joint, turns the component-wise
error to a preferred configuration into a preferred joint velocity,

    v_pref,i = sat_{v_max,i}( K_i (q_pref,i − q_i) ),   sat_c(y) = max(−c, min(c, y)),

which PNS turns into the motion preference of criterion (6),
``z_r = B v_pref`` with the diagonal weighting ``B = diag(w)``: the arm is
pulled towards ``q_pref`` as far as the workspace command leaves freedom
(it does not reach it if the command does not allow it). With P-controllers
this is a gradient method: inside the linear range ``v_pref = −∇Q`` of the
potential ``Q = ½ Σ K_i (q_i − q_pref,i)²`` — the same preference the gradient
projection baseline (eq. 5) uses as ``h``.

Angles are not wrapped: the joint ranges are below 2π, as the paper's
"component-wise difference" assumes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..arm import Arm
from ..errors import InputError
from ..validation import as_vector
from .objective import Objective

__all__ = ["ConfigurationControl"]


class ConfigurationControl(Objective):
    """Saturated P-controllers towards a preferred configuration (Fig. 10); a PNS *preference*.

    Args:
        arm: the arm.
        q_pref: preferred configuration (nq,) [rad / m]; default the middle of the joint ranges.
        gain: P gains ``K`` [1/s], scalar or (nq,).
        max_velocity: saturation ``v_max`` [rad/s or m/s], scalar or (nq,);
            default half the arm's velocity limits.
        joints: names of the controlled joints (others get zero preference).

    Calling ``cc(q)`` returns ``v_pref`` (nq,) [rad/s]; :meth:`potential_gradient`
    returns ``∇Q`` (unsaturated), so ``v_pref = −∇Q`` away from saturation.
    """

    name = "configuration_control"

    def __init__(
        self,
        arm: Arm,
        q_pref: Sequence[float] | None = None,
        gain: float | Sequence[float] = 1.0,
        max_velocity: float | Sequence[float] | None = None,
        joints: Sequence[str] | None = None,
    ) -> None:
        nq = arm.nq
        self.nq = nq
        self.q_pref = (
            0.5 * (arm.lower + arm.upper) if q_pref is None else as_vector(q_pref, nq, "q_pref", arm.joint_names)
        )
        self.gain = as_vector(np.broadcast_to(np.asarray(gain, dtype=float), (nq,)), nq, "gain")
        if np.any(self.gain < 0):
            raise InputError("gain must be non-negative")
        vmax = 0.5 * arm.velocity_limit if max_velocity is None else np.broadcast_to(
            np.asarray(max_velocity, dtype=float), (nq,)
        )
        self.max_velocity = as_vector(vmax, nq, "max_velocity")
        if np.any(self.max_velocity < 0):
            raise InputError("max_velocity must be non-negative")
        mask = np.ones(nq, dtype=bool)
        if joints is not None:
            mask[:] = False
            mask[[arm.joint_index(j) for j in joints]] = True
        self.mask = mask
        self._k = np.where(mask, self.gain, 0.0)
        self._neg_vmax = -self.max_velocity

    def potential_gradient(self, q: np.ndarray) -> np.ndarray:
        """``∇Q = K (q − q_pref)`` of ``Q = ½ Σ K_i (q_i − q_pref,i)²`` (controlled joints only)."""
        return self._k * (q - self.q_pref)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """Saturated P-control output ``v_pref`` [rad/s], shape (nq,)."""
        v = self._k * (self.q_pref - q)
        np.minimum(v, self.max_velocity, out=v)
        np.maximum(v, self._neg_vmax, out=v)  # (np.clip is several times slower on 8 entries)
        return v
