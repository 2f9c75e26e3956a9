"""Pins: how the shipped student flew a fixed handful of missions when it was exported.

``models/student_pins.json`` (beside the model) holds the model file's SHA-256, its feature
version and, per mission (Table III rows and general-suite families on fixed seeds), the steps
the student took to reach tau and the steps the teacher (the built-in expert) took.
``benchmarks/pin_student.py --write`` flies them and writes the file; the test
``tests/test_student_pins.py`` flies them again headless and fails when the shipped model
needs more steps than pinned, misses tau, or is not the model the pins were written for (a
replaced model must be pinned again, and the diff of the pins shows what it flies).
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Optional

from uav_coverage_core.scenario.generator import FAMILIES, family_scenario
from uav_coverage_core.scenario.model import Scenario
from uav_coverage_core.scenario.table3 import TABLE3
from .general import GENERAL_SEED

PINS_FILE = "student_pins.json"
# (suite, row or family, seed or index): small missions that fly in a few seconds each
PINNED = (("table3", 1, 0), ("table3", 4, 1), ("table3", 6, 2),
          ("general", "team", 0), ("general", "thin", 1), ("general", "failure", 2),
          ("general", "join", 0), ("general", "blocks", 1), ("general", "dynamic", 3))


def sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def pinned_scenario(suite: str, which, seed: int) -> Scenario:
    """The mission of one pin: Table III row ``which`` from start ``seed``, or the general
    suite's mission ``seed`` of family ``which`` (its fixed seed)."""
    if suite == "table3":
        return TABLE3[int(which)].scenario(int(seed))
    if suite == "general":
        fi = list(FAMILIES).index(which)
        return family_scenario(which, GENERAL_SEED + 1000 * fi + int(seed))
    raise ValueError(f"unknown pin suite {suite!r}")


def fly_steps(scenario: Scenario, planner) -> Optional[int]:
    """Steps to tau of ``planner`` on ``scenario`` headless (None: missed)."""
    from ..runner.headless import run_mission

    return run_mission(scenario, planner).world.steps_to_threshold()


def make_pins(model: str | Path, pinned=PINNED) -> dict:
    """Fly every pinned mission with the student ``model`` and the expert; the pins' data."""
    from uav_coverage_core.features.encoder import FEATURE_VERSION
    from uav_coverage_core.planners.expert import ExpertPlanner
    from uav_coverage_core.planners.student import StudentPlanner

    student = StudentPlanner(model, watch=False)
    expert = ExpertPlanner()
    missions = []
    for suite, which, seed in pinned:
        sc = pinned_scenario(suite, which, seed)
        missions.append({"suite": suite, "which": which, "seed": seed, "scenario": sc.name,
                         "student_steps": fly_steps(sc, student),
                         "teacher_steps": fly_steps(sc, expert)})
    return {"model": Path(model).name, "sha256": sha256(model),
            "feature_version": FEATURE_VERSION, "missions": missions}


def write_pins(model: str | Path, out: Optional[str | Path] = None) -> Path:
    path = Path(out) if out else Path(model).with_name(PINS_FILE)
    path.write_text(json.dumps(make_pins(model), indent=1) + "\n")
    return path
