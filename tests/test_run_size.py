"""Runs and plans too long to hold: refused with pnskit's error before anything is allocated.

Found by probing: ``pnskit run line_through_L2 --rate 1e9`` ended in numpy's MemoryError traceback
("Unable to allocate 477. GiB"): the log of 8·10⁹ samples was allocated before the first tick.
"""

from __future__ import annotations

import numpy as np
import pytest

import pnskit
from pnskit import InputError
from pnskit.control import Planner, StraightLine
from pnskit.control.planner import MAX_LOG_ROWS


def test_a_log_beyond_the_row_cap_is_refused_before_the_run():
    arm = pnskit.load_arm()
    q = np.array([0.1, 0.3, 0.3, 0.4, 0.8, 0.2, 0.6, 0.1])
    line = StraightLine(duration=2.0, start=arm.placement(q), end=arm.placement(q).translation + 0.01)
    planner = Planner(arm, pnskit.PNS(arm), rate=1e7, monitor=None)  # 2 s + 2 s of delay: 4·10⁷ samples
    with pytest.raises(InputError, match=f"more than {MAX_LOG_ROWS}.*record_every.*log_path"):
        planner.run(q, line)
