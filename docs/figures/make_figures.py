"""Regenerate the README's viewer screenshot and figures: ``.venv/bin/python docs/figures/make_figures.py``.

Writes, next to this file: ``viewer_screenshot.png`` (the singular gallery in
headless Chromium, from the exported standalone HTML), ``viewer_replay.png``
(a replay with the path of E, the ellipsoid and the nearness marker),
``sigma_min_map_UA_EL.png`` (σ_min/σ_max over the UA–EL slice at SH = 0 with
L1/L2 drawn), ``sigma_min_map_UA_LA_complete.png`` (UA–LA at SH = 0,
EL = 0.5, WT = 0: the complete map's W0 curve through Table 1's A3 points) and
``fig12_scaling.png``; from planner runs (200 Hz): ``fig13_joint_limit.png``
(scenario joint_limit, PNS, joint TL) and ``singular_values_line_through_L2.png``
(pinv vs PNS + avoidance sphere). Needs Chromium for the screenshots.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from pnskit import figures, load_arm
from pnskit.viewer import ArmViewer, find_chromium, screenshot

HERE = Path(__file__).resolve().parent


def main() -> None:
    arm = load_arm()
    t0 = time.perf_counter()
    q0 = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.5, 0.6, 0.0])
    figures.sigma_min_map(arm, "UA", "EL", q0, n=161, path=HERE / "sigma_min_map_UA_EL.png")
    figures.scaling_function(zone=0.1, limit=0.0, path=HERE / "fig12_scaling.png")
    try:
        from pnskit.singularity.complete import COMPLETE

        q1 = np.array([0.0, 0.1, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0])  # SH = 0, EL = 0.5, WT = 0
        figures.sigma_min_map(arm, "UA", "LA", q1, COMPLETE, n=161, path=HERE / "sigma_min_map_UA_LA_complete.png")
    except ImportError:
        pass
    try:  # figures from real planner runs (the planner is optional for this script)
        from pnskit.control import Planner
        from pnskit.scenarios import make_scenario, make_solver

        sc = make_scenario("joint_limit", arm)
        log = Planner(arm, make_solver("pns", arm, q_pref=sc.q0), rate=200).run(sc.q0, sc.reference)
        j = arm.joint_index("TL")
        figures.joint_limit_response(log.t, log.q[:, j], log.qdot[:, j], log.qddot[:, j], zone=0.1,
                                     limit=float(arm.lower[j]), joint="TL", unit="m", path=HERE / "fig13_joint_limit.png")
        logs = {}
        for method in ("pinv", "pns+sphere"):
            sc = make_scenario("line_through_L2", arm)
            logs[method] = Planner(arm, make_solver(method, arm, q_pref=sc.q0), rate=200).run(sc.q0, sc.reference)
        figures.singular_values_along(logs, title=sc.description, path=HERE / "singular_values_line_through_L2.png")
    except ImportError as exc:
        print(f"planner figures skipped: {exc}")
    print(f"figures: {time.perf_counter() - t0:.1f} s")
    if find_chromium() is None:
        print("Chromium not found: screenshots skipped")
        return
    with tempfile.TemporaryDirectory() as tmp:
        g = ArmViewer(arm, serve=False)
        g.show_gallery()
        html = g.export_html(Path(tmp) / "gallery.html", title="pnskit — singular gallery")
        screenshot(html, HERE / "viewer_screenshot.png", width=1100, height=720)
        v = ArmViewer(arm, serve=False)
        n = 60
        t = np.linspace(0.0, 3.0, n)
        Q = np.tile(np.array([0.0, 0.2, 0.0, 0.3, -1.3, 0.3, 0.7, 0.0]), (n, 1))
        Q[:, 3] = np.linspace(0.3, 0.02, n)
        Q[:, 4] = np.linspace(-1.3, -0.02, n)  # elbow and upper arm straighten towards L2 (SH = UA = EL = 0)
        v.replay(t, Q, play=True)
        html = v.export_html(Path(tmp) / "replay.html", title="pnskit — replay")
        screenshot(html, HERE / "viewer_replay.png", width=900, height=640, budget_ms=5000)
    print(f"total: {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
