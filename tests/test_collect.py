"""Headless collection: episodes into mission bags, the summary, resume after an interruption."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ros_helpers import sigint_as_in_a_terminal
from uav_coverage_core.bags import iter_decisions, read_mission
from uav_coverage_tools.cli.main import main
from uav_coverage_core.planners import GreedyPlanner
from uav_coverage_tools.runner.collect import (CollectConfig, collect, episode_dir,
                                              episode_scenario)
from uav_coverage_tools.runner.headless import run_mission

CORE = Path(__file__).resolve().parents[1] / "src" / "uav_coverage_core"
# tiny, but with dynamic obstacles, failures and joins in the mix
TINY = dict(teacher="greedy", seed=3, sides=(8, 10), radii=(1,), uavs=(1, 3), max_steps=60,
            dynamic_share=0.5, events_share=0.7, static_share=0.5)


def bag_content(folder):
    """What a bag says, without its timestamps."""
    rec = read_mission(folder)
    return [(r.snapshot.step, r.uav_id, r.chosen, r.values.cells, r.values.scores)
            for r in iter_decisions(rec)]


def test_collect_writes_bags_summary_and_resumes(tmp_path, capsys):
    out = tmp_path / "c"
    cfg = CollectConfig(**TINY)
    data = collect(out, cfg, 3, jobs=2, progress=False)
    assert data["ran"] == [0, 1, 2] and data["episodes"] == 3 and not data["missing"]
    saved = json.loads((out / "collect_summary.json").read_text())
    assert saved["rows"] == data["rows"] > 0 and saved["episodes"] == 3
    assert data["ratio"] == 1.0 and data["teacher_steps_mean"] == data["greedy_steps_mean"]
    assert data["violations"] == 0
    rows = 0
    for i in range(3):
        folder = episode_dir(out, i)
        ep = json.loads((folder / "episode.json").read_text())
        rec = read_mission(folder)
        assert rec.custom_data["episode"] == str(i) and rec.custom_data["teacher"] == "greedy"
        sc = json.loads(rec.custom_data["scenario"])
        assert sc["name"] == episode_scenario(cfg, i).name == ep["scenario"]
        assert ep["decisions"] == rec.decisions and ep["rows"] == rec.rows
        assert rec.final_status.done
        steps = rec.final_status.steps_to_threshold
        assert (steps if steps >= 0 else None) == ep["steps"]
        rows += rec.rows
    assert rows == data["rows"]

    # interrupted: one done marker gone, one episode left half-written
    before = {i: (episode_dir(out, i) / f"ep_{i:05d}.mcap").stat().st_mtime_ns for i in range(3)}
    content = bag_content(episode_dir(out, 1))
    (episode_dir(out, 1) / "episode.json").unlink()
    (episode_dir(out, 3)).mkdir()
    (episode_dir(out, 3) / "ep_00003.mcap").write_bytes(b"\x89MCAP0\r\n partial")
    again = collect(out, cfg, 4, jobs=1, progress=False)
    assert again["ran"] == [1, 3] and again["episodes"] == 4
    after = {i: (episode_dir(out, i) / f"ep_{i:05d}.mcap").stat().st_mtime_ns for i in range(3)}
    assert after[0] == before[0] and after[2] == before[2] and after[1] != before[1]
    assert bag_content(episode_dir(out, 1)) == content          # the same episode, again
    assert collect(out, cfg, 4, jobs=2, progress=False)["ran"] == []   # all done: nothing

    with pytest.raises(ValueError, match="other settings.*seed"):
        collect(out, CollectConfig(**{**TINY, "seed": 4}), 4, progress=False)


def test_no_greedy_reports_no_comparison(tmp_path):
    """``--no-greedy``: the greedy planner is not flown, so the summary compares nothing
    (it once reported the teacher's own steps as greedy's, a ratio of 1.000)."""
    from uav_coverage_tools.runner.collect import report
    cfg = CollectConfig(**{**TINY, "teacher": "expert"}, compare_greedy=False)
    data = collect(tmp_path / "ng", cfg, 2, jobs=1, progress=False)
    assert data["teacher_steps_mean"] > 0 and data["greedy_compared"] == 0
    assert data["greedy_steps_mean"] is None and data["ratio"] is None
    assert data["greedy_reached"] == 0 and "greedy: not flown" in report(data)
    ep = json.loads((episode_dir(tmp_path / "ng", 0) / "episode.json").read_text())
    assert ep["greedy"] is None


def test_ctrl_c_then_resume(tmp_path):
    """Ctrl-C (SIGINT to the process group, workers included) mid-collection, then the same
    collection again: finished episodes stay as they are, the others are flown."""
    out = tmp_path / "int"
    env = dict(os.environ, PYTHONPATH=str(CORE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-m", "uav_coverage_tools.cli.main", "collect",
                             "--teacher", "greedy", "--episodes", "60", "--jobs", "2",
                             "--sides", "20", "--out", str(out), "--quiet"],
                            env=env, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=sigint_as_in_a_terminal)
    markers = lambda: sorted(out.glob("episodes/*/episode.json"))  # noqa: E731
    deadline = time.monotonic() + 60
    while len(markers()) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err, err
    done = {p.parent.name: p.parent.joinpath(p.parent.name + ".mcap").stat().st_mtime_ns
            for p in markers()}
    assert 2 <= len(done) < 60
    cfg = CollectConfig(teacher="greedy", sides=(20,))
    n = len(done) + 2
    again = collect(out, cfg, n, jobs=1, progress=False)
    assert again["episodes"] == n
    assert again["ran"] == [i for i in range(n) if f"ep_{i:05d}" not in done]
    for name, mtime in done.items():
        assert (out / "episodes" / name / f"{name}.mcap").stat().st_mtime_ns == mtime


def test_recorded_episode_matches_the_headless_mission(tmp_path):
    cfg = CollectConfig(**{**TINY, "compare_greedy": False})
    collect(tmp_path, cfg, 1, progress=False)
    result = run_mission(episode_scenario(cfg, 0), GreedyPlanner())
    rec = read_mission(episode_dir(tmp_path, 0))
    assert [s.step for s in rec.steps] == list(range(len(result.records) + 1))
    for step, r in zip(rec.steps, result.records):
        assert {i.uav_id: i.cell for i in step.intents} == r.intents
        assert list(step.snapshot.order) == list(r.before)
        assert step.status.step == r.step and not step.status.done
        assert all(i.decision_time_ms > 0 for i in step.intents)
    assert rec.steps[-1].status.coverage == pytest.approx(result.coverage[-1], abs=1e-6)


def test_shares_and_scenarios_are_deterministic():
    cfg = CollectConfig(seed=1, dynamic_share=0.3, events_share=0.3, static_share=0.2,
                        map_share=0.0)
    a = [episode_scenario(cfg, i) for i in range(60)]
    maps = [episode_scenario(CollectConfig(seed=1, map_share=0.3), i) for i in range(60)]
    drawn = [i for i in range(60) if maps[i] != a[i]]         # map-family missions instead
    assert 14 <= len(drawn) <= 22                                       # 30% of 60 is 18
    assert all(maps[i].static_obstacles and maps[i].max_steps >= 600 for i in drawn)
    assert a[:5] == [episode_scenario(cfg, i) for i in range(5)]
    assert len({s.seed for s in a}) == 60
    assert 14 <= sum(s.dynamic.active for s in a) <= 22                # 30% of 60 is 18
    assert 14 <= sum(bool(s.events) for s in a) <= 22
    assert 8 <= sum(bool(s.static_obstacles) for s in a) <= 16         # 20% of 60 is 12
    assert all(20 <= s.width <= 35 and 1 <= len(s.uavs) <= 7 for s in a)
    with pytest.raises(ValueError, match="dynamic_share"):
        CollectConfig(dynamic_share=1.5)
    big = [episode_scenario(CollectConfig(seed=1, uavs=(8, 12)), i) for i in range(30)]
    teams = {len(s.uavs) for s in big}
    assert teams <= set(range(8, 13)) and len(teams) >= 3
    for bad in ((0, 3), (5, 3), (4,)):
        with pytest.raises(ValueError, match="uavs must be"):
            CollectConfig(uavs=bad)


def cli(*args):
    env = dict(os.environ, PYTHONPATH=str(CORE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=120)


def test_cli_help_and_errors(tmp_path, capsys):
    proc = cli("collect", "--help")
    assert proc.returncode == 0, proc.stderr
    for flag in ("--teacher", "--episodes", "--jobs", "--out", "--seed", "--dynamic-share",
                 "--uavs", "--events-share", "expert", "greedy", "collect_summary.json", "resume"):
        assert flag in proc.stdout, flag
    assert "collect" in cli("--help").stdout
    bad = cli("collect", "--out", tmp_path / "x", "--dynamic-share", "2")
    assert bad.returncode == 2 and "fraction" in bad.stderr
    bad = cli("collect", "--out", tmp_path / "x", "--uavs", "9,3")
    assert bad.returncode == 2 and "uavs must be" in bad.stderr and "9,3" in bad.stderr
    # in-process: a tiny collection through the CLI, then a clear error on changed settings
    out = tmp_path / "cli"
    args = ["collect", "--teacher", "greedy", "--episodes", "2", "--jobs", "1", "--sides", "8",
            "--max-steps", "40", "--out", str(out), "--quiet"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "episodes: 2/2 done" in printed and "rows:" in printed and "ratio 1.000" in printed
    assert main(args + ["--seed", "9"]) == 2
    assert "other settings" in capsys.readouterr().err
