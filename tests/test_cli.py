"""The ``uav-coverage`` command line: help, a headless run, overrides and clear errors."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from uav_coverage_tools.cli.main import main

SCENARIO = """\
name: cli-test
seed: 3
grid: {width: 12, height: 10}
threshold: 0.99
max_steps: 200
obstacles:
  static: [[4, 4], [4, 5]]
  dynamic: {count: 1, move_prob: 0.3, appear_rate: 0.0, lifetime: 5}
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 2}
events:
  - {step: 4, fail: 1}
  - {step: 6, join: {id: 2, radius: 1, start: [11, 9]}}
"""


@pytest.fixture
def scenario_file(tmp_path):
    path = tmp_path / "scenario.yaml"
    path.write_text(SCENARIO)
    return path


def cli(*args, cwd=None):
    """Run the CLI as a user would: a fresh interpreter, ``-m uav_coverage_tools.cli.main``."""
    env = dict(os.environ)
    core = str(Path(__file__).resolve().parents[1] / "src" / "uav_coverage_core")
    env["PYTHONPATH"] = core + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", *map(str, args)],
                          capture_output=True, text=True, env=env, cwd=cwd, timeout=120)


def test_help_lists_commands_and_flags():
    top = cli("--help")
    assert top.returncode == 0 and "run" in top.stdout and "example" in top.stdout
    run = cli("run", "--help")
    assert run.returncode == 0
    for flag in ("--scenario", "--policy", "--out", "--seed", "--max-steps", "--ros", "--quiet",
                 "greedy", "random", "summary.json", "paths.png"):
        assert flag in run.stdout, flag


def test_run_writes_outputs(scenario_file, tmp_path):
    out = tmp_path / "run"
    proc = cli("run", "--scenario", scenario_file, "--policy", "greedy", "--out", out)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((out / "summary.json").read_text())
    assert data["scenario"] == "cli-test" and data["policy"] == "greedy" and data["seed"] == 3
    assert data["reached"] and sum(data["violations"].values()) == 0
    for png in ("coverage.png", "paths.png"):
        assert (out / png).stat().st_size > 1000
    assert f"in {data['steps']} steps (lower bound {data['lower_bound']})" in proc.stdout
    assert str(out / "summary.json") in proc.stdout
    assert "step" in proc.stderr  # the progress bar


def test_overrides_and_quiet_in_process(scenario_file, tmp_path, capsys):
    out = tmp_path / "r"
    rc = main(["run", "--scenario", str(scenario_file), "--policy", "random", "--seed", "11",
               "--max-steps", "5", "--out", str(out), "--quiet"])
    assert rc == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # --quiet: no progress bar
    assert "did not reach" in captured.out
    data = json.loads((out / "summary.json").read_text())
    assert data["seed"] == 11 and data["max_steps"] == 5 and data["steps"] is None
    assert len(data["coverage"]) == 6 and data["policy"] == "random"


def test_missing_scenario_exits_2_with_a_clear_line(tmp_path):
    proc = cli("run", "--scenario", tmp_path / "nope.yaml", "--out", tmp_path / "o")
    assert proc.returncode == 2
    assert "scenario file not found" in proc.stderr and "nope.yaml" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()


def test_bad_scenario_names_the_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(SCENARIO.replace("radius: 2", "radius: -2"))
    proc = cli("run", "--scenario", bad, "--out", tmp_path / "o")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "uavs[1].radius" in proc.stderr


def test_bad_flags_exit_2(scenario_file, tmp_path):
    for args in (["run", "--scenario", scenario_file, "--out", tmp_path, "--policy", "nope"],
                 ["run", "--scenario", scenario_file, "--out", tmp_path, "--max-steps", "0"],
                 ["run", "--scenario", scenario_file, "--out", tmp_path, "--seed", "-1"],
                 ["run", "--out", tmp_path]):
        proc = cli(*args)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, args
        assert "error" in proc.stderr
    afile = tmp_path / "file.txt"
    afile.write_text("x")
    proc = cli("run", "--scenario", scenario_file, "--out", afile)
    assert proc.returncode == 2 and "is a file" in proc.stderr


def test_ros_flag_without_runtime_is_a_clear_error(scenario_file, tmp_path, monkeypatch, capsys):
    # hide the ROS mission runner, whether or not this build has one
    monkeypatch.setitem(sys.modules, "uav_coverage_tools.runner.ros_mission", None)
    rc = main(["run", "--scenario", str(scenario_file), "--out", str(tmp_path), "--ros"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "--ros" in err and "ros_mission" in err
