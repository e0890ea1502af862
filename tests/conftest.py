"""Fixtures shared by the test modules."""

from __future__ import annotations

import os
import tempfile

import pytest

import pnskit

# Singular maps computed during the tests go to a private cache, never the user's ~/.cache.
os.environ.setdefault("PNSKIT_MAP_CACHE", tempfile.mkdtemp(prefix="pnskit-maps-"))


@pytest.fixture(scope="session")
def chromium():
    """The Chromium executable of the browser tests (skipped where there is none)."""
    from pnskit.viewer import find_chromium

    exe = find_chromium()
    if exe is None:
        pytest.skip("Chromium is not installed (apt-get install -y chromium, or `make browser`); browser test skipped")
    return exe


@pytest.fixture(scope="session")
def arm():
    """The bundled RTR⁶ arm (built once per test session)."""
    return pnskit.load_arm()


@pytest.fixture(scope="session")
def rtr6(arm):
    """The bundled arm under the name the mapping tests use beside other robots."""
    return arm


@pytest.fixture(scope="session")
def ur5():
    """UR5 from example-robot-data."""
    return pnskit.load_robot("ur5")


@pytest.fixture(scope="session")
def panda():
    """Panda from example-robot-data, fingers locked (a serial chain)."""
    return pnskit.load_robot("panda")


#: Search size of the singular maps the map tests share (one map per robot and session).
MAP_KW = {
    "ur5": dict(starts=150, max_rounds=1),
    "ur10": dict(starts=150, max_rounds=1),
    "panda": dict(starts=300, max_rounds=1),
    "xarm7": dict(starts=300, max_rounds=1),
}


@pytest.fixture(scope="session")
def singular_map():
    """``singular_map(name) -> (arm, SingularMap)``: computed once per robot and test session."""
    from pnskit.singularity.mapper import map_arm

    cache: dict = {}

    def get(name: str):
        if name not in cache:
            arm = pnskit.load_robot(name)
            cache[name] = (arm, map_arm(arm, seed=0, progress=False, **MAP_KW[name]))
        return cache[name]

    return get


@pytest.fixture(scope="session")
def sd():
    """Distance to Table 1's manifolds (eqs. 9–10)."""
    from pnskit.avoidance import SingularityDistance
    from pnskit.singularity import PUBLISHED

    return SingularityDistance(PUBLISHED)


# Property tests: reproducible in CI (CI=true), exploratory on a developer's machine.
from hypothesis import settings as _hyp_settings  # noqa: E402

_hyp_settings.register_profile("ci", derandomize=True, print_blob=True)
if __import__("os").environ.get("CI"):
    _hyp_settings.load_profile("ci")
