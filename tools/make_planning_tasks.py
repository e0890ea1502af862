"""Generate pnskit/data/walking_tasks.json: the seeded walking tasks of the bundled arm.

``pnskit.plan.tasks.walking_tasks`` (see there) on the bundled RTR⁶ arm, seed 2026, 30 tasks of
3 s. Takes several minutes; the tests and the benchmark read the stored file and re-check it.

    .venv/bin/python tools/make_planning_tasks.py [n] [seed]
"""

from __future__ import annotations

import sys
import time

from pnskit import load_arm
from pnskit.plan.tasks import WALKING_TASKS_FILE, save_walking_tasks, walking_tasks


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 30
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 2026
    started = time.perf_counter()
    tasks = walking_tasks(load_arm(), n, seed=seed, progress=True)
    note = (f"pnskit.plan.tasks.walking_tasks(load_arm(), {n}, seed={seed}): {len(tasks)} tasks in "
            f"{time.perf_counter() - started:.0f} s (tools/make_planning_tasks.py)")
    print(f"wrote {save_walking_tasks(tasks, WALKING_TASKS_FILE, note)}: {note}")


if __name__ == "__main__":
    main()
