"""PNS with the singularity-distance layer composed on top: ``pnskit.PNS``.

The solver core (:class:`pnskit.pns.PNS`) knows nothing of singular maps; this
subclass, one layer up, adds the option users know,

    PNS(arm, avoid_singularities=True, avoidance_options={...}),

which appends the objectives and constraints of
:func:`~pnskit.avoidance.defaults.singularity_avoidance` (paper, eqs. 9–11: the
repulsive force of eq. 10 in criterion 6, the safety-sphere rows of eq. 11, and
the conditioning guard) to the ones given. Everything else is the core's.
"""

from __future__ import annotations

from typing import Any, TypeVar

from ..arm import Arm
from ..errors import InputError
from ..pns import solver as _core
from . import defaults

__all__ = ["PNS"]


_Solver = TypeVar("_Solver", bound="PNS")

class PNS(_core.PNS):
    """:class:`pnskit.pns.PNS` with the singularity-distance layer as an option.

    Args:
        arm, kwargs: as for :class:`pnskit.pns.PNS`.
        avoid_singularities: add the preferences and constraints of
            :func:`pnskit.avoidance.singularity_avoidance` (paper eqs. 9–11).
        avoidance_options: keyword arguments for ``singularity_avoidance``
            (``d_safe``, ``d_circ``, ``gain``, ``mode``, ``dt``, …).

    Raises:
        InputError: ``avoidance_options`` has a key ``singularity_avoidance`` does not
            take (the message lists the valid ones), or is given without
            ``avoid_singularities``.
    """

    def __init__(self, arm: Arm, *args: Any, avoid_singularities: bool = False,
                 avoidance_options: dict[str, Any] | None = None, **kwargs: Any) -> None:
        super().__init__(arm, *args, **kwargs)
        self.avoid_singularities = bool(avoid_singularities)
        if avoid_singularities:
            options = defaults.check_avoidance_options(avoidance_options)
            prefs, cons = defaults.singularity_avoidance(arm, **options)
            self.add(preferences=prefs, constraints=cons)
        elif avoidance_options:
            raise InputError("avoidance_options are given but avoid_singularities is False")

    @classmethod
    def paper(cls: type[_Solver], arm: Arm, **kwargs: Any) -> _Solver:
        """The paper's method as published (eqs. 6–8, 12–13, no envelope); with
        ``avoid_singularities=True`` its own avoidance layer too: the repulsive force (eq. 10) and
        the safety-sphere row of eq. (11) — not the braking rows, the speed cap or the
        conditioning guard, which are pnskit's (``avoidance_options`` may ask for them)."""
        if kwargs.get("avoid_singularities"):
            options = dict(kwargs.get("avoidance_options") or {})
            options.setdefault("braking", None)
            options.setdefault("ratio_min", None)
            kwargs["avoidance_options"] = options
        return super().paper(arm, **kwargs)
