"""pnskit.sim is optional: without MuJoCo it says which extra installs it; pnskit does not need it."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120)


def test_without_mujoco_the_error_names_the_extra():
    r = _python("""
        import sys
        sys.modules["mujoco"] = None  # as if not installed
        import pnskit, pnskit.control.plant  # the core and the plant protocol do not need it
        try:
            import pnskit.sim
        except ImportError as exc:
            print("ImportError:", exc)
    """)
    assert r.returncode == 0, r.stderr
    assert 'ImportError: pnskit.sim needs MuJoCo: pip install "pnskit[sim]"' in r.stdout


def test_import_pnskit_does_not_import_mujoco():
    r = _python("""
        import sys, pnskit, pnskit.control
        print("mujoco" in sys.modules)
    """)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"
