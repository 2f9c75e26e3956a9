"""The ``uav-coverage`` CLI as the tests run it: a child process of this interpreter with the
core's source on ``PYTHONPATH``, its output captured."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args, env=None, cwd=None, timeout=120) -> subprocess.CompletedProcess:
    """``uav-coverage ARGS`` with ``env`` added to this environment; never raises on exit."""
    full = dict(os.environ, **(env or {}))
    full["PYTHONPATH"] = str(ROOT / "src" / "uav_coverage_core") + os.pathsep + full.get(
        "PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", *map(str, args)],
                          capture_output=True, text=True, env=full, cwd=cwd, timeout=timeout)
