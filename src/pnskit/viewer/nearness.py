"""Per-sample nearness to the singular map, and the colours the viewer shows it with.

Two measures, both "small = near a singularity":

* :func:`manifold_distance` — ``min_M d_M(q)`` over the manifolds of the map,
  with ``d_M`` the distance in the joint subspace S of eq. (9) [rad]
  (:meth:`pnskit.singularity.Manifold.distance`), and which manifold is nearest;
* :func:`sigma_ratio` — ``σ_min / σ_max`` of the Jacobian of eq. (1) (the
  inverse condition number; 0 exactly on a singularity, 1 when isotropic).

:func:`nearness_colours` maps such a scalar to red (on it) → amber → green
(at or beyond ``scale``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from ..validation import as_matrix

__all__ = ["default_manifolds", "manifold_distance", "sigma_ratio", "nearness_colours", "colour_hex"]


def manifold_distance(Q, manifolds: Sequence | None = None) -> tuple[np.ndarray, list[str]]:
    """Distance of each row of ``Q`` to the nearest manifold (eq. 9) and its name.

    A thin wrapper of :meth:`pnskit.avoidance.SingularityDistance.nearest_batch`
    (the same distances the planner logs and the avoidance layer uses).

    Args:
        Q: (N, nq) or (nq,) configurations.
        manifolds: the map; default :func:`default_manifolds` (the complete map
            when it is available, else Table 1).

    Returns:
        ``(d, names)``: d (N,) [rad] and the nearest manifold's name per row.
    """
    from ..avoidance.distance import SingularityDistance

    manifolds = default_manifolds() if manifolds is None else tuple(manifolds)
    if not manifolds:
        raise InputError("manifolds is empty")
    nq = len(manifolds[0].joint_names)
    Q = as_matrix(np.atleast_2d(np.asarray(Q, dtype=float)), nq, "Q")
    names, d, _ = SingularityDistance(manifolds).nearest_batch(Q)
    return d, [str(n) for n in names]


def default_manifolds() -> tuple:
    """The singular map used by default: ``pnskit.singularity.complete.COMPLETE``
    (Table 1 plus the wrist families it misses) when present, else ``PUBLISHED``."""
    from ..avoidance.distance import default_manifolds as _default

    return _default()


def sigma_ratio(arm, Q, frame: str | None = None) -> np.ndarray:
    """``σ_min / σ_max`` of the (6 × nq) Jacobian at each row of ``Q`` (0 = singular)."""
    Q = as_matrix(np.atleast_2d(np.asarray(Q, dtype=float)), arm.nq, "Q")
    fid = arm.frame_id(frame or arm.end_frame)
    out = np.empty(len(Q))
    for i, q in enumerate(Q):
        s = np.linalg.svd(arm.frame_jacobian(q, fid), compute_uv=False)
        out[i] = s[-1] / s[0] if s[0] > 0 else 0.0
    return out


_RED = np.array([0.85, 0.10, 0.10])
_AMBER = np.array([0.98, 0.70, 0.10])
_GREEN = np.array([0.15, 0.70, 0.25])


def nearness_colours(values, scale: float) -> np.ndarray:
    """RGB colours (N, 3) in [0, 1]: red at 0, amber at scale/2, green at ≥ scale.

    Args:
        values: (N,) non-negative nearness measure (a distance [rad] or σ ratio; +inf is far).
        scale: value at and beyond which the colour is fully green (> 0).
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 1:
        raise InputError(f"nearness values must be a 1-D array, got shape {v.shape}")
    bad = np.isnan(v) | (v == -np.inf)  # +inf is "no family anywhere": as far as can be, green
    if bad.any():
        raise InputError(f"nearness values have NaN or -inf entries at {np.flatnonzero(bad)[:8].tolist()}")
    if not (np.isfinite(scale) and scale > 0):
        raise InputError(f"scale must be a positive finite number, got {scale}")
    x = np.clip(v / scale, 0.0, 1.0)[:, None]
    low = _RED + (_AMBER - _RED) * np.clip(2 * x, 0, 1)
    high = _AMBER + (_GREEN - _AMBER) * np.clip(2 * x - 1, 0, 1)
    return np.where(x < 0.5, low, high)


def colour_hex(rgb) -> int:
    """``(r, g, b)`` in [0, 1] → ``0xRRGGBB`` (meshcat's colour format)."""
    r, g, b = (int(round(255 * float(np.clip(c, 0, 1)))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b
