"""Singularity map of the RTR⁶ arm (paper, section 3 and Table 1) and its checks.

* :data:`PUBLISHED` — the ten manifolds of Table 1 (L1–L4, A1–A6) as
  executable rules (:class:`Manifold`), built from the bundled arm's lengths.
* :func:`classify` — names of the manifolds a configuration lies on.
* :func:`verify_manifold` — numerical check of a manifold against the SVD of J.
* :func:`map_arm` — the singular map of any serial arm (:class:`SingularMap`:
  families with a membership test and a distance, saved as JSON).
"""

from __future__ import annotations

import numpy as np

from ..arm import load_arm
from .manifolds import Branch, Condition, Manifold, wrap_angle
from .published import arm_lengths, published_manifolds
from .verify import ManifoldCheck, relative_sigma_min, verify_manifold
from .batch import batch_jacobians, batch_positions, batch_singular_values, min_singular_values, relative_min_singular_values
from .discover import Family, discover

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


def __getattr__(name: str):
    """Lazy exports: the complete map (COMPLETE, MISSING, RelationFamily) and the search."""
    if name in ("COMPLETE", "MISSING", "RelationFamily"):
        from . import complete as _complete

        return getattr(_complete, name)
    if name in ("run_search", "SearchResult"):
        from . import search as _search

        return getattr(_search, name)
    if name in ("map_arm", "map_for"):
        from . import mapper as _mapper

        return getattr(_mapper, name)
    if name in ("SingularMap", "MapFamily"):
        from . import singular_map as _singular_map

        return getattr(_singular_map, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

#: Table 1 of the paper for the bundled arm: L1, L2, L3, L4, A1, …, A6.
PUBLISHED: tuple[Manifold, ...] = published_manifolds(load_arm())


def classify(q, tol: float = 1e-6, complete: bool = False) -> list[str]:
    """Names of the manifolds that ``q`` lies on (angles wrapped), ``[]`` if regular.

    Args:
        q: configuration, shape ``(8,)`` in the order TR TL SH UA EL LA WT WP.
        tol: largest wrapped residual [rad] still counted as on the manifold.
        complete: also test the families that Table 1 lacks (``COMPLETE``).
    """
    from ..validation import as_configuration

    q = as_configuration(q, len(PUBLISHED[0].joint_names), PUBLISHED[0].joint_names)
    manifolds = PUBLISHED
    if complete:
        from . import complete as _complete  # added by the complete-map work

        manifolds = _complete.COMPLETE
    return [m.name for m in manifolds if m.contains(q, tol)]


def classify_many(Q, tol: float = 1e-6, complete: bool = False) -> dict[str, np.ndarray]:
    """Batched :func:`classify`: manifold name → boolean mask over the rows of ``Q`` (N, 8)."""
    from ..validation import as_matrix

    Q = as_matrix(Q, len(PUBLISHED[0].joint_names), "Q")
    manifolds = PUBLISHED
    if complete:
        from . import complete as _complete

        manifolds = _complete.COMPLETE
    return {m.name: m.residual(Q) <= tol for m in manifolds}
