"""Singularity map of the RTR⁶ arm (paper, section 3 and Table 1) and its checks.

* :data:`PUBLISHED` — the ten manifolds of Table 1 (L1–L4, A1–A6) as
  executable rules (:class:`Manifold`), built from the bundled arm's lengths.
* :func:`classify` — names of the manifolds a configuration lies on.
* :func:`verify_manifold` — numerical check of a manifold against the SVD of J.
* :func:`map_arm` — the singular map of any serial arm (:class:`SingularMap`:
  families with a membership test and a distance, saved as JSON).

Every name is loaded on first use (PEP 562, table ``_LAZY``); ``PUBLISHED`` and
``COMPLETE`` are built then too, so importing this package parses no URDF.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from .._lazy import lazy_exports

# A function named like its module is bound eagerly: once ``pnskit.singularity.discover`` is
# imported as a submodule, the import system would otherwise make the name the module.
from .discover import discover

if TYPE_CHECKING:
    from .batch import (
        batch_jacobians,
        batch_positions,
        batch_singular_values,
        min_singular_values,
        relative_min_singular_values,
    )
    from .complete import COMPLETE, MISSING, RelationFamily
    from .discover import Family
    from .manifolds import Branch, Condition, Manifold, wrap_angle
    from .mapper import map_arm, map_for
    from .published import arm_lengths, published_manifolds
    from .search import SearchResult, run_search
    from .singular_map import MapFamily, SingularMap
    from .verify import ManifoldCheck, relative_sigma_min, verify_manifold

#: Public name → the module that defines it (relative to this package).
_LAZY = {
    "Branch": ".manifolds",
    "Condition": ".manifolds",
    "Manifold": ".manifolds",
    "wrap_angle": ".manifolds",
    "arm_lengths": ".published",
    "published_manifolds": ".published",
    "ManifoldCheck": ".verify",
    "relative_sigma_min": ".verify",
    "verify_manifold": ".verify",
    "batch_jacobians": ".batch",
    "batch_positions": ".batch",
    "batch_singular_values": ".batch",
    "min_singular_values": ".batch",
    "relative_min_singular_values": ".batch",
    "Family": ".discover",
    "COMPLETE": ".complete",
    "MISSING": ".complete",
    "RelationFamily": ".complete",
    "run_search": ".search",
    "SearchResult": ".search",
    "map_arm": ".mapper",
    "map_for": ".mapper",
    "SingularMap": ".singular_map",
    "MapFamily": ".singular_map",
}

__all__ = [
    "Branch",
    "Condition",
    "Manifold",
    "ManifoldCheck",
    "PUBLISHED",
    "arm_lengths",
    "classify",
    "classify_many",
    "published_manifolds",
    "relative_sigma_min",
    "verify_manifold",
    "wrap_angle",
    "batch_jacobians",
    "batch_positions",
    "batch_singular_values",
    "min_singular_values",
    "relative_min_singular_values",
    "Family",
    "discover",
    "COMPLETE",
    "MISSING",
    "RelationFamily",
    "run_search",
    "SearchResult",
    "map_arm",
    "map_for",
    "SingularMap",
    "MapFamily",
]

#: Table 1 of the paper for the bundled arm: L1, L2, L3, L4, A1, …, A6 (built on first access).
PUBLISHED: tuple[Manifold, ...]

_BUILD_LOCK = threading.Lock()


def _published() -> tuple[Manifold, ...]:
    table = globals().get("PUBLISHED")
    if table is None:
        with _BUILD_LOCK:
            table = globals().get("PUBLISHED")
            if table is None:
                from ..arm import load_arm
                from .published import published_manifolds

                table = globals()["PUBLISHED"] = published_manifolds(load_arm())
    return table


_lazy_getattr, __dir__ = lazy_exports(__name__, _LAZY, __all__)


def __getattr__(name: str) -> Any:
    """Lazy exports: PUBLISHED (built here on first access) and the names of ``_LAZY``."""
    if name == "PUBLISHED":
        return _published()
    return _lazy_getattr(name)


def classify(q, tol: float = 1e-6, complete: bool = False) -> list[str]:
    """Names of the manifolds that ``q`` lies on (angles wrapped), ``[]`` if regular.

    Args:
        q: configuration, shape ``(8,)`` in the order TR TL SH UA EL LA WT WP.
        tol: largest wrapped residual [rad] still counted as on the manifold.
        complete: also test the families that Table 1 lacks (``COMPLETE``).
    """
    from ..validation import as_configuration

    published = _published()
    q = as_configuration(q, len(published[0].joint_names), published[0].joint_names)
    manifolds = published
    if complete:
        from . import complete as _complete

        manifolds = _complete.COMPLETE
    return [m.name for m in manifolds if m.contains(q, tol)]


def classify_many(Q, tol: float = 1e-6, complete: bool = False) -> dict[str, np.ndarray]:
    """Batched :func:`classify`: manifold name → boolean mask over the rows of ``Q`` (N, 8)."""
    from ..validation import as_matrix

    published = _published()
    Q = as_matrix(Q, len(published[0].joint_names), "Q")
    manifolds = published
    if complete:
        from . import complete as _complete

        manifolds = _complete.COMPLETE
    return {m.name: m.residual(Q) <= tol for m in manifolds}
