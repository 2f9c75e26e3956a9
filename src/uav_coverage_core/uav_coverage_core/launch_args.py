"""Launch arguments, read the same way by every launch file of ``uav_coverage_bringup``
(ROS-free: the launch files import it, and the tests read it without ``launch``).

A launch argument is a string; each reader here turns one into the node parameter's type or
raises ``ValueError`` naming the argument, what it got and an example, so a typo in
``ros2 launch ... seed:=x`` is one clear line, not a traceback from deep inside a node.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

SCENARIOS_DIR = "scenarios"     # under share/uav_coverage_bringup


def number(name: str, raw: str, example: str, kind=float):
    """``raw`` as ``kind`` (float or int)."""
    try:
        return kind(raw)
    except ValueError:
        what = "a whole number" if kind is int else "a number"
        raise ValueError(f"launch argument '{name}' = {raw!r} must be {what}, e.g. "
                         f"{name}:={example}") from None


def choice(name: str, raw: str, choices: tuple[str, ...]) -> str:
    if raw not in choices:
        shown = ", ".join(repr(c) for c in choices)
        raise ValueError(f"launch argument '{name}' = {raw!r} must be one of {shown}")
    return raw


def scenario_path(raw: str, share: Optional[str]) -> str:
    """The scenario file of argument ``scenario``: ``raw`` when it is a file (relative to the
    working directory), else the installed ``share/uav_coverage_bringup/scenarios/<raw>``
    (``scenario:=demo.yaml`` from any folder)."""
    if not raw:
        raise ValueError("launch argument 'scenario' is required: a scenario YAML file, e.g. "
                         "scenario:=demo.yaml (one installed with uav_coverage_bringup) or "
                         "scenario:=/path/to/mission.yaml")
    if Path(raw).is_file():
        return str(Path(raw).resolve())
    installed = Path(share, SCENARIOS_DIR, raw) if share else None
    if installed is not None and installed.is_file():
        return str(installed)
    where = f" nor in {installed.parent}" if installed is not None else ""
    raise ValueError(f"launch argument 'scenario' = {raw!r}: no such file here ({os.getcwd()})"
                     f"{where}")


def params_files(default: str, extra: str) -> list[str]:
    """The parameter files of a node: its ``params/<node>.yaml``, then argument
    ``params_file`` (when set) on top of it."""
    if extra and not Path(extra).is_file():
        raise ValueError(f"launch argument 'params_file' = {extra!r}: no such file")
    return [default] + ([str(Path(extra).resolve())] if extra else [])
