"""What the planners' options classes share: the check of one numeric field, and the flat keywords of
the release before the options classes, merged into an options object with a DeprecationWarning."""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from ..errors import InputError, InputTypeError
from ..validation import as_count

__all__ = ["checked_number", "checked_integer", "check_shared_fields", "merged_options"]

T = TypeVar("T")


def checked_number(name: str, value: Any, what: str, ok: Callable[[float], bool]) -> float:
    """``value`` as a float if it is a finite real number for which ``ok`` holds; else an
    :class:`~pnskit.errors.InputError` "``name`` must be ``what``, got …"."""
    real = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    if not (real and math.isfinite(value) and ok(float(value))):
        raise InputError(f"{name} must be {what}, got {value!r}")
    return float(value)


def checked_integer(name: str, value: Any, minimum: int, maximum: int | None = None) -> int:
    """``pnskit.validation.as_count``, where a float of integral value is accepted too (options read
    from JSON or YAML)."""
    if isinstance(value, (float, np.floating)) and math.isfinite(value) and float(value).is_integer():
        value = int(value)
    return as_count(value, name, minimum, maximum)


#: The largest seed a planner takes: OMPL's RNG is seeded with ``seed + 1`` (it refuses 0) as an unsigned 64-bit
#: integer, numpy's generators take it too.
MAX_SEED = 2**64 - 2


#: The fields both planners' options have: (name, what a valid value is, the test).
SHARED_FIELDS: tuple[tuple[str, str, Callable[[float], bool]], ...] = (
    # a finer check step than 1e-4 rad is 10⁴ checks a radian per edge (1e-12 hung); beyond 1 rad it checks nothing
    ("resolution", "a step in [1e-4, 1] [rad]", lambda x: 1e-4 <= x <= 1.0),
    ("rate", "a positive number of Hz (at most 1e6)", lambda x: 0 < x <= 1e6),
    ("velocity_scale", "in (0, 1]", lambda x: 0 < x <= 1),
    ("acceleration_scale", "in (0, 1]", lambda x: 0 < x <= 1),
    # the escape's search grid spans the radius: 1e300 asked numpy for an array beyond its range
    ("escape_radius", "a distance in [0, 2π] [rad]", lambda x: 0 <= x <= 2 * math.pi),
)
#: [s] The longest time_limit a planner takes (a day): OMPL's timer overflows far below 1e300 s.
MAX_TIME_LIMIT = 86400.0


def check_shared_fields(options: Any, validity_class: type) -> None:
    """Check (and store as floats) the :data:`SHARED_FIELDS` of a frozen options dataclass, and that
    its ``validity`` is a ``validity_class``; :class:`~pnskit.errors.InputError` naming the field."""
    for name, what, ok in SHARED_FIELDS:
        object.__setattr__(options, name, checked_number(name, getattr(options, name), what, ok))
    if not isinstance(options.validity, validity_class):
        raise InputError(f"validity must be a {validity_class.__name__}, got {type(options.validity).__name__}")


def merged_options(caller: str, cls: type[T], options: T | None, keywords: dict[str, Any],
                   accepted: frozenset[str], obstacles: Any = ()) -> T:
    """``options`` (default ``cls()``) with the deprecated flat ``keywords`` of ``caller`` merged in.

    ``cls`` is a dataclass whose field ``validity`` is a :class:`~pnskit.plan.validity.ValidityOptions`;
    a keyword (one of ``accepted``, the caller's keywords of that release) names a field of ``cls`` or
    of its ``validity``. One DeprecationWarning per call names the options fields to set instead. A
    keyword that contradicts a field ``options`` sets to other than its default raises
    :class:`~pnskit.errors.InputError`; an unknown keyword raises TypeError, as Python does.
    ``obstacles``: the caller's argument before ``options``, where an options object given
    positionally lands by mistake (an InputError that says so).
    """
    if isinstance(obstacles, cls):
        raise InputError(f"{caller}(): a {cls.__name__} where the obstacles go (the 4th argument); pass it "
                         f"as options= or after the obstacles ({caller}(arm, …, (), options))")
    if options is not None and not isinstance(options, cls):
        raise InputError(f"{caller}(): options must be a {cls.__name__}, got {type(options).__name__}")
    base = cls() if options is None else options
    if not keywords:
        return base
    top = {f.name for f in dataclasses.fields(cls)} - {"validity"}  # type: ignore[arg-type]
    validity = base.validity  # type: ignore[attr-defined]
    inner = {f.name for f in dataclasses.fields(validity)}
    defaults, inner_defaults = cls(), type(validity)()
    outer: dict[str, Any] = {}
    nested: dict[str, Any] = {}
    paths = []
    for key, value in keywords.items():
        if key not in accepted:
            raise InputTypeError(f"{caller}() got an unexpected keyword argument {key!r}")
        if key in top:
            target, current, default = outer, getattr(base, key), getattr(defaults, key)
            path = f"{cls.__name__}.{key}"
        else:
            assert key in inner, key  # every accepted keyword is a field of cls or of its validity
            target, current, default = nested, getattr(validity, key), getattr(inner_defaults, key)
            path = f"{cls.__name__}.validity.{key}"
        if options is not None and current != default and current != value:
            raise InputError(f"{caller}(): {key}={value!r} given as a keyword and {path} = {current!r} in "
                             "options=; set it in the options only")
        target[key] = value
        paths.append(path)
    plural = len(paths) > 1
    warnings.warn(f"{caller}(): the keyword{'s' if plural else ''} {', '.join(f'{k}=' for k in keywords)} "
                  f"{'are' if plural else 'is'} deprecated (removed in the next release): set "
                  f"{', '.join(paths)} and pass options=", DeprecationWarning, stacklevel=3)
    if nested:
        outer["validity"] = dataclasses.replace(validity, **nested)
    return dataclasses.replace(base, **outer)  # type: ignore[type-var]
