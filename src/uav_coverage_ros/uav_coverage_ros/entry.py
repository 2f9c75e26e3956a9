"""The nodes' console entry points: a Ctrl-C while a node is still starting exits 0, quietly.

``ros2 run`` and ``ros2 launch`` start a node's script, which imports the node's module
(rclpy, numpy, onnxruntime, the core: seconds on a loaded or small onboard computer) before
``main()`` and its shutdown handling exist. A SIGINT in that window (a user pressing Ctrl-C
right after ``ros2 launch``, a launch stopped while its nodes come up) used to end the import
with a ``KeyboardInterrupt`` traceback and exit -2, which launch reports as "process has
died". Each node package's ``entry`` module sends its scripts through ``run_main``, which
imports the node's module itself and turns that interrupt into a one-line exit 0: nothing was
opened yet, so there is nothing to close. This module imports nothing of ROS, so the window
it leaves is only the interpreter's own start.
"""
from __future__ import annotations

import importlib
import signal
import sys


def run_main(module: str, attr: str = "main"):
    """Import ``module`` and return ``module.attr()``; a Ctrl-C during the import exits 0."""
    try:
        main = getattr(importlib.import_module(module), attr)
    except KeyboardInterrupt:
        try:   # a second SIGINT while the interpreter exits would still end it with -2
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        except (ValueError, OSError):
            pass
        print(f"{module.rsplit('.', 1)[-1]}: interrupted while starting", file=sys.stderr)
        return 0
    return main()
