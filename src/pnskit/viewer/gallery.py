"""One representative configuration per singular manifold (paper, Figs. 6–9).

Table 1's manifolds are sets; a picture needs a member. For L1–L4 the
members drawn in the paper's Figs. 6–9 are used (L4's elbow angle is
``−atan(d3/d4)``, derived from the model); for any other manifold a neutral
"hint" pose is projected onto its nearest branch with
:meth:`~pnskit.singularity.Manifold.distance` (``q + offset``), which is exact on the branch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["GalleryEntry", "singular_gallery", "PAPER_FIGURES", "DEFAULT_HINT"]

#: The paper's figures of L1–L4: joint → value (others at the hint pose).
PAPER_FIGURES: dict[str, tuple[str, dict[str, float]]] = {
    "L1": ("Fig. 6", {"SH": 0.0, "UA": math.pi / 2, "EL": -math.pi / 2}),
    "L2": ("Fig. 7", {"SH": 0.0, "UA": 0.0, "EL": 0.0}),
    "L3": ("Fig. 8", {"SH": math.pi / 2, "UA": 0.0, "EL": 0.0}),
    "L4": ("Fig. 9", {"SH": math.pi / 2, "UA": math.pi / 2}),  # EL from the model
}

#: Pose the other joints take in gallery pictures (TR TL SH UA EL LA WT WP).
DEFAULT_HINT = {"TR": 0.0, "TL": 0.1, "SH": 0.35, "UA": 0.4, "EL": -0.7, "LA": 0.5, "WT": 0.6, "WP": 0.0}


@dataclass(frozen=True)
class GalleryEntry:
    """A labelled singular configuration."""

    label: str
    q: np.ndarray
    manifold: str
    source: str


def _project(manifold, q: np.ndarray) -> np.ndarray:
    _, offset, _ = manifold.distance(q[None, :])
    return q + offset[0]


def singular_gallery(manifolds: Sequence | None = None, *, complete: bool = True,
                     hint: dict[str, float] | None = None) -> list[GalleryEntry]:
    """One configuration per manifold: Table 1 rows, then the families COMPLETE adds.

    Args:
        manifolds: explicit manifolds; default :data:`pnskit.singularity.PUBLISHED`
            plus, when ``complete`` and ``pnskit.singularity.complete.COMPLETE``
            exists, each manifold of it whose name is not in Table 1.
        hint: joint → value for the joints a manifold leaves free.

    Every returned ``q`` satisfies ``manifold.contains(q, 1e-9)``; a manifold
    whose projection fails that check is skipped with a warning.
    """
    import warnings

    from ..singularity import PUBLISHED

    if manifolds is None:
        manifolds = list(PUBLISHED)
        if complete:
            try:
                from ..singularity.complete import COMPLETE  # built by the complete-map work
            except ImportError:
                COMPLETE = ()
            names = {m.name for m in manifolds}
            manifolds += [m for m in COMPLETE if m.name not in names]
    hint = {**DEFAULT_HINT, **(hint or {})}
    out = []
    for m in manifolds:
        names = m.joint_names
        q = np.array([hint.get(j, 0.0) for j in names], dtype=float)
        source = m.source
        if m.name in PAPER_FIGURES and all(j in names for j in PAPER_FIGURES[m.name][1]):
            fig, values = PAPER_FIGURES[m.name]
            for j, v in values.items():
                q[names.index(j)] = v
            if m.name == "L4":  # EL = −atan(d3/d4), the branch nearest to the hint picks the sign
                q[names.index("EL")] = -0.6
            source = f"{m.source}" if fig in m.source else f"{m.source}, {fig}"
        q = _project(m, q)
        if not m.contains(q, 1e-9):
            warnings.warn(f"gallery: could not place a configuration on {m.name}; skipped", stacklevel=2)
            continue
        out.append(GalleryEntry(m.name, q, m.name, source))
    return out
