"""Input checks shared by all public entry points: shapes and finiteness.

A NaN or infinity never enters a Pinocchio call or a solver; it is stopped
here with a message naming the argument and the offending entries.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .errors import InputError

__all__ = ["as_vector", "as_configuration", "as_matrix", "fast_norm", "is_clean_vector"]

_F64 = np.dtype(np.float64)


def as_vector(value, size: int, name: str, labels: Sequence[str] | None = None) -> np.ndarray:
    """Return ``value`` as a float array of shape ``(size,)`` or raise
    :class:`~pnskit.errors.InputError` (a ``ValueError``)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a numeric array of length {size}: {exc}") from None
    if arr.shape != (size,):
        raise InputError(f"{name} must have shape ({size},), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        bad = np.flatnonzero(~np.isfinite(arr))
        where = ", ".join(
            f"{labels[i] if labels else i}={arr[i]}" for i in bad[:8]
        )
        raise InputError(f"{name} has non-finite entries (NaN or infinite): {where}")
    return arr


def as_configuration(q, nq: int, joint_names: Sequence[str] | None = None, name: str = "q") -> np.ndarray:
    """Validate a joint configuration ``q`` of length ``nq`` (``name`` is how errors call it)."""
    return as_vector(q, nq, name, joint_names)


def as_matrix(value, ncols: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(N, ncols)``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a numeric array of shape (N, {ncols}): {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != ncols:
        raise InputError(f"{name} must have shape (N, {ncols}), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        rows = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        raise InputError(
            f"{name} has non-finite entries (NaN or infinite) in {rows.size} row(s), first rows: {rows[:8].tolist()}"
        )
    return arr


def fast_norm(a: np.ndarray) -> float:
    """Euclidean norm by ``math.hypot`` (C, scaled: no overflow for finite entries, no numpy
    warnings); ``inf`` if an entry is infinite or the norm exceeds the float range, ``nan`` for
    NaN. About 10× cheaper than a numpy reduction on the 6–8 entry vectors of a control step."""
    try:
        return math.hypot(*a.tolist())
    except OverflowError:
        return math.inf


def is_clean_vector(a: object, shape: tuple[int, ...], bound: float = math.inf) -> bool:
    """The hot-path check: ``a`` is a float64 ndarray of ``shape``, finite, with ‖a‖ < ``bound``.

    False means "take the careful path" (:func:`as_vector`), not necessarily "invalid"."""
    return (type(a) is np.ndarray and a.dtype is _F64 and a.shape == shape
            and fast_norm(a) < bound)
