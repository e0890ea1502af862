"""The optional MuJoCo dependency, imported on demand (no import of the sim package itself)."""

from __future__ import annotations


def require_mujoco():
    """The ``mujoco`` module, or an ImportError naming the extra that installs it."""
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "pnskit.sim needs MuJoCo: pip install \"pnskit[sim]\" (or pip install \"mujoco>=3.2\")"
        ) from exc
    return mujoco
