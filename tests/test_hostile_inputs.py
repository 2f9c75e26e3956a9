"""Issue 25, "Hostile inputs, second pass": what still got through, now refused before anything
starts with one line and exit 2 (or, for item 7, reported as what it is). Each test drives the
real CLI in a child process (``cli_helpers.run_cli``) unless it reads a file the project ships.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import yaml
from cli_helpers import ROOT, run_cli as cli

from uav_coverage_tools.runner.ros_guard import LOCK_NAME, OutLock

SCENARIO = {"name": "hostile", "seed": 1, "grid": {"width": 10, "height": 8}, "max_steps": 60,
            "uavs": [{"id": 0, "radius": 1, "start": [0, 0]},
                     {"id": 1, "radius": 2, "start": [9, 7]}]}


def one_line(proc, *words) -> str:
    """The single stderr line of a refused command (exit 2, no traceback)."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def write(tmp_path: Path, data=None, text: str | None = None, name="s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text if text is not None else yaml.safe_dump(data or SCENARIO))
    return path


def unwritable_folder(tmp_path: Path) -> Path:
    """An existing folder this process cannot make a file in: a read-only one, or, for root
    (whom file modes do not stop), /sys/kernel (sysfs takes no new files)."""
    if os.geteuid() == 0:
        return Path("/sys/kernel")
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    return folder


# -- item 2: the run-folder lock covers headless runs --------------------------------------
def test_a_headless_run_into_a_held_folder_is_refused(tmp_path):
    sc, out = write(tmp_path), tmp_path / "run"
    with OutLock(out):              # as a running `run` (headless or --ros) holds it
        line = one_line(cli("run", "--scenario", sc, "--policy", "greedy", "--out", out,
                            "--quiet"), "in use by another `uav-coverage run`",
                        f"pid {os.getpid()}")
        assert "another --out" in line
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]   # nothing written
    done = cli("run", "--scenario", sc, "--policy", "greedy", "--out", out, "--quiet")
    assert done.returncode == 0, done.stderr      # released: the folder is free again
    assert (out / "summary.json").is_file()


def test_two_headless_runs_into_one_folder_the_second_is_refused(tmp_path):
    """Two real runs: the first is taught by a server that answers slowly (it holds the
    folder for seconds), the second, started meanwhile, is refused and writes nothing."""
    import subprocess
    import sys
    import time

    from test_teacher_servers import FakeLLMServer, Hang

    sc, out = write(tmp_path), tmp_path / "run"
    env = dict(os.environ, OPENAI_API_KEY="k",
               PYTHONPATH=str(ROOT / "src" / "uav_coverage_core"))
    with FakeLLMServer("openai", behave=lambda _text: Hang(0.5)) as server:
        first = subprocess.Popen(
            [sys.executable, "-m", "uav_coverage_tools.cli.main", "run", "--scenario", str(sc),
             "--policy", "llm", "--llm-backend", "openai", "--llm-model", "m",
             "--llm-base-url", server.url, "--out", str(out), "--quiet"], env=env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            end = time.monotonic() + 60
            while not server.requests and time.monotonic() < end:   # it is flying
                time.sleep(0.05)
            assert server.requests, "the first run never asked its teacher"
            one_line(cli("run", "--scenario", sc, "--policy", "greedy", "--out", out,
                         "--quiet"), "in use by another `uav-coverage run`", f"pid {first.pid}")
            assert not (out / "summary.json").exists()
        finally:
            first.kill()
            first.communicate(timeout=30)


# -- items 3 and 4: scenario size and depth bounded before parsing --------------------------
def test_a_scenario_larger_than_any_grid_needs_is_refused_by_its_size(tmp_path):
    path = tmp_path / "huge.yaml"
    with open(path, "wb") as f:          # 200 MB of one comment, sparse: nothing to read
        f.write(b"#")
        f.truncate(200 * 2**20)
    one_line(cli("run", "--scenario", path, "--out", tmp_path / "o"), "200.0 MiB",
             "more than a scenario can need")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("grid_first", [True, False], ids=["grid-first", "grid-last"])
def test_more_obstacle_cells_than_the_grid_has_are_refused_by_count(tmp_path, grid_first):
    cells = ", ".join(f"[{i % 10}, {i // 10 % 8}]" for i in range(300_000))
    head = "name: many\ngrid: {width: 10, height: 8}\nuavs: [{id: 0, radius: 1}]\n"
    body = f"obstacles:\n  static: [{cells}]\n"
    path = write(tmp_path, text=head + body if grid_first else body + head)
    one_line(cli("run", "--scenario", path, "--out", tmp_path / "o"),
             "obstacles.static: more than 80 entries", "10 x 8 grid has only 80 cells")


@pytest.mark.parametrize("text", ["grid: " + "[" * 100_000 + "]" * 100_000 + "\n",
                                  "grid: " + "{a: " * 50_000 + "1" + "}" * 50_000 + "\n",
                                  "grid: " + "[" * 40 + "]" * 40 + "\n",
                                  "a:\n" + "".join(" " * i + "- \n" for i in range(2000))],
                         ids=["lists", "mappings", "40-lists", "block"])
def test_yaml_nested_100000_deep_is_one_line(tmp_path, text):
    one_line(cli("run", "--scenario", write(tmp_path, text=text), "--out", tmp_path / "o"),
             "nested more than 16 deep")


def test_the_bounds_module_knows_the_loaders_largest_grid():
    from uav_coverage_core.scenario import bounds, loader
    assert bounds.MAX_SIDE == loader.MAX_SIDE


# -- item 5: an existing --out that cannot be written ---------------------------------------
@pytest.mark.parametrize("ros", [False, True], ids=["headless", "ros"])
def test_an_out_folder_that_cannot_be_written_is_refused_before_the_mission(tmp_path, ros):
    out = unwritable_folder(tmp_path)
    before = sorted(os.listdir(out))
    one_line(cli("run", "--scenario", write(tmp_path), "--out", out, "--quiet",
                 *(["--ros"] if ros else [])), f"--out {out} cannot be written")
    assert sorted(os.listdir(out)) == before


# -- item 7: a free area that vanished is not tau ------------------------------------------
def test_a_mission_whose_free_area_vanished_has_not_reached_tau(tmp_path):
    data = dict(SCENARIO, obstacles={"dynamic": {"appear_rate": 1.0, "lifetime": 50}})
    out = tmp_path / "o"
    proc = cli("run", "--scenario", write(tmp_path, data), "--policy", "greedy", "--out", out,
               "--quiet")
    assert proc.returncode == 0, proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert not s["reached"] and s["steps"] is None and s["steps_run"] == 60
    assert s["free_area_vanished"][0] == 1 and s["coverage"][1] == 1.0
    assert any("free area vanished" in w for w in s["warnings"])
    assert "did not reach tau=0.99" in proc.stdout and "free area vanished" in proc.stdout


def test_a_few_transient_obstacles_still_reach_tau(tmp_path):
    data = dict(SCENARIO, obstacles={"dynamic": {"appear_rate": 0.002, "lifetime": 5}})
    out = tmp_path / "o"
    proc = cli("run", "--scenario", write(tmp_path, data), "--policy", "greedy", "--out", out,
               "--quiet")
    assert proc.returncode == 0, proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and "free_area_vanished" not in s


# -- item 9: the smaller points -------------------------------------------------------------
def test_export_refuses_an_unwritable_out_before_loading_anything(tmp_path):
    import torch

    ckpt = tmp_path / "run" / "checkpoints" / "best.pt"
    ckpt.parent.mkdir(parents=True)
    torch.save({"not": "a checkpoint"}, ckpt)       # loading it would fail: never reached
    one_line(cli("export", tmp_path / "run", "--out", unwritable_folder(tmp_path) / "s.onnx"),
             "cannot be written")


@pytest.mark.parametrize("jobs", ["0", "-3", "two"])
def test_collect_jobs_below_one_is_one_line_without_usage(tmp_path, jobs):
    line = one_line(cli("collect", "--teacher", "greedy", "--episodes", "1", "--jobs", jobs,
                        "--out", tmp_path / "c"), "--jobs")
    assert "usage" not in line and not (tmp_path / "c").exists()


def test_a_coverage_just_below_tau_does_not_read_as_tau():
    from uav_coverage_tools.runner.mission import below, report_line

    data = {"policy": "p", "scenario": "s", "seed": 0, "uavs": 1, "reached": False,
            "threshold": 0.99, "steps_run": 300, "final_coverage": 0.98999,
            "lower_bound": 3, "violations": {"x": 0}}
    assert "(final coverage 0.98999," in report_line(data)
    assert below(0.5, 0.99) == "0.500" and below(0.9899, 0.99) == "0.9899"
    assert float(below(0.9899999999999, 0.99)) < 0.99


def test_no_shipped_model_names_a_folder_of_the_machine_that_trained_it():
    import onnx

    for path in sorted((ROOT / "models").glob("*.onnx")):
        meta = {p.key: p.value for p in onnx.load(str(path), load_external_data=False)
                .metadata_props}
        data = json.loads(meta["training_data"])
        for key in ("data", "run"):
            if key in data:
                assert not os.path.isabs(data[key]) and "/work/" not in data[key], (path, data)


def test_export_writes_the_data_folder_by_name(tmp_path):
    from uav_coverage_tools.learning.export import portable_summary

    got = portable_summary({"data": str(tmp_path / "runs" / "expert"), "run": "runs/x",
                            "rows": 3})
    assert got == {"data": "expert", "run": "runs/x", "rows": 3}
    inside = portable_summary({"data": str(ROOT / "reports" / "paper")})
    assert inside == {"data": "reports/paper"}
