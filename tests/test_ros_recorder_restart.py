"""Issue 15, item 15: a recorder SIGKILLed mid-mission does not abort ``run --ros`` (real
processes, a domain of the test's own): the runner starts a new one, the mission flies to its
end as headless, the bag parts are merged into one bag that ``rosbags`` reads, and the
summary says what was lost."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from ros_helpers import processes_mentioning
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_tools.runner.headless import run_mission, summary
from uav_coverage_tools.runner.ros_processes import pick_domain
from uav_coverage_core.scenario.loader import load_scenario

TEST_DOMAINS = range(180, 200)
SCENARIO = """\
name: recorder-restart
seed: 2
grid: {width: 40, height: 40}
threshold: 0.99
max_steps: 400
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 1, start: [39, 39]}
"""


def test_a_killed_recorder_is_restarted_and_the_bag_merged(tmp_path):
    sc = tmp_path / "s.yaml"
    sc.write_text(SCENARIO)
    out = tmp_path / "run"
    domain = pick_domain({}, ids=TEST_DOMAINS)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    # --step-period: on a quiet machine the whole mission flew in about the 2 s a new recorder
    # needs to start, so its part held only the final state (the merged bag none to read)
    proc = subprocess.Popen([sys.executable, "-m", "uav_coverage_tools.cli.main", "run", "--ros",
                             "--scenario", str(sc), "--policy", "greedy", "--out", str(out),
                             "--step-period", "0.02", "--quiet"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        killed_at = None
        end = time.monotonic() + 120
        while killed_at is None and time.monotonic() < end and proc.poll() is None:
            try:
                st = json.loads((out / "status.json").read_text())
            except (OSError, ValueError):
                st = None
            if st is not None and st["step"] >= 15:
                rec = [p for p in processes_mentioning(f"bag_path:={out / 'bag'}")
                       if "recorder_node" in p]
                assert len(rec) == 1, rec
                os.kill(int(rec[0].split(":")[0]), signal.SIGKILL)
                killed_at = st["step"]
            time.sleep(0.02)
        assert killed_at is not None, "the mission ended before the recorder could be killed"
        stdout, stderr = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
        domain.release()
    assert proc.returncode == 0, stderr
    assert "a new recorder writes bag part 1" in stderr
    s = json.loads((out / "summary.json").read_text())
    rec = s["ros"]["recorder"]
    assert len(rec["restarts"]) == 1 and rec["restarts"][0]["step"] >= 15 and rec["parts"] == 2
    assert rec["lost_steps"] == s["ros"]["state_gaps"]
    assert any("recorder was restarted" in w for w in s["warnings"])
    assert sum(s["violations"].values()) == 0 and s["ros"]["done"]
    headless = summary(run_mission(load_scenario(sc), GreedyPlanner()))
    assert s["steps"] == headless["steps"]
    assert s["coverage"] == pytest.approx(headless["coverage"], abs=1e-6)
    assert s["trajectories"] == headless["trajectories"]   # lost steps rebuilt from paths
    assert not (out / "bag.parts").exists()
    from rosbags.highlevel import AnyReader

    from uav_coverage_core.bags.typestore import mission_typestore

    with AnyReader([out / "bag"], default_typestore=mission_typestore()) as reader:
        states = [c for c in reader.connections if c.topic == "/swarm/state"]
        n = sum(1 for _ in reader.messages(connections=states))
    assert n == s["steps_run"] + 1 - len(rec["lost_steps"])
