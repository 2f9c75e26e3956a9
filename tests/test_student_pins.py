"""The shipped student flies as well as when it was exported: on the fixed missions of
``bench.pins`` (Table III rows and general-suite families) it must reach tau within the steps
pinned in ``models/student_pins.json``, and the pins must be those of the shipped file (a
replaced model is pinned again by ``benchmarks/pin_student.py --write``, so what it flies shows
in the diff). A few seconds of headless flight."""
from __future__ import annotations

import json

import pytest

from uav_coverage_tools.bench.common import repo_root
from uav_coverage_tools.bench.pins import PINNED, PINS_FILE, fly_steps, pinned_scenario, sha256
from uav_coverage_core.features.encoder import FEATURE_VERSION
from uav_coverage_core.planners.student import StudentPlanner

MODEL = repo_root() / "models" / "student.onnx"
PINS = json.loads((MODEL.with_name(PINS_FILE)).read_text())


def test_pins_are_for_the_shipped_model_and_cover_both_suites():
    assert PINS["sha256"] == sha256(MODEL), (
        "models/student.onnx changed since it was pinned: run "
        "`python benchmarks/pin_student.py --write` and commit the new pins")
    assert PINS["feature_version"] == FEATURE_VERSION
    got = [(m["suite"], m["which"], m["seed"]) for m in PINS["missions"]]
    assert got == [tuple(p) for p in PINNED]
    assert {m["suite"] for m in PINS["missions"]} == {"table3", "general"}
    # a pinned model is no more than 1.2x its teacher on any pinned mission (the bound
    # for a whole family; the student of 2026-12-23 equals its teacher on all nine, the one
    # before took 16 steps where the teacher takes 11 on team-4000001000: models/README.md)
    for m in PINS["missions"]:
        assert m["student_steps"] is not None
        assert m["student_steps"] <= 1.2 * m["teacher_steps"], m


@pytest.fixture(scope="module")
def student():
    return StudentPlanner(MODEL, watch=False)


@pytest.mark.parametrize("pin", PINS["missions"], ids=lambda m: m["scenario"])
def test_shipped_student_reaches_tau_within_the_pinned_steps(pin, student):
    sc = pinned_scenario(pin["suite"], pin["which"], pin["seed"])
    assert sc.name == pin["scenario"]
    steps = fly_steps(sc, student)
    assert steps is not None, f"{sc.name}: missed tau (pinned {pin['student_steps']} steps)"
    assert steps <= pin["student_steps"], (
        f"{sc.name}: {steps} steps, pinned {pin['student_steps']} (teacher "
        f"{pin['teacher_steps']})")
