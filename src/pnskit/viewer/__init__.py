"""See it: the arm in meshcat, replays, the singular gallery, standalone HTML.

Built on Pinocchio's ``MeshcatVisualizer`` (meshcat-python 0.3.2). Importing
this package imports meshcat and Pinocchio's visualiser; ``import pnskit``
does not.

* :class:`ArmViewer` — live (meshcat server on 127.0.0.1) or offline scene:
  ``display(q)``, ``replay(log)``, ``show_gallery()``, ``export_html(path)``.
* :func:`singular_gallery` — one configuration per manifold (Figs. 6–9 …).
* :func:`manifold_distance`, :func:`sigma_ratio` — nearness per sample.
* :func:`translational_ellipsoid` — the manipulability ellipsoid at E.
* :func:`show_plan`, :func:`draw_obstacles` — a planned trajectory with its obstacles.
"""

from .arm_viewer import ArmViewer
from .ellipsoid import Ellipsoid, ellipsoid_transform, translational_ellipsoid
from .gallery import GalleryEntry, singular_gallery
from .nearness import default_manifolds, manifold_distance, nearness_colours, sigma_ratio
from .planning import draw_obstacles, show_plan
from .playback import Trajectory, as_trajectory
from .scene import OfflineWindow, standalone_html
from .screenshot import find_chromium, screenshot

__all__ = [
    "ArmViewer",
    "Ellipsoid",
    "GalleryEntry",
    "OfflineWindow",
    "Trajectory",
    "as_trajectory",
    "default_manifolds",
    "draw_obstacles",
    "ellipsoid_transform",
    "find_chromium",
    "manifold_distance",
    "nearness_colours",
    "screenshot",
    "show_plan",
    "sigma_ratio",
    "singular_gallery",
    "standalone_html",
    "translational_ellipsoid",
]
