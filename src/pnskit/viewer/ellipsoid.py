"""Manipulability ellipsoid of the end point (Yoshikawa; paper, eq. 3).

For the translational rows ``J_v`` (3 × nq) of the Jacobian of eq. (1), the
joint-velocity unit ball ``‖q̇‖ ≤ 1`` maps onto the ellipsoid
``{v : vᵀ (J_v J_vᵀ)⁻¹ v ≤ 1}`` of end-point velocities [m/s]. With the
eigen-decomposition ``J_v J_vᵀ = U diag(λ) Uᵀ`` its semi-axes are ``√λ_i``
along the columns of ``U``; their product is the translational
manipulability ``√det(J_v J_vᵀ)``. A singular manifold of the positioning
type (L1–L4) makes one semi-axis vanish.

:func:`ellipsoid_transform` turns this into the 4 × 4 transform that maps the
unit sphere onto the ellipsoid (scaled for display), which is how the viewer
draws it (a unit sphere with that transform).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["Ellipsoid", "translational_ellipsoid", "ellipsoid_transform"]


@dataclass(frozen=True)
class Ellipsoid:
    """Velocity ellipsoid at a point.

    Attributes:
        centre: (3,) position [m].
        radii: (3,) semi-axes ``√λ_i`` [m/s per unit joint speed], descending.
        axes: (3, 3) proper rotation whose columns are the axis directions.
    """

    centre: np.ndarray
    radii: np.ndarray
    axes: np.ndarray


def translational_ellipsoid(jacobian: np.ndarray, centre: np.ndarray) -> Ellipsoid:
    """Ellipsoid of the translational part of ``J Jᵀ`` (linear rows first, eq. 1).

    Args:
        jacobian: (6, nq) or (3, nq) Jacobian; only the first three rows are used.
        centre: (3,) world position of the point [m].
    """
    J = np.asarray(jacobian, dtype=float)
    if J.ndim != 2 or J.shape[0] < 3:
        raise InputError(f"jacobian must have shape (6, nq) or (3, nq), got {J.shape}")
    if not np.isfinite(J).all():
        raise InputError("jacobian has non-finite entries (NaN or infinite)")
    Jv = J[:3]
    lam, U = np.linalg.eigh(Jv @ Jv.T)  # ascending
    lam, U = lam[::-1], U[:, ::-1]
    radii = np.sqrt(np.clip(lam, 0.0, None))
    if np.linalg.det(U) < 0:  # a rotation, not a reflection (quaternions need it)
        U = U.copy()
        U[:, 2] = -U[:, 2]
    return Ellipsoid(np.asarray(centre, dtype=float).copy(), radii, U)


def ellipsoid_transform(ellipsoid: Ellipsoid, scale: float = 1.0, floor: float = 1e-4) -> np.ndarray:
    """4 × 4 transform mapping the unit sphere onto the (scaled) ellipsoid.

    ``T = [[U diag(scale·r), c], [0, 1]]``. Semi-axes below ``floor`` [m] are
    raised to it so the matrix stays invertible (three.js decomposes it).
    """
    T = np.eye(4)
    T[:3, :3] = ellipsoid.axes @ np.diag(np.maximum(scale * ellipsoid.radii, floor))
    T[:3, 3] = ellipsoid.centre
    return T
