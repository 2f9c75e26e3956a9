"""Leave-N-out students (issue 6, Table III): ``train --exclude-uavs`` and the paper suite's
``--train-leave-out``, which trains and exports them as child processes.

Data: five greedy-taught episodes on 10 x 10 grids (teams of 3, 3, 1, 1 and 2 UAVs; the first
one loses a UAV and gains one mid-mission). The suite test trains two real students (1-2
epochs each, in parallel, as `uav-coverage train` / `export` children: about 25 s), one of
them resumed from an interrupted run."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from uav_coverage_tools.bench import leave_out as lo
from uav_coverage_tools.bench.paper import LEAVE_OUT_COUNTS, resolve_methods
from uav_coverage_tools.bench.paper_report import leave_out_section
from uav_coverage_tools.cli.main import build_parser
from uav_coverage_tools.cli.cmd_train import build_args
from uav_coverage_tools.learning import dataset as ds
from uav_coverage_tools.learning.config import TrainArgs
from uav_coverage_tools.learning.dagger import rollout_scenarios
from uav_coverage_tools.learning.leave_out import drop_excluded, starting_uavs
from uav_coverage_tools.runner.collect import CollectConfig, collect

TEAMS = [3, 3, 1, 1, 2]          # the starting team of each episode of the fixture


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bags")
    cfg = CollectConfig(teacher="greedy", seed=3, sides=(10,), radii=(1, 2), uavs=(1, 3),
                        max_steps=40, compare_greedy=False)
    collect(out, cfg, len(TEAMS), progress=False)
    return out


def _teams(data_dir: Path) -> dict[str, int]:
    """Episode id -> the starting team the collector recorded (episode.json)."""
    return {f"episodes/{p.parent.name}": json.loads(p.read_text())["uavs"]
            for p in sorted((data_dir / "episodes").glob("*/episode.json"))}


def _args(data_dir, out, **kw) -> TrainArgs:
    base = dict(data=str(data_dir), out=str(out), threads=1, progress=False,
                tensorboard=False, export=False, epochs=1)
    base.update(kw)
    return TrainArgs(**base)


# --------------------------------------------------------------- the training filter
def test_episodes_starting_with_an_excluded_team_are_dropped_before_the_split(data_dir,
                                                                              tmp_path):
    from uav_coverage_tools.learning.train import train

    teams = _teams(data_dir)
    assert sorted(teams.values()) == sorted(TEAMS)
    eps = ds.load_episodes(data_dir)
    assert {e.episode_id: starting_uavs(e) for e in eps} == teams   # joins/failures later
    kept, info = drop_excluded(eps, (3,))
    assert sorted(e.episode_id for e in kept) == sorted(k for k, v in teams.items() if v != 3)
    assert info["episodes"] == 2 and info["per_team"] == {"3": 2}
    assert info["rows"] == sum(e.rows for e in eps if teams[e.episode_id] == 3) > 0
    assert drop_excluded(eps, ())[0] == eps

    msgs: list[str] = []
    metrics = train(_args(data_dir, tmp_path / "run", exclude_uavs=(3, 2)), log=msgs.append)
    summary = json.loads((tmp_path / "run" / "data_summary.json").read_text())
    used = [i for part in summary["split"].values() for i in part]
    assert sorted(used) == sorted(k for k, v in teams.items() if v == 1)
    assert summary["excluded"]["uavs"] == [2, 3] and summary["excluded"]["episodes"] == 3
    assert any("left out 3 of 5 episodes" in m for m in msgs)
    assert metrics["data"]["excluded_uavs"] == [2, 3]
    args = json.loads((tmp_path / "run" / "args.json").read_text())
    assert args["exclude_uavs"] == [2, 3]
    with pytest.raises(ValueError, match="--resume cannot change exclude_uavs"):
        train(_args(data_dir, tmp_path / "run", exclude_uavs=(3,)), resume=True)


def test_exclude_option_parses_lists_and_rejects_bad_sizes(tmp_path):
    parser = build_parser()
    for given in (["2,4"], ["4", "2"], ["2,", "4"]):
        ns = parser.parse_args(["train", "--data", "d", "--out", str(tmp_path / "r"),
                                "--exclude-uavs", *given])
        assert build_args(ns).exclude_uavs == (2, 4)
    with pytest.raises(ValueError, match="exclude_uavs must be team sizes >= 1"):
        TrainArgs(data="d", exclude_uavs=(0,))
    with pytest.raises(ValueError, match="leaves no team size"):
        TrainArgs(data="d", exclude_uavs=tuple(range(1, 8)), dagger_rounds=1)


def test_dagger_rollouts_redraw_excluded_teams():
    plain = rollout_scenarios(TrainArgs(data="d", dagger_episodes=12), 1, set())
    assert {2, 3} & {len(s.uavs) for s in plain}                    # they do come up
    args = TrainArgs(data="d", dagger_episodes=12, exclude_uavs=(2, 3))
    redrawn = rollout_scenarios(args, 1, set())
    assert len(redrawn) == 12 and all(len(s.uavs) not in (2, 3) for s in redrawn)
    assert len({s.seed for s in redrawn}) == 12
    for a, b in zip(plain, redrawn):       # only the excluded ones were drawn again
        if len(a.uavs) not in (2, 3):
            assert a.to_dict() == b.to_dict()


def test_dagger_uavs_sets_the_rollout_teams_and_is_checked():
    args = TrainArgs(data="d", dagger_episodes=16, dagger_uavs=(8, 12))
    teams = [len(s.uavs) for s in rollout_scenarios(args, 1, set())]
    assert min(teams) >= 8 and max(teams) <= 12 and len(set(teams)) >= 3
    plain = [len(s.uavs) for s in rollout_scenarios(TrainArgs(data="d", dagger_episodes=16),
                                                   1, set())]
    assert max(plain) <= 7                          # Table II's 1-7 by default
    for bad in ((0, 4), (5, 3), (4,)):
        with pytest.raises(ValueError, match="dagger_uavs must be"):
            TrainArgs(data="d", dagger_uavs=bad)
    with pytest.raises(ValueError, match="leaves no team size"):
        TrainArgs(data="d", dagger_uavs=(8, 9), exclude_uavs=(8, 9), dagger_rounds=1)
    TrainArgs(data="d", dagger_uavs=(8, 9), exclude_uavs=(2, 3), dagger_rounds=1)

# ----------------------------------------------------------------- the paper suite
@pytest.mark.timeout(240)
def test_suite_trains_exports_resumes_and_reports_leave_out_students(data_dir, tmp_path,
                                                                     monkeypatch):
    from uav_coverage_tools.learning.train import train
    from uav_coverage_core.planners.student import StudentPlanner

    runs, models = tmp_path / "out" / lo.RUNS_DIR, tmp_path / "models"
    plan = lo.LeaveOutPlan(data=data_dir, runs_dir=runs, model_dir=models, counts=(2, 4),
                           epochs=2, jobs=2)
    # N = 4 was interrupted after its first epoch: the suite resumes it
    train(_args(data_dir, runs / "4", exclude_uavs=(4,)), log=lambda s: None)
    said: list[str] = []
    training = lo.train_leave_out(plan, say=said.append, progress=False)
    studs = training["students"]
    assert set(studs) == {"2", "4"}
    assert studs["4"]["status"] == "resumed" and studs["4"]["epochs_before"] == 1
    assert studs["2"]["status"] == "trained"
    for n, st in studs.items():
        assert st["epochs_run"] == 2 and st["train_s"] > 0 and st["wall_s"] > st["train_s"]
        onnx = models / f"leave_out_{n}.onnx"
        assert st["onnx"] == str(onnx) and onnx.stat().st_size > 100_000
        meta = StudentPlanner(onnx, watch=False).metadata         # loads and flies
        assert json.loads(meta["training_data"])["excluded_uavs"] == [int(n)]
        assert "round 0 epoch 2:" in (runs / n / "train.log").read_text()
    assert studs["2"]["excluded_episodes"] == 1 and studs["4"]["excluded_episodes"] == 0
    assert studs["2"]["split"]["train"]["episodes"] + studs["2"]["split"]["val"]["episodes"] \
        + studs["2"]["split"]["test"]["episodes"] == 4
    assert training["counts"]["2"]["excluded_rows"] == studs["2"]["excluded_decisions"] > 0
    assert any("leave-2-out student: 2 epochs" in s for s in said)

    # Table III picks them up
    m = resolve_methods(tmp_path / "student.onnx", models)
    assert sorted(m.leave_out) == [2, 4]
    assert any("N = 5, 6" in n for n in m.notes)
    text = "\n".join(leave_out_section(training))
    assert "## Leave-N-out training" in text and "leave_out_N.onnx" in text
    for n in ("2", "4"):
        assert f"| {n} | {studs[n]['excluded_episodes']} / " in text

    # a rerun skips what is done: no child process at all
    def no_child(*a, **k):
        raise AssertionError("a finished student was trained again")
    monkeypatch.setattr(lo.subprocess, "Popen", no_child)
    again = lo.train_leave_out(plan, say=lambda s: None, progress=False)
    assert {n: s["status"] for n, s in again["students"].items()} == {"2": "done before",
                                                                      "4": "done before"}
    assert LEAVE_OUT_COUNTS == (2, 4, 5, 6)
    # students of another lane plan than the suite's student are not done: trained again
    import dataclasses

    assert lo.is_done(plan, 2) is not None and studs["2"]["plan_kind"] == "auto"
    assert lo.is_done(dataclasses.replace(plan, plan_kind="flown"), 2) is None

    # a run of another feature encoder is not resumed (it would mix encoders)
    summary_file = runs / "4" / "data_summary.json"
    summary = json.loads(summary_file.read_text())
    summary["train"]["feature_version"] = -1
    summary_file.write_text(json.dumps(summary))
    (runs / "4" / lo.MARKER).unlink()
    with pytest.raises(ValueError, match="feature version -1"):
        lo.train_leave_out(plan, say=lambda s: None, progress=False)


def test_suite_options_are_checked(tmp_path):
    from uav_coverage_tools.cli.main import main

    assert main(["bench", "--suite", "paper", "--out", str(tmp_path / "o"),
                 "--train-leave-out", str(tmp_path / "none")]) == 2
    assert main(["bench", "--suite", "latency", "--train-leave-out", str(tmp_path)]) == 2
    with pytest.raises(ValueError, match="--leave-out-epochs"):
        lo.train_leave_out(lo.LeaveOutPlan(tmp_path, tmp_path, tmp_path, (2,), epochs=0))
