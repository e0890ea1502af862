"""Normalise what a replay is given: arrays, or a log object with ``t``, ``q`` (…).

The planner's log carries ``t`` (N,), ``q`` (N, nq) and optionally
``distance`` (N,) and ``singular_values`` (N, 6); anything with those
attributes (or a mapping with those keys) is accepted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..validation import as_matrix

__all__ = ["Trajectory", "as_trajectory"]


@dataclass(frozen=True)
class Trajectory:
    """A validated joint trajectory.

    Attributes:
        t: (N,) strictly increasing times [s].
        q: (N, nq) configurations.
        distance: (N,) nearness to the singular map (small = near) or None.
        singular_values: (N, k) singular values of J or None.
    """

    t: np.ndarray
    q: np.ndarray
    distance: np.ndarray | None = None
    singular_values: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)


def _get(obj, name):
    if isinstance(obj, dict):
        return obj.get(name)
    return getattr(obj, name, None)


def as_trajectory(t, q=None, nq: int | None = None, distance=None, singular_values=None) -> Trajectory:
    """Build a :class:`Trajectory` from arrays or from a log-like ``t``.

    Args:
        t: (N,) times [s], or an object/mapping with ``t`` and ``q`` (and
            optionally ``distance``, ``singular_values``).
        q: (N, nq) configurations (when ``t`` is an array).
        nq: expected number of joints.
        distance, singular_values: override the log's values. A log's own
            ``distance`` with NaN entries (the planner's value for an arm
            without an analytic map) is dropped; an explicit one is checked.

    Raises:
        InputError: wrong shapes, NaN/inf, fewer than one sample, times not increasing.
    """
    if q is None:
        log = t
        t, q = _get(log, "t"), _get(log, "q")
        if t is None or q is None:
            raise InputError("replay needs (t, q) arrays or an object with attributes t and q")
        if distance is None:
            distance = _get(log, "distance")
            # a log of an arm without an analytic map carries NaN distances: not an error, just absent
            if distance is not None and not np.isfinite(np.asarray(distance, dtype=float)).all():
                distance = None
        singular_values = _get(log, "singular_values") if singular_values is None else singular_values
    q = np.asarray(q, dtype=float)
    if nq is None:
        nq = q.shape[-1] if q.ndim == 2 else -1
    q = as_matrix(q, nq, "q")
    t = np.asarray(t, dtype=float)
    if t.shape != (len(q),):
        raise InputError(f"t must have shape ({len(q)},) to match q, got {t.shape}")
    if not np.isfinite(t).all():
        raise InputError("t has non-finite entries (NaN or infinite)")
    if len(t) == 0:
        raise InputError("the trajectory has no samples")
    if np.any(np.diff(t) <= 0):
        raise InputError("t must be strictly increasing")
    if distance is not None:
        distance = np.asarray(distance, dtype=float)
        if distance.shape != (len(q),):
            raise InputError(f"distance must have shape ({len(q)},), got {distance.shape}")
        if not np.isfinite(distance).all():
            raise InputError("distance has non-finite entries (NaN or infinite)")
    if singular_values is not None:
        sv = np.asarray(singular_values, dtype=float)
        if sv.ndim != 2 or sv.shape[0] != len(q):
            raise InputError(f"singular_values must have shape ({len(q)}, k), got {sv.shape}")
        singular_values = as_matrix(sv, sv.shape[1], "singular_values")
    return Trajectory(t, q, distance, singular_values)
