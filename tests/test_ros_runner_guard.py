"""Issue 15, items 10 and 14, with real ``run --ros`` processes on a domain of the test's own:
two runs into one --out (the second refused at once, the first unharmed), node logs of one run
only, ``--intent-deadline`` reaching the simulator and the summary warning when rounds ran
into it."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from uav_coverage_tools.runner.ros_guard import LOCK_NAME, OutLock, OutLockBusy, deadline_warning
from uav_coverage_tools.runner.ros_processes import pick_domain

TEST_DOMAINS = range(180, 200)
SCENARIO = """\
name: guard
seed: 4
grid: {width: 14, height: 14}
threshold: 0.95
max_steps: 60
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 1, start: [13, 13]}
"""


def run_cmd(scenario, out, *extra):
    return [sys.executable, "-m", "uav_coverage_tools.cli.main", "run", "--ros", "--scenario",
            str(scenario), "--policy", "greedy", "--out", str(out), "--quiet", *map(str, extra)]


@pytest.fixture
def env():
    d = pick_domain({}, ids=TEST_DOMAINS)
    yield dict(os.environ, ROS_DOMAIN_ID=str(d.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    d.release()


def test_the_lock_refuses_a_second_holder_and_goes_with_it(tmp_path):
    out = tmp_path / "o"
    with OutLock(out):
        with pytest.raises(OutLockBusy, match=f"pid {os.getpid()}"):
            OutLock(out).acquire()
    with OutLock(out):              # released: free again
        pass


def test_two_runs_into_one_out_and_the_logs_of_one_run(tmp_path, env):
    sc = tmp_path / "s.yaml"
    sc.write_text(SCENARIO)
    out = tmp_path / "run"
    first = subprocess.Popen(run_cmd(sc, out), env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not (out / LOCK_NAME).is_file():
            time.sleep(0.05)
        second = subprocess.run(run_cmd(sc, out), env=env, capture_output=True, text=True,
                                timeout=60)
        assert second.returncode == 2, second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and "in use by another" in lines[0], second.stderr
        out1, err1 = first.communicate(timeout=180)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 0, err1
    s = json.loads((out / "summary.json").read_text())
    assert sum(s["violations"].values()) == 0 and s["ros"]["done"]
    # a second run in the same folder, after the first: its logs only
    again = subprocess.run(run_cmd(sc, out), env=env, capture_output=True, text=True,
                           timeout=180)
    assert again.returncode == 0, again.stderr
    for log in (out / "logs").glob("*.log"):
        starts = [ln for ln in log.read_text().splitlines() if ln.startswith("$ ")]
        assert len(starts) == 1, (log, starts)


def test_intent_deadline_reaches_the_simulator(tmp_path, env):
    sc = tmp_path / "s.yaml"
    sc.write_text(SCENARIO)
    out = tmp_path / "run"
    proc = subprocess.run(run_cmd(sc, out, "--intent-deadline", "0.02"), env=env,
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["ros"]["intent_deadline_s"] == 0.02
    # what the simulator node itself took: its own start line, built from the parameter it
    # read (not the runner's "$ ..." command line above it in the same log)
    lines = (out / "logs" / "sim.log").read_text().splitlines()
    started = [ln for ln in lines
               if "[INFO]" in ln and "sim_node" in ln and "scenario guard" in ln]
    assert len(started) == 1 and started[0].endswith("deadline 0.02 s"), lines[:5]
    assert bool(s["ros"]["missing"]) == any("intent deadline" in w
                                            for w in s.get("warnings", []))


def test_the_deadline_warning_counts_the_rounds_and_names_the_uavs():
    data = {"ros": {"missing": {"3": [1], "7": [0, 1]}, "round_time": {"count": 20}}}
    w = deadline_warning(data, 0.5)
    assert "2 of 20 rounds" in w and "0.5 s" in w and "[0, 1]" in w and "--intent-deadline" in w
    assert deadline_warning({"ros": {"missing": {}}}, 1.0) is None


@pytest.mark.parametrize("args,word", [(["--intent-deadline", "0"], "0.01..60"),
                                       (["--intent-deadline", "x"], "expected seconds")])
def test_bad_intent_deadline_exits_2(tmp_path, args, word):
    sc = tmp_path / "s.yaml"
    sc.write_text(SCENARIO)
    proc = subprocess.run(run_cmd(sc, tmp_path / "o", *args), capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and word in proc.stderr
    headless = subprocess.run([a for a in run_cmd(sc, tmp_path / "o", "--intent-deadline", "2")
                               if a != "--ros"], capture_output=True, text=True, timeout=60)
    assert headless.returncode == 2 and "for --ros runs" in headless.stderr
    assert not (tmp_path / "o").exists()
