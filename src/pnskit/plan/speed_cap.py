"""The avoiding controller's speed cap as a limit of a plan's timing (``speed_cap`` of the planners' options).

Near the map the default avoiding controller (``pnskit.PNS(arm, avoid_singularities=True)``) caps the speed of
the map's joints so that it can still brake before the safety sphere's floor (the sphere's invariant,
:meth:`SafetySphere.joint_speed_caps <pnskit.avoidance.SafetySphere.joint_speed_caps>`). A plan timed at the
joint limits alone runs into that cap there: the controller, already at the cap, has no acceleration left to
slow along the path, and E leaves it. Timed within the cap too (TOPP-RA's velocity bound at each grid point is
the smaller of the limit and the cap), the same controller follows it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..arm import Arm
from ..avoidance.defaults import terms
from ..avoidance.sphere import SafetySphere

__all__ = ["controller_speed_cap"]


def controller_speed_cap(arm: Arm, dt: float) -> Callable[[np.ndarray], np.ndarray] | None:
    """``Q (G, n) -> (G, n)`` speed limits [rad/s | m/s] of the default avoiding controller at period ``dt``
    [s] (``inf`` where it sets none), or ``None`` for an arm without a map (no sphere, no cap)."""
    sphere = next((c for c in terms(arm).constraints if isinstance(c, SafetySphere)), None)
    if sphere is None or not sphere.speed_cap:
        return None
    limit = arm.velocity_limit
    return lambda Q: sphere.joint_speed_caps(Q, limit, dt)
