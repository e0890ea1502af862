"""A Cartesian path of the end frame: any pnskit Reference, or a list of poses.

:class:`CartesianPath` gives the pose of E at the path parameter τ ∈ [0, duration]:

* a :class:`~pnskit.control.reference.Reference` (``StraightLine``, ``Circle``,
  ``ConstantTwist``, ``JointPath``, a planned ``Trajectory``, …): its ``target(τ)``, τ its own
  time [s]; a ``PoseTarget`` (closed-loop IK toward a fixed pose has no path of its own)
  becomes the straight line — position linear, rotation geodesic — from E's start pose to
  the goal over its ``duration``;
* a list of poses (``pinocchio.SE3``, 4 × 4 homogeneous matrices, or ``(position, rotation)``
  pairs): straight segments between them, τ the cumulative length
  ``Σ (‖Δp‖ + ρ |Δθ|)`` [m] with ρ = :data:`ROTATION_LENGTH` m/rad.

Stations (:meth:`CartesianPath.stations`) are placed so that E moves at most
``step_length`` [m] and turns at most ``step_angle`` [rad] between consecutive ones.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..control.reference import ConstantTwist, PoseTarget, Reference, StraightLine
from ..errors import InputError
from ..validation import check_rigid
from .ik import rotation_log

__all__ = ["CartesianPath", "ROTATION_LENGTH"]

#: [m/rad] Length of one radian of rotation in a pose list's parameter.
ROTATION_LENGTH = 0.1


def _as_pose(item, i: int) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(item, pin.SE3):
        p, R = np.array(item.translation), np.array(item.rotation)
    else:
        try:
            if isinstance(item, tuple) and len(item) == 2:
                p, R = np.asarray(item[0], dtype=float), np.asarray(item[1], dtype=float)
            else:
                arr = np.asarray(item, dtype=float)
                if arr.shape != (4, 4):
                    raise ValueError
                p, R = arr[:3, 3].copy(), arr[:3, :3].copy()
        except (TypeError, ValueError):
            raise InputError(f"pose {i} must be a pinocchio.SE3, a 4 × 4 matrix or a (position, rotation) "
                             "pair") from None
    check_rigid(p, R, f"pose {i}")
    return p, R


def _closed_form(ref: Reference, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``target(τ)`` of a StraightLine or a ConstantTwist for many τ at once (their formulas, vectorised)."""
    N = len(tau)
    if isinstance(ref, StraightLine):
        x = np.clip(tau / ref.duration, 0.0, 1.0)
        if ref.profile != "constant":
            x = x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x)
        p0 = ref.start.translation
        return p0 + x[:, None] * (ref.end - p0), np.broadcast_to(ref.start.rotation, (N, 3, 3)).copy()
    assert isinstance(ref, ConstantTwist)
    tc = np.clip(tau, 0.0, ref.duration)
    v, w = ref.twist_value[:3], ref.twist_value[3:]
    R = np.array([pin.exp3(w * t) for t in tc]) @ ref.start.rotation
    return ref.start.translation + tc[:, None] * v, R


class CartesianPath:
    """The pose of E along a path (module doc).

    Args:
        path: a Reference or a sequence of poses.
        start: E's placement at the start (needed for a ``PoseTarget``).
    """

    def __init__(self, path, start: pin.SE3 | None = None) -> None:
        self._reference: Reference | None = None
        if isinstance(path, PoseTarget):
            if start is None:
                raise InputError("a PoseTarget needs the start configuration (q0) to define its path")
            self._set_poses([start, path.goal], duration=float(path.duration))
        elif isinstance(path, Reference):
            if not (math.isfinite(path.duration) and path.duration > 0):
                raise InputError(f"the reference's duration must be positive, got {path.duration!r}")
            self._reference = path
            self.duration = float(path.duration)
        elif isinstance(path, (Sequence, np.ndarray)) and not isinstance(path, (str, bytes)):
            if len(path) < 2:
                raise InputError(f"a pose list needs at least 2 poses, got {len(path)}")
            self._set_poses(list(path))
        else:
            raise InputError(f"path must be a pnskit Reference or a list of poses, got {type(path).__name__}")

    def _set_poses(self, poses: list, duration: float | None = None) -> None:
        pr = [_as_pose(x, i) for i, x in enumerate(poses)]
        self._P = np.array([p for p, _ in pr])
        self._R = np.array([R for _, R in pr])
        steps = [float(np.linalg.norm(self._P[i + 1] - self._P[i]))
                 + ROTATION_LENGTH * float(np.linalg.norm(pin.log3(self._R[i].T @ self._R[i + 1])))
                 for i in range(len(pr) - 1)]
        knots = np.concatenate([[0.0], np.cumsum(steps)])
        total = float(knots[-1])
        if duration is not None:  # a PoseTarget: the same straight line over its duration
            knots = knots * (duration / total) if total > 0 else np.array([0.0, duration])
            total = duration
        if total <= 0:
            raise InputError("the poses are all the same: the path has no length")
        keep = np.concatenate([[True], np.diff(knots) > 0])
        self._knots, self._P, self._R = knots[keep], self._P[keep], self._R[keep]
        self.duration = total

    def poses(self, tau) -> tuple[np.ndarray, np.ndarray]:
        """``(p (N, 3), R (N, 3, 3))`` of E at the path parameters ``tau`` (N,) (clamped to the path)."""
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, self.duration)
        N = len(tau)
        P, R = np.empty((N, 3)), np.empty((N, 3, 3))
        ref = self._reference
        if ref is not None:
            if type(ref) is StraightLine or type(ref) is ConstantTwist:
                return _closed_form(ref, tau)
            for i, t in enumerate(tau):
                p, Ri = ref.target(float(t))
                P[i], R[i] = p, Ri
            bad = ~(np.isfinite(P).all(axis=1) & np.isfinite(R).all(axis=(1, 2)))
            if bad.any():
                raise InputError(f"the path's target is not finite at τ = {tau[np.flatnonzero(bad)[0]]:.6g}")
            return P, R
        k = np.clip(np.searchsorted(self._knots, tau, side="right") - 1, 0, len(self._knots) - 2)
        x = (tau - self._knots[k]) / (self._knots[k + 1] - self._knots[k])
        P[:] = (1 - x)[:, None] * self._P[k] + x[:, None] * self._P[k + 1]
        rel = rotation_log(np.transpose(self._R[k], (0, 2, 1)) @ self._R[k + 1])
        for i in range(N):
            R[i] = self._R[k[i]] @ pin.exp3(x[i] * rel[i])
        return P, R

    def stations(self, step_length: float, step_angle: float, min_stations: int = 8,
                 resolution: int = 4000) -> np.ndarray:
        """Path parameters of the stations (module doc): from 0 to ``duration``, at least ``min_stations``."""
        tau = np.linspace(0.0, self.duration, resolution + 1)
        P, R = self.poses(tau)
        dp = np.linalg.norm(np.diff(P, axis=0), axis=1) / step_length
        dth = np.linalg.norm(rotation_log(np.transpose(R[:-1], (0, 2, 1)) @ R[1:]), axis=1) / step_angle
        ell = np.concatenate([[0.0], np.cumsum(np.maximum(dp, dth))])
        m = max(int(min_stations) - 1, int(math.ceil(ell[-1] - 1e-9)))
        if ell[-1] <= 0:
            return np.linspace(0.0, self.duration, m + 1)
        return np.interp(np.linspace(0.0, ell[-1], m + 1), ell, tau)
