"""Training on ``uav-coverage run --out`` folders: one mission counts once.

A live-taught ROS run leaves two recordings of one mission in its folder: the recorder's
``bag/`` and the teacher node's ``teacher_bags/``. Here four missions are flown headless by the
real CLI (``run --policy llm --llm-backend expert --out runs/runN``: the recorder's ``bag/``);
each folder also gets the teacher's recording of the same mission in ``teacher_bags/``
(written by the collector's ``EpisodeRecorder``, the teacher node's bag format), and one more
folder holds only a teacher's bag. ``train --data runs`` must see five episodes, one per
folder, each in one split, read from the recorder's bag where there is one."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
import yaml

from uav_coverage_core.bags.writer import MissionBagWriter
from uav_coverage_tools.cli.main import main
from uav_coverage_tools.learning import dataset as ds
from uav_coverage_core.planners.registry import make_planner
from uav_coverage_tools.runner.collect import EpisodeRecorder, TimedPlanner
from uav_coverage_tools.runner.headless import run_mission
from uav_coverage_core.scenario.loader import load_scenario
from uav_coverage_core.scenario.model import Scenario, UavSpec

torch.set_num_threads(1)
RUNS = 4


def _teacher_bag(scenario: Scenario, folder: Path) -> None:
    timer = TimedPlanner(make_planner("expert"))
    custom = {"teacher": json.dumps({"backend": "expert"}), "uav_ids": "[]",
              "scenario": json.dumps(scenario.to_dict())}
    with MissionBagWriter(folder, custom_data=custom) as bag:
        rec = EpisodeRecorder(bag, timer)
        result = run_mission(scenario, timer, on_decide=rec.on_decide)
        rec.finish(result.world)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("runs")
    for i in range(RUNS + 1):
        sc = Scenario(f"m{i}", 10 + i, 10, 8 + i, (UavSpec(0, 1), UavSpec(1, 2)), max_steps=40)
        path = root / f"s{i}.yaml"
        path.write_text(yaml.safe_dump(sc.to_dict()))
        out = root / f"run{i}"
        if i < RUNS:
            assert main(["run", "--scenario", str(path), "--policy", "llm", "--llm-backend",
                         "expert", "--out", str(out)]) == 0
            assert (out / "bag" / "metadata.yaml").is_file()
        _teacher_bag(load_scenario(path), out / "teacher_bags" / "teacher_node")
    return root


def test_a_run_folder_is_one_episode_read_from_the_recorders_bag(runs):
    eps = ds.find_episodes(runs)
    assert [p.name for p in eps] == [f"run{i}" for i in range(RUNS + 1)]
    assert [ds.mission_source(p).relative_to(runs).as_posix() for p in eps] == \
        [f"run{i}/bag" for i in range(RUNS)] + [f"run{RUNS}/teacher_bags"]
    loaded = ds.load_episodes(runs)
    assert [e.episode_id for e in loaded] == [f"run{i}" for i in range(RUNS + 1)]
    assert all(e.rows > 0 for e in loaded)
    # the recorder's bag and the teacher's hold the same decisions: reading one is enough
    both = ds.encode_bag_episode(runs, runs / "run0" / "teacher_bags")
    assert both.rows == loaded[0].rows


def test_train_on_run_folders_puts_each_mission_in_one_split(runs, tmp_path):
    run = tmp_path / "train"
    assert main(["train", "--data", str(runs), "--out", str(run), "--epochs", "1",
                 "--threads", "1", "--seed", "0", "--no-progress", "--no-tensorboard",
                 "--no-export"]) == 0
    data = json.loads((run / "data_summary.json").read_text())
    split = data["split"]
    ids = [i for k in ("train", "val", "test") for i in split[k]]
    assert sorted(ids) == [f"run{i}" for i in range(RUNS + 1)]   # each mission once
    assert len(ids) == len(set(ids))
    assert sum(data[k]["episodes"] for k in ("train", "val", "test")) == RUNS + 1
