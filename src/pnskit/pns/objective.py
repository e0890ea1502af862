"""The objective protocol: what an objective contributes to criterion (6).

PNS minimises ``½‖B q̇ − z_r‖²`` over the affine set ``q̇ = q̇_p + N t`` (eqs. 6–7).
An :class:`Objective` contributes a joint-space *preferred velocity* ``v_j(q)``
[rad/s, m/s]; the solver sums them, ``z_r = B Σ_j v_j + z_r,explicit``, and
projects the result on the null space (``t* = Nᵀ(z_r − q̇_p)`` for B = I). The
weights B stay a property of the solver (the metric of criterion 6), not of an
objective.

Objectives of the toolkit: :class:`~pnskit.pns.ConfigurationControl` (Fig. 10,
posture control), :class:`~pnskit.avoidance.RepulsiveForce` (eq. 10) and
:class:`~pnskit.avoidance.ManipulabilityGradient`. A plain callable
``pref(q) -> (m,)`` is accepted too (wrapped by :class:`CallableObjective`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError, InputTypeError

if TYPE_CHECKING:
    from ..state import ArmState

__all__ = ["Objective", "CallableObjective", "as_objective"]


class Objective:
    """Base class of a joint-space objective (a *task* of criterion 6, in Pink's terms).

    Subclasses implement ``__call__`` — ``v_pref = f(q)`` (m,) [rad/s], the
    user-facing query — and may override :meth:`velocity`, which the solver calls
    with the step's :class:`~pnskit.state.ArmState` to share J and the distance query.
    """

    name: str = "objective"

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """Preferred joint velocity at ``q`` [rad/s, m/s], (m,)."""
        raise NotImplementedError

    def velocity(self, state: ArmState) -> np.ndarray:
        """Preferred joint velocity at the step's state (default: ``self(state.q)``)."""
        return self(state.q)


class CallableObjective(Objective):
    """A plain callable ``pref(q) -> (m,)`` as an :class:`Objective`."""

    def __init__(self, function: Callable[[np.ndarray], np.ndarray]) -> None:
        if not callable(function):
            raise InputTypeError(f"preference {function!r} is not callable (pref(q) -> (nq,) joint velocity)")
        self.function = function
        self.name = str(getattr(function, "name", getattr(function, "__name__", type(function).__name__)))

    def __call__(self, q: np.ndarray) -> np.ndarray:
        v = self.function(q)
        try:
            return np.asarray(v, dtype=float)
        except (TypeError, ValueError) as exc:  # named here: the step validates numbers, not their kind
            raise InputError(f"preference {self.name!r} returned {type(v).__name__}, not (nq,) joint velocities: "
                             f"{exc}") from None

    def __repr__(self) -> str:
        return f"CallableObjective({self.function!r})"


def as_objective(p: object) -> Objective:
    """``p`` itself if it is an :class:`Objective`, else wrapped in a :class:`CallableObjective`."""
    return p if isinstance(p, Objective) else CallableObjective(p)  # type: ignore[arg-type]
