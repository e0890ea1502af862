"""Repulsive virtual force of the singular manifolds as a PNS motion preference (section 4).

The paper: "a virtual force in the radially symmetric form f_S := f(d) d_S
which, applied through the criterion's motion preference z_r, attempts to
repel the robot from the singularity". d_S (eq. 10) points *toward* the
nearest singular point (∇_q d = −d_S), so the repelling joint-velocity
preference is

    v_pref(q) = −Σ_{M : d_M < d_safe} f(d_M) d_S,M     [rad/s],

summed over every manifold M whose zone is entered (not only the nearest:
the sum stays continuous when the nearest manifold changes), with the C¹
profile f of :func:`~.profiles.repulsion`, and its norm capped at ``gain``
(the cap is continuous too). The PNS solver uses ``z_r = B Σ v_pref``
(criterion 6), so the arm follows the projection of v_pref onto the null
space of J: the force never disturbs the task, and it acts only as far as
the redundancy allows. A first-order step along v_pref increases every d_M
that contributes alone (∂d/∂q · v_pref = f(d) ≥ 0).

Continuity: within one manifold the nearest branch is unique closer than
half the distance between its branches (≥ π/(2√2) ≈ 1.11 rad for Table 1),
so with d_safe below that, every term is smooth in q except at d = 0, where
d_S is undefined: there the term is left out (reported in
the step's diagnostics ``"singularity_force.on"``) — f is bounded, so this is a finite
gap at a single point, not a blow-up.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import InputError
from ..kernel.repulsion import repulsion_into
from ..pns.objective import Objective
from ..state import ArmState
from .distance import ON_SINGULARITY, SingularityDistance, fast_configuration
from .profiles import check_radii, repulsion

__all__ = ["RepulsiveForce"]


class RepulsiveForce(Objective):
    """Joint-velocity preference ``q ↦ −Σ f(d) d_S`` (paper, section 4; eq. 10).

    Args:
        distance: the map's :class:`~.distance.SingularityDistance` (default:
            the complete map if available, else Table 1).
        d_safe: radius of the zone where the force acts [rad].
        gain: k of f(d) = k (1 − d/d_safe)², the largest preferred speed [rad/s];
            also the cap on the norm of the summed preference.

    Calling the object returns the ``(nq,)`` preference [rad/s]. In a step, the names of the
    manifolds that contributed and of those on which q lies (d_S undefined, no term) go to the
    step's diagnostics (``"singularity_force.active"``, ``"singularity_force.on"``).
    """

    name = "singularity_force"

    def __init__(self, distance: SingularityDistance | None = None, d_safe: float = 0.3, gain: float = 0.5,
                 query_radius: Callable[[ArmState], float] | None = None) -> None:
        check_radii(d_safe)
        if not (np.isfinite(gain) and gain > 0):
            raise InputError(f"gain must be a positive finite speed [rad/s], got {gain!r}")
        self.distance = distance if distance is not None else SingularityDistance()
        self.d_safe = float(d_safe)
        self.gain = float(gain)
        #: ``state -> radius`` of the distance query (≥ d_safe): the sphere's, so that both read one
        #: evaluation per step (the force uses the families within d_safe); ``None``: d_safe.
        self.query_radius = query_radius

    def magnitude(self, d) -> np.ndarray:
        """f(d) [rad/s]."""
        return repulsion(d, self.d_safe, self.gain)

    def __call__(self, q) -> np.ndarray:
        """The force of eq. (10) at ``q`` [rad/s] (a preference of criterion 6)."""
        sd = self.distance
        return self._force(*sd.query(fast_configuration(q, sd.nq, sd.joint_names), self.d_safe))[0]

    def explain(self, q) -> tuple[np.ndarray, tuple[str, ...], tuple[str, ...]]:
        """``(force, contributing manifolds, manifolds q lies on)`` at ``q`` (what a step reports)."""
        sd = self.distance
        return self._force(*sd.query(fast_configuration(q, sd.nq, sd.joint_names), self.d_safe))

    def velocity(self, state: ArmState) -> np.ndarray:
        """The force at the step's state; its distance query is shared through ``state.memo``."""
        radius = self.d_safe if self.query_radius is None else max(self.d_safe, self.query_radius(state))
        v, active, on = self._force(*self.distance.query(state, radius))
        if active:
            state.diagnostics["singularity_force.active"] = active
        if on:
            state.diagnostics["singularity_force.on"] = on
        return v

    def _force(self, idx: np.ndarray, d: np.ndarray, off: np.ndarray
               ) -> tuple[np.ndarray, tuple[str, ...], tuple[str, ...]]:
        """−Σ f(d) d_S over the manifolds of a query within d_safe; the contributing manifolds and
        those q lies on."""
        sd = self.distance
        if not idx.size:
            return np.zeros(sd.nq), (), ()
        names = sd.names
        d_safe = self.d_safe
        # −Σ f(d) d_S = −Σ (f(d)/d) · offset, with f of :meth:`magnitude`, capped at the gain: one compiled
        # pass (the one-call control step makes the same one); the names on Python floats
        v = np.empty(sd.nq)
        if not repulsion_into(d, off, d_safe, self.gain, ON_SINGULARITY, v):
            on = tuple([names[i] for i, dk in zip(idx.tolist(), d.tolist(), strict=True) if dk <= ON_SINGULARITY])
            return v, (), on
        near: list[str] = []
        touching: list[str] = []
        for i, dk in zip(idx.tolist(), d.tolist(), strict=True):
            if dk >= d_safe:
                continue
            if dk <= ON_SINGULARITY:
                touching.append(names[i])
            else:
                near.append(names[i])
        return v, tuple(near), tuple(touching)

    def __repr__(self) -> str:
        return f"RepulsiveForce(d_safe={self.d_safe}, gain={self.gain}, manifolds={len(self.distance.names)})"
