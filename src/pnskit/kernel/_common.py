"""Shared constants and the threading policy of the compiled kernel (no numerics here)."""

from __future__ import annotations

import os
import threading

import numba
import numpy as np

__all__ = ["SIGMA_FLOOR", "ACCURATE_BELOW", "EPS", "threads_ok"]

#: Floor of σ_crit so that a zero Jacobian (σ_max = 0) does not divide by zero.
SIGMA_FLOOR = float(np.finfo(float).tiny)

#: Batched σ_min: rows with λ_min(J Jᵀ) < ACCURATE_BELOW · tr(J Jᵀ) are recomputed by the SVD of
#: J itself (the Gram matrix's rounding ε‖J‖² would give σ errors up to ~ε σ_max²/(2σ)).
ACCURATE_BELOW = 1e-4

#: Machine epsilon of float64.
EPS = float(np.finfo(float).eps)

# Threads of the batch kernels. GNU OpenMP, numba's usual layer on Linux without TBB, kills a
# process that forks after using it (the mapper's process pools do); "forksafe" picks TBB or
# numba's own workqueue instead. A user's NUMBA_THREADING_LAYER wins.
if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER = "forksafe"  # type: ignore[attr-defined]


def threads_ok(parallel: bool) -> bool:
    """Parallel kernels only from the main thread: the workqueue layer must not be entered
    by two threads at once (other threads run the serial kernels)."""
    return parallel and threading.current_thread() is threading.main_thread()
