"""A real browser: headless Chromium draws the arm from the live meshcat server and from an exported file.

The check is differential: the same scene is shot with the arm shown and
hidden; the pixels must differ around the image points where the camera model
(meshcat's default perspective camera, 75° vertical field of view, placed by
:meth:`ArmViewer.set_camera`) projects the tower of the arm, and the
exported replay must move (early and late shots differ around E's path).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pnskit import load_arm
from pnskit.viewer import ArmViewer, screenshot

pytestmark = pytest.mark.browser

W, H = 800, 600


@pytest.fixture(scope="module")
def arm():
    return load_arm()


def _replay_data(arm, n=30):
    t = np.linspace(0.0, 2.0, n)
    Q = np.tile(np.array([0.0, 0.2, 0.3, 0.5, -0.8, 0.3, 0.7, 0.0]), (n, 1))
    Q[:, 3] = np.linspace(-0.4, 1.6, n)  # UA swings the forearm round
    return t, Q


CAMERA_OFFSET = np.array([1.7, -2.1, 0.9])  # world offset from the scene centre


def _project(viewer, points):
    """Pixel coordinates of world points for meshcat's default camera (fov 75°, looking at the centre)."""
    c = CAMERA_OFFSET
    f = -c / np.linalg.norm(c)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    tan = math.tan(math.radians(75.0) / 2)
    out = []
    for p in points:
        d = np.asarray(p) - viewer.centre - c
        xc, yc, zc = d @ r, d @ u, d @ f
        x_ndc, y_ndc = xc / (zc * tan * W / H), yc / (zc * tan)
        out.append(((x_ndc + 1) / 2 * W, (1 - y_ndc) / 2 * H))
    return out


def _load(png):
    from PIL import Image

    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def _diff(a, b):
    return np.abs(a - b).sum(axis=2) > 40


def _assert_drawn_at(mask, pixels, radius=14):
    for px, py in pixels:
        x0, x1 = int(px) - radius, int(px) + radius
        y0, y1 = int(py) - radius, int(py) + radius
        assert 0 <= x0 and x1 < W and 0 <= y0 and y1 < H, f"projected point {px:.0f},{py:.0f} outside the image"
        assert mask[y0:y1, x0:x1].sum() > 20, f"nothing drawn near pixel ({px:.0f}, {py:.0f})"


def _tower_points(arm):
    q = arm.neutral()
    base = arm.position(q, "O")
    return [base * np.array([1, 1, f]) for f in (0.25, 0.5, 0.75)]


def _hide_all(v):
    for name in ("arm", "marker", "ellipsoid", "path"):
        v.show(name, False)


def _show_all(v):
    for name in ("arm", "marker", "ellipsoid", "path"):
        v.show(name, True)


def test_live_server_page_draws_the_arm(chromium, arm, tmp_path):
    with ArmViewer(arm) as v:
        v.set_camera(v.centre + CAMERA_OFFSET)
        v.replay(*_replay_data(arm))
        # The scene reaches the page over the websocket in real time while Chromium's
        # budget is virtual: on a loaded machine give it a second, longer chance.
        for budget in (3000, 9000):
            _show_all(v)
            shot = _load(screenshot(v.url, tmp_path / "live.png", width=W, height=H, budget_ms=budget, chromium=chromium))
            _hide_all(v)
            empty = _load(screenshot(v.url, tmp_path / "live_empty.png", width=W, height=H, budget_ms=budget,
                                     chromium=chromium))
            if _diff(shot, empty).sum() > 1500:
                break
    mask = _diff(shot, empty)
    assert mask.sum() > 1500, f"only {mask.sum()} pixels changed"
    _assert_drawn_at(mask, _project(v, _tower_points(arm)))


def test_exported_html_draws_and_animates_the_arm(chromium, arm, tmp_path):
    v = ArmViewer(arm, serve=False)
    v.set_camera(v.centre + CAMERA_OFFSET)
    t, Q = _replay_data(arm)
    v.replay(t, Q, play=False)  # loaded, paused at the first key frame
    start_html = v.export_html(tmp_path / "replay_start.html")
    v.replay(t, Q, play=True, repetitions=1)  # plays once and holds the last frame
    full = v.export_html(tmp_path / "replay.html")
    _hide_all(v)
    empty_html = v.export_html(tmp_path / "replay_empty.html")
    late = _load(screenshot(full, tmp_path / "late.png", width=W, height=H, budget_ms=4000, chromium=chromium))
    empty = _load(screenshot(empty_html, tmp_path / "empty.png", width=W, height=H, chromium=chromium))
    mask = _diff(late, empty)
    assert mask.sum() > 1500, f"only {mask.sum()} pixels changed"
    _assert_drawn_at(mask, _project(v, _tower_points(arm)))
    # the animation plays with no server: the end pose differs from the start pose around E
    start = _load(screenshot(start_html, tmp_path / "start.png", width=W, height=H, chromium=chromium))
    moved = _diff(start, late)
    e_first, e_last = _project(v, [arm.position(Q[0]), arm.position(Q[-1])])
    _assert_drawn_at(moved, [e_first, e_last], radius=20)
