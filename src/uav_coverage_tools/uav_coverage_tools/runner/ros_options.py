"""What one ``uav-coverage run --ros`` asks for, typed: the runner's input.

The CLI checks its flags and builds a ``RosRunOptions`` (``cli/cmd_run.py``); the runner
(``runner.ros_run``) reads nothing else, so it can be driven from Python without argparse, and
a flag the runner does not know cannot slip through as a stray attribute.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from uav_coverage_core.scenario.model import Scenario


@dataclass(frozen=True)
class TeacherOptions:
    """``--policy llm`` over ROS: the teacher node's backend (gemini | openai), model name,
    server URL and answer cache folder (None: the backend's defaults, no cache)."""

    backend: str = "gemini"
    model: Optional[str] = None
    base_url: Optional[str] = None
    cache_dir: Optional[Path] = None


@dataclass(frozen=True)
class RosRunOptions:
    """One mission over ROS.

    scenario:          the scenario to fly, its --seed / --max-steps / --decision-order applied.
    out:               the output folder (summary.json, bag/, logs/, pictures).
    policy:            the policy nodes' backend (greedy, student, ...) or ``llm`` (the teacher).
    quiet:             no progress bar.
    intent_deadline_s: [s] the simulator's round deadline; None: the default (or the teacher's).
    step_period_s:     [s] least time between two steps; None: the simulator's default.
    chaining:          ``strict`` | ``waves``; None: the runner's choice for the policy.
    record_values:     the policy nodes publish every candidate's value (training data).
    student_model:     the .onnx file every policy node loads; None: their own choice.
    mavlink:           one MAVLink bridge per UAV on this connection (``sim``: our vehicles).
    mavlink_params:    more parameters for every bridge.
    mavlink_linger_s:  [s] bridges kept up after the mission.
    wait_for_arrival:  a round also waits for the vehicles to reach their cells.
    teacher:           set with ``policy == "llm"``.
    coordination:      ``ground`` | ``onboard`` (docs/onboard.md); None: the runner's default.
    """

    scenario: Scenario
    out: Path
    policy: str
    quiet: bool = False
    intent_deadline_s: Optional[float] = None
    step_period_s: Optional[float] = None
    chaining: Optional[str] = None
    record_values: bool = False
    student_model: Optional[str] = None
    mavlink: Optional[str] = None
    mavlink_params: dict = field(default_factory=dict)
    mavlink_linger_s: float = 0.0
    wait_for_arrival: bool = False
    teacher: Optional[TeacherOptions] = None
    coordination: Optional[str] = None
