"""Input checks shared by all public entry points: shapes and finiteness.

A NaN or infinity never enters a Pinocchio call or a solver; it is stopped
here with a message naming the argument and the offending entries.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .errors import InputError

__all__ = ["as_vector", "as_configuration", "as_matrix", "as_real", "as_flag", "as_count", "check_rigid",
           "fast_norm", "is_clean_vector"]

_F64 = np.dtype(np.float64)


def _float_array(value, name: str) -> np.ndarray:
    """``value`` as a float array; a complex one is refused (numpy would drop its imaginary part with a
    warning), and so is a boolean one. Raises TypeError or ValueError for what numpy cannot convert."""
    arr = np.asarray(value)
    if arr.dtype.kind == "c":
        raise InputError(f"{name} must be real, got complex entries (dtype {arr.dtype})")
    if arr.dtype.kind == "b":  # True/False read as 1/0 [rad, m/s]: a mask passed for the values
        raise InputError(f"{name} must be numbers, got booleans (dtype {arr.dtype})")
    return np.asarray(arr, dtype=float)


def as_vector(value, size: int, name: str, labels: Sequence[str] | None = None) -> np.ndarray:
    """Return ``value`` as a float array of shape ``(size,)`` or raise
    :class:`~pnskit.errors.InputError` (a ``ValueError``)."""
    try:
        arr = _float_array(value, name)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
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
        arr = _float_array(value, name)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{name} must be a numeric array of shape (N, {ncols}): {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != ncols:
        raise InputError(f"{name} must have shape (N, {ncols}), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        rows = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        raise InputError(
            f"{name} has non-finite entries (NaN or infinite) in {rows.size} row(s), first rows: {rows[:8].tolist()}"
        )
    return arr


def as_real(value, name: str, low: float = -math.inf, high: float = math.inf, low_open: bool = False) -> float:
    """``value`` as a float: a real number (not a bool, a string or an array; numpy scalars are), finite and in
    [``low``, ``high``] (``low_open``: above ``low``), or an :class:`~pnskit.errors.InputError` naming it."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a real number, got {type(value).__name__} {value!r}")
    x = float(value)
    if not math.isfinite(x) or x < low or x > high or (low_open and x == low):
        if low_open and high == math.inf:
            want = f"a finite number > {low:g}"
        elif high == math.inf:
            want = f"a finite number ≥ {low:g}" if low > -math.inf else "finite"
        else:
            want = f"in {'(' if low_open else '['}{low:g}, {high:g}]"
        raise InputError(f"{name} must be {want}, got {value!r}")
    return x


def as_count(value, name: str, minimum: int = 0, maximum: int | None = None) -> int:
    """``value`` as an int: an integer (numpy's too; not a bool, not a float such as 10.5) in [``minimum``,
    ``maximum``], or an :class:`~pnskit.errors.InputError` naming it."""
    integer = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if not integer or value < minimum or (maximum is not None and value > maximum):
        bound = f"≥ {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise InputError(f"{name} must be an integer {bound}, got {type(value).__name__} {value!r}")
    return int(value)


def check_rigid(p: np.ndarray, R: np.ndarray, name: str) -> None:
    """A rigid placement: ``p`` a finite (3,) position and ``R`` a finite (3, 3) rotation matrix (orthonormal to
    1e-6, det +1); else an :class:`~pnskit.errors.InputError` naming it."""
    if p.shape != (3,) or R.shape != (3, 3) or not (np.isfinite(p).all() and np.isfinite(R).all()):
        raise InputError(f"{name}: position must be (3,) and rotation (3, 3), finite; got {p.tolist()}, {R.tolist()}")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise InputError(f"{name}: the rotation is not a rotation matrix (orthonormal, det +1): {R.tolist()}")


def as_flag(value, name: str) -> bool:
    """``value`` as a bool: True or False (numpy's too), or an :class:`~pnskit.errors.InputError` naming it (a
    string such as ``"yes"`` is refused, not read as true)."""
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be True or False, got {type(value).__name__} {value!r}")
    return bool(value)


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
