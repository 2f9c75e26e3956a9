"""``make demo``, the README's main command, run as a newcomer runs it (set-up reused, then
the shipped student over ROS 2, one policy node per UAV), into a folder of the test's own
(``DEMO_OUT``), on a ROS domain of its own with LOCALHOST discovery. Checked from what it
wrote: summary.json, the bag read back from disk, and the paths it tells the user to open."""
import json
import os
import shutil
import subprocess

import pytest

from cli_helpers import ROOT
from uav_coverage_core.bags.reader import read_mission
from uav_coverage_core.planners.student import StudentPlanner
from uav_coverage_tools.runner.headless import run_mission, summary
from uav_coverage_tools.runner.ros_mission import pick_domain
from uav_coverage_core.scenario.loader import load_scenario

TEST_DOMAINS = range(200, 215)          # lock files keep concurrent runs apart


@pytest.mark.skipif(shutil.which("make") is None, reason="no make on this machine")
def test_make_demo_flies_the_shipped_student_and_says_where_to_look(tmp_path):
    out = tmp_path / "demo"
    domain = pick_domain({}, ids=TEST_DOMAINS)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    try:
        proc = subprocess.run(["make", "--no-print-directory", "demo", f"DEMO_OUT={out}"],
                              cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    finally:
        domain.release()
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    data = json.loads((out / "summary.json").read_text())
    assert data["policy"] == "student" and data["reached"]
    assert data["model"] == str((ROOT / "models" / "student.onnx").resolve())
    assert not any(data["violations"].values()) and not data["ros"]["missing"]
    headless = summary(run_mission(load_scenario(ROOT / "scenarios" / "demo.yaml"),
                                   StudentPlanner(ROOT / "models" / "student.onnx",
                                                  watch=False)))
    assert data["steps"] == headless["steps"]                 # the same mission as headless
    record = read_mission(out / "bag")
    assert record.final_status.done and len(record.steps) >= data["steps"]
    for hint in (f"open {out}/bag/bag.mcap", f"ros2 bag play {out}/bag"):
        assert hint in proc.stdout, proc.stdout[-2000:]
    assert (out / "bag" / "bag.mcap").is_file() and (out / "paths.png").is_file()
