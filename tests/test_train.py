"""Training the student: bags -> encoded samples, the split, a CLI run (checkpoints, CSV,
metrics, curves, ONNX), exact resumption, export, a DAgger round, and the CLI's help.

Data: six greedy-taught episodes on 10 x 10 grids recorded by ``runner.collect`` (real bags,
read back by ``bags.reader``). Two ONNX exports in all (one by ``train``, one by ``export``),
the rest trains with ``export=False`` for a few epochs on one thread."""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from uav_coverage_core.bags.reader import iter_decisions, read_mission
from uav_coverage_tools.bench.common import repo_root
from uav_coverage_tools.cli.main import main
from uav_coverage_core.features.encoder import FEATURE_VERSION, encode
from uav_coverage_core.features.onnx_io import META_FEATURE_VERSION, META_TRAINING_DATA
from uav_coverage_tools.learning import dataset as ds
from uav_coverage_tools.learning import splits
from uav_coverage_tools.learning.config import TrainArgs
from uav_coverage_tools.learning.dagger import TorchStudentPlanner
from uav_coverage_tools.learning.from_onnx import onnx_state
from uav_coverage_tools.learning.train import (CSV_FIELDS, load_checkpoint,
                                              model_from_checkpoint, train)
from uav_coverage_core.planners.base import ActionValues, blocked_cells, choose, decide_team
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_core.planners.plan_tracker import PlanTracker
from uav_coverage_core.planners.student import StudentPlanner
from uav_coverage_tools.runner.collect import CollectConfig, collect
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.world import World

torch.set_num_threads(1)
EPISODES = 6


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bags")
    cfg = CollectConfig(teacher="greedy", seed=3, sides=(10,), radii=(1, 2), uavs=(1, 3),
                        max_steps=60, compare_greedy=False)
    collect(out, cfg, EPISODES, progress=False)
    return out


def targs(data, out, **kw) -> TrainArgs:
    base = dict(data=str(data), out=str(out), threads=1, progress=False, tensorboard=False,
                export=False, teacher="greedy", dagger_sides=(10,), dagger_max_steps=25,
                dagger_episodes=2, seed=0)
    base.update(kw)
    return TrainArgs(**base)


@pytest.fixture(scope="module")
def cli_run(data_dir, tmp_path_factory) -> Path:
    """A run through ``uav-coverage train``: 3 epochs, exported at the end."""
    run = tmp_path_factory.mktemp("runs") / "cli"
    rc = main(["train", "--data", str(data_dir), "--out", str(run), "--epochs", "3",
               "--threads", "1", "--seed", "0", "--no-progress", "--no-tensorboard"])
    assert rc == 0
    return run


def _snapshot(seed=1):
    world = World(Scenario("t", seed, 10, 10, (UavSpec(0, 1), UavSpec(1, 2), UavSpec(2, 1)),
                           static_obstacles=((4, 4), (5, 4))))
    return world, snapshot_roundtrip(world.snapshot())


# ------------------------------------------------------------------------- the data
def test_encoded_rows_equal_the_encoder_and_the_cache_is_reused(data_dir, monkeypatch):
    eps = ds.load_episodes(data_dir)
    assert len(eps) == EPISODES and all(e.rows > 0 for e in eps)
    ep = eps[0]
    rows = list(iter_decisions(read_mission(data_dir / ep.episode_id)))
    assert len(rows) == ep.rows
    plan = PlanTracker()                            # the flying student's plan, replayed
    for r, row in enumerate(rows):
        steps = plan.costs(row.snapshot, row.uav_id)
        f, g = encode(row.snapshot, row.uav_id, row.claimed, steps), ep.features(r)
        for name in ("spatial", "agents", "agent_mask", "actions", "action_mask",
                     "global_ctx"):
            np.testing.assert_array_equal(getattr(f, name), getattr(g, name), err_msg=name)
        assert (f.cells, f.stay_index) == (g.cells, g.stay_index)
        assert f.coverage == pytest.approx(g.coverage)
        assert row.values.cells == f.cells          # greedy scores the encoder's candidates
        np.testing.assert_allclose(ep.target(r), row.values.scores, rtol=0, atol=1e-4)

    calls = []
    real = ds.encode_bag_episode
    monkeypatch.setattr(ds, "encode_bag_episode", lambda *a: calls.append(a) or real(*a))
    again = ds.load_episodes(data_dir)
    assert calls == []                               # every episode came from the cache
    np.testing.assert_array_equal(again[0].targets, ep.targets)
    bag = next((data_dir / ep.episode_id).glob("*.mcap"))
    st = bag.stat()
    os.utime(bag, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))   # the bag "changed"
    ds.load_episodes(data_dir)
    assert [Path(c[1]).name for c in calls] == [Path(ep.episode_id).name]

    s = splits.summarize(eps)
    assert s["episodes"] == EPISODES and s["rows"] == sum(e.rows for e in eps)
    assert s["teacher_sources"] == {"greedy": s["rows"]} and list(s["per_grid"]) == ["10"]


def test_targets_align_to_the_encoder_and_bad_rows_are_dropped():
    _, snap = _snapshot()
    f = encode(snap, 0, {})
    n = len(f.cells)
    good = ActionValues(0, f.cells, tuple(float(i) for i in range(n)), ("",) * n, "t")
    rev = ActionValues(0, f.cells[::-1], good.scores[::-1], ("",) * n, "t")
    np.testing.assert_array_equal(ds.align_targets(f.cells, rev), good.scores)
    missing = ActionValues(0, f.cells[:-1], good.scores[:-1], ("",) * (n - 1), "t")
    assert ds.align_targets(f.cells, missing) is None
    other = ActionValues(0, f.cells[:-1] + ((9, 9),), good.scores, ("",) * n, "t")
    assert ds.align_targets(f.cells, other) is None
    high = ActionValues(0, f.cells, (150.0,) * n, ("",) * n, "t")
    ep = ds.encode_rows("e", [(snap, 0, {}, good, f.cells[0]), (snap, 0, {}, rev, f.cells[0]),
                              (snap, 0, {}, missing, f.cells[0]),
                              (snap, 0, {}, other, f.cells[0]),
                              (snap, 0, {}, high, f.cells[0])])
    assert ep.rows == 2
    assert ep.meta["dropped"] == {"candidates_differ": 2, "bad_scores": 1, "no_candidates": 0}
    np.testing.assert_array_equal(ep.target(1), np.arange(n, dtype=np.float32))


def test_split_is_by_episode_and_seeded(cli_run, data_dir):
    assert splits.split_counts(20, 0.2, 0.15) == (13, 4, 3)          # the paper's 13/4/3
    ids = [f"ep_{i:03d}" for i in range(20)]
    a = splits.split_episodes(ids, 0.2, 0.15, seed=7)
    assert [len(a[k]) for k in ("train", "val", "test")] == [13, 4, 3]
    assert sorted(a["train"] + a["val"] + a["test"]) == ids
    assert a == splits.split_episodes(ids[::-1], 0.2, 0.15, seed=7)
    assert a != splits.split_episodes(ids, 0.2, 0.15, seed=8)
    split = json.loads((cli_run / "data_summary.json").read_text())["split"]
    sets = [set(split[k]) for k in ("train", "val", "test")]
    assert not (sets[0] & sets[1] or sets[0] & sets[2] or sets[1] & sets[2])
    assert set.union(*sets) == {e.episode_id for e in ds.load_episodes(data_dir)}
    assert all(sets[:2])


# ----------------------------------------------------------------------- a CLI run
def test_cli_run_writes_checkpoints_logs_metrics_curves_and_model(cli_run):
    for name in ("checkpoints/last.pt", "checkpoints/best.pt", "log.csv", "metrics.json",
                 "curves.png", "student.onnx", "args.json", "data_summary.json"):
        assert (cli_run / name).is_file(), name
    rows = list(csv.DictReader((cli_run / "log.csv").open()))
    assert [int(r["epoch"]) for r in rows] == [1, 2, 3]
    assert tuple(rows[0]) == CSV_FIELDS
    loss = [float(r["losses/loss"]) for r in rows]
    assert loss[-1] < loss[0]                                  # it learns
    assert all(0 <= float(r["val/top1"]) <= 1 for r in rows)
    m = json.loads((cli_run / "metrics.json").read_text())
    assert m["epochs_run"] == 3 and 1 <= m["best"]["epoch"] <= 3
    assert m["best"]["val"]["loss"] == pytest.approx(
        min(float(r["val/loss"]) for r in rows), rel=1e-5)
    assert m["data"]["train"]["rows"] > 0 and m["data"]["test"]["episodes"] >= 1
    assert (cli_run / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    last = load_checkpoint(cli_run / "checkpoints" / "last.pt")
    assert last["round_state"]["epoch"] == 3 and last["round_state"]["done"] == "epochs"
    assert {"model", "optimizer", "scheduler", "rng", "args", "data_summary"} <= set(last)


def test_exported_model_flies_valid_decisions(cli_run):
    planner = StudentPlanner(cli_run / "student.onnx", watch=False)
    # a run with the defaults builds the shipped student's conv widths, not the paper's
    assert tuple(json.loads(planner.metadata["model_config"])["cnn_channels"]) == \
        TrainArgs().cnn_channels == tuple(onnx_state(repo_root() / "models" /
                                                     "student.onnx")[0].cnn_channels)
    summary = json.loads(planner.metadata[META_TRAINING_DATA])
    assert summary["train"]["rows"] > 0 and summary["feature_version"] == FEATURE_VERSION
    model = model_from_checkpoint(load_checkpoint(cli_run / "checkpoints" / "best.pt"))
    torch_planner = TorchStudentPlanner(model)
    world, snap = _snapshot(seed=4)
    for _ in range(5):
        decisions = decide_team(planner, snap)
        claimed = {}
        for uid, d in decisions.items():
            assert d.cell in snap.actions(uid)
            assert d.cell not in blocked_cells(snap, uid, claimed)
            ref = torch_planner.score(snap, uid, claimed)
            np.testing.assert_allclose(d.values.scores, ref.scores, atol=1e-2)  # Q in [0,100]
            claimed[uid] = d.cell
        assert len(set(claimed.values())) == len(claimed)
        world.apply(claimed)
        snap = snapshot_roundtrip(world.snapshot())
    assert sum(world.rejected.values()) == 0


def test_export_command_writes_the_best_model(cli_run, tmp_path, capsys):
    out = tmp_path / "models" / "student.onnx"
    assert main(["export", str(cli_run), "--out", str(out)]) == 0
    a = StudentPlanner(out, watch=False)
    b = StudentPlanner(cli_run / "student.onnx", watch=False)
    assert a.metadata[META_FEATURE_VERSION] == str(FEATURE_VERSION)
    data = json.loads(a.metadata[META_TRAINING_DATA])
    assert data["run"] == cli_run.name and data["train"]["episodes"] >= 1   # by name (issue 25)
    _, snap = _snapshot(seed=2)
    inputs, _ = StudentPlanner.encode_inputs(snap, 1, {0: snap.agent(0).cell})
    np.testing.assert_allclose(a.q_values(inputs), b.q_values(inputs), atol=1e-6)
    assert main(["export", str(tmp_path / "nope"), "--out", str(out)]) == 2
    assert "run folder" in capsys.readouterr().err


def test_a_paper_features_student_never_reads_the_plan(data_dir, tmp_path, capsys):
    """``train --features paper``: the network zeroes plan_steps and compactness itself (in
    the exported graph too), and the policy keeps no lane plan for it."""
    run = tmp_path / "paper"
    assert main(["train", "--data", str(data_dir), "--out", str(run), "--epochs", "1",
                 "--threads", "1", "--seed", "0", "--features", "paper", "--no-progress",
                 "--no-tensorboard"]) == 0
    planner = StudentPlanner(run / "student.onnx", watch=False)
    cfg = json.loads(planner.metadata["model_config"])
    assert cfg["dropped_actions"] == ["plan_steps", "compactness"] and not planner.uses_plan
    _, snap = _snapshot(seed=2)
    inputs, _ = StudentPlanner.encode_inputs(snap, 1, {0: snap.agent(0).cell})
    base = planner.q_values(inputs)
    changed = dict(inputs, actions=inputs["actions"].copy())
    changed["actions"][..., 8], changed["actions"][..., 14] = 0.9, -0.4
    assert np.array_equal(planner.q_values(changed), base)          # never seen
    changed["actions"][..., 9] = 1.0 - changed["actions"][..., 9]
    assert not np.array_equal(planner.q_values(changed), base)      # the gain is
    world, snap = _snapshot(seed=4)
    for _ in range(3):
        decisions = decide_team(planner, snap)
        world.apply({uid: d.cell for uid, d in decisions.items()})
        snap = world.snapshot()
    assert planner.plan.plans_made == 0
    assert main(["train", "--data", str(data_dir), "--out", str(tmp_path / "x"),
                 "--features", "nope"]) == 2
    assert "features must be one of full, paper" in capsys.readouterr().err


# ----------------------------------------------------------------------- resuming
def test_resume_continues_exactly_and_a_finished_run_does_nothing(data_dir, tmp_path):
    straight = train(targs(data_dir, tmp_path / "a", epochs=2), log=lambda s: None)
    train(targs(data_dir, tmp_path / "b", epochs=1), log=lambda s: None)
    first = load_checkpoint(tmp_path / "b" / "checkpoints" / "last.pt")
    assert first["round_state"]["epoch"] == 1
    resumed = train(targs(data_dir, tmp_path / "b", epochs=2), resume=True, log=lambda s: None)
    a = load_checkpoint(tmp_path / "a" / "checkpoints" / "last.pt")
    b = load_checkpoint(tmp_path / "b" / "checkpoints" / "last.pt")
    assert b["round_state"]["epoch"] == 2
    for k, v in a["model"].items():
        assert torch.equal(v, b["model"][k]), k
    steps_a = [s["step"] for s in a["optimizer"]["state"].values()]
    assert steps_a == [s["step"] for s in b["optimizer"]["state"].values()]
    assert float(steps_a[0]) == 2 * float(first["optimizer"]["state"][0]["step"])
    assert [h["losses/loss"] for h in a["history"]] == [h["losses/loss"] for h in b["history"]]
    assert resumed["final"]["losses/loss"] == straight["final"]["losses/loss"]
    assert len(list(csv.DictReader((tmp_path / "b" / "log.csv").open()))) == 2

    last = tmp_path / "b" / "checkpoints" / "last.pt"
    before = (last.stat().st_mtime_ns, (tmp_path / "b" / "log.csv").read_text())
    msgs = []
    train(targs(data_dir, tmp_path / "b", epochs=2), resume=True, log=msgs.append)
    assert (last.stat().st_mtime_ns, (tmp_path / "b" / "log.csv").read_text()) == before
    assert "nothing to do" in msgs[0]
    with pytest.raises(ValueError, match="lr"):
        train(targs(data_dir, tmp_path / "b", epochs=2, lr=1e-3), resume=True)
    with pytest.raises(FileExistsError, match="--resume"):
        train(targs(data_dir, tmp_path / "b", epochs=2))


# ------------------------------------------------------------------------- DAgger
def test_dagger_round_adds_student_states_labelled_by_the_teacher(data_dir, tmp_path):
    run = tmp_path / "dagger"
    m = train(targs(data_dir, run, epochs=1, dagger_rounds=1), log=lambda s: None)
    info = json.loads((run / "dagger" / "round_01" / "round.json").read_text())
    assert info["episodes"] == 2 and info["rows"] > 0
    student = TorchStudentPlanner(model_from_checkpoint(
        load_checkpoint(run / "checkpoints" / "round_00.pt")))
    teacher, rows = GreedyPlanner(), 0
    for ep in sorted((run / "dagger" / "round_01" / "episodes").iterdir()):
        for snap, uid, claimed, values, chosen in iter_decisions(read_mission(ep)):
            want = teacher.score(snap, uid, claimed)         # the teacher's label
            assert values.source == "greedy" and values.cells == want.cells
            np.testing.assert_allclose(values.scores, want.scores, atol=1e-4)
            mine = student.score(snap, uid, claimed)          # the student flew
            assert chosen == choose(mine, blocked_cells(snap, uid, claimed),
                                    snap.agent(uid).cell)
            rows += 1
    assert rows == info["rows"]
    log = list(csv.DictReader((run / "log.csv").open()))
    assert [int(r["round"]) for r in log] == [0, 1]
    assert int(log[1]["charts/train_rows"]) == int(log[0]["charts/train_rows"]) + rows
    assert m["data"]["dagger"] == {"rounds": 1, "teacher": "greedy", "episodes": 2,
                                   "rows": rows}


# ---------------------------------------------------------------------------- CLI
def test_cli_help_is_fast_and_errors_are_clear(tmp_path, capsys):
    core = str(Path(__file__).resolve().parents[1] / "src" / "uav_coverage_core")
    env = dict(os.environ, PYTHONPATH=core + os.pathsep + os.environ.get("PYTHONPATH", ""))
    code = ("import sys\nfrom uav_coverage_tools.cli.main import main\n"
            "for c in ('train', 'export'):\n"
            "    try:\n        main([c, '--help'])\n    except SystemExit:\n        pass\n"
            "print('TORCH', 'torch' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    for flag in ("--data", "--dagger-rounds", "--dagger-episodes", "--teacher", "--resume",
                 "--batch-size", "--threads", "--checkpoint"):
        assert flag in out.stdout
    assert "TORCH False" in out.stdout                 # torch loads only to train/export
    assert main(["train", "--out", str(tmp_path / "r")]) == 2
    assert "--data DIR is required" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "r"), "--resume"]) == 2
    assert "nothing to resume" in capsys.readouterr().err
    assert main(["train", "--data", str(tmp_path / "none"), "--out", str(tmp_path / "r")]) == 2
    assert "does not exist" in capsys.readouterr().err
