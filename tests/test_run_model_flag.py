"""``uav-coverage run --policy student --model FILE``: the run flies that file, headless and
over ROS (every policy node loads the file the run checked), and ``summary.json`` names it.
The file here is the shipped paper-features student, which flies ``scenarios/demo.yaml`` in
other steps than the shipped student, so a run that flew the default would be seen."""
import json
import os

import pytest

from cli_helpers import ROOT, run_cli as cli
from uav_coverage_core.planners.student import StudentPlanner
from uav_coverage_tools.runner.headless import run_mission, summary
from uav_coverage_tools.runner.ros_mission import pick_domain
from uav_coverage_core.scenario.loader import load_scenario

TEST_DOMAINS = range(200, 215)          # lock files keep concurrent runs apart
DEMO = ROOT / "scenarios" / "demo.yaml"
PAPER = ROOT / "models" / "student_paper_features.onnx"
SHIPPED = ROOT / "models" / "student.onnx"


def headless_steps(model):
    return summary(run_mission(load_scenario(DEMO), StudentPlanner(model, watch=False)))["steps"]


@pytest.mark.parametrize("ros", [False, True], ids=["headless", "ros"])
def test_run_flies_the_model_it_is_given_and_names_it(tmp_path, ros):
    want = headless_steps(PAPER)
    assert want is not None and want != headless_steps(SHIPPED)
    out = tmp_path / "run"
    env = {"UAV_COVERAGE_STUDENT_MODEL": str(SHIPPED)}     # --model wins over the variable
    domain = None
    if ros:
        domain = pick_domain({}, ids=TEST_DOMAINS)
        env.update(ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    try:
        proc = cli("run", "--scenario", DEMO, "--policy", "student", "--model",
                   os.path.relpath(PAPER, ROOT), "--out", out, "--quiet",
                   *(["--ros"] if ros else []), env=env, cwd=ROOT, timeout=150)
    finally:
        if domain is not None:
            domain.release()
    assert proc.returncode == 0, proc.stdout + proc.stderr
    data = json.loads((out / "summary.json").read_text())
    assert data["model"] == str(PAPER.resolve()) and data["steps"] == want
    if ros:
        for u in range(len(data["radii"])):
            log = (out / "logs" / f"uav{u}.log").read_text()
            assert f"(model {PAPER.resolve()})" in log, log[-1500:]


def test_model_is_refused_for_other_policies_and_when_bad(tmp_path):
    proc = cli("run", "--scenario", DEMO, "--policy", "greedy", "--model", PAPER,
               "--out", tmp_path / "g", "--quiet")
    assert proc.returncode == 2 and "--model is for --policy student" in proc.stderr
    proc = cli("run", "--scenario", DEMO, "--policy", "student", "--model",
               tmp_path / "nope.onnx", "--out", tmp_path / "s", "--quiet")
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "nope.onnx not found" in lines[0]
    assert not (tmp_path / "g").exists() and not (tmp_path / "s").exists()
