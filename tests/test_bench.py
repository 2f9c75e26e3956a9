"""The partition-and-sweep baseline and ``uav-coverage bench`` (issue 6).

The sweep planner is flown headless on Table III rows and through a failure and a join; its
regions are checked directly. The CLI suites run as a user runs them (a fresh interpreter):
``--suite paper --quick`` is the slow one (about 20-60 s here, up to ~4 minutes on a loaded
2-core machine), ``--suite latency --json`` exports and times a network (~30 s).
"""
import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uav_coverage_core.planners import decide_team, make_planner, planner_names
from uav_coverage_core.planners.sweep import SweepPlanner, describe_plan
from uav_coverage_core.planners.sweep_lanes import lane_route, missed_cells, route_steps
from uav_coverage_core.planners.sweep_regions import connect, partition, sweep_rate
from uav_coverage_tools.runner.headless import audit, run_mission
from uav_coverage_core.scenario.model import DynamicObstacles, Event, Scenario, UavSpec
from uav_coverage_core.scenario.table3 import TABLE3
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.world import World

CORE = Path(__file__).resolve().parents[1] / "src" / "uav_coverage_core"


def cli(*args, timeout=120):
    """The CLI in a fresh interpreter, as a user runs it."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(CORE) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=timeout)


def connected(mask: np.ndarray, start) -> bool:
    """Whether every True cell of ``mask`` is 8-connected to ``start`` within the mask."""
    h, w = mask.shape
    seen = {start}
    todo = [start]
    while todo:
        x, y = todo.pop()
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                q = (x + dx, y + dy)
                if 0 <= q[0] < w and 0 <= q[1] < h and q not in seen and mask[q[1], q[0]]:
                    seen.add(q)
                    todo.append(q)
    return len(seen) == int(mask.sum())


# ------------------------------------------------------------------ the sweep planner
@pytest.mark.parametrize("row", [0, 3, 6])
@pytest.mark.parametrize("seed", [0, 1])
def test_sweep_reaches_tau_on_table3_rows(row, seed):
    sc = TABLE3[row].scenario(seed)
    planner = make_planner("sweep")
    result = run_mission(sc, planner)
    steps = result.world.steps_to_threshold()
    assert steps is not None, f"row {row} seed {seed}: C = {result.world.coverage_history[-1]}"
    assert audit(result) == {"collision": 0, "obstacle": 0, "outside": 0, "too_far": 0,
                             "swap": 0, "separation": 0}
    assert sum(result.world.rejected.values()) == 0       # it never asked for a bad move
    lb = result.world.lower_bound()
    assert lb <= steps <= 3 * lb                           # a real sweep, not a random walk
    assert planner.plans == 1                               # nothing changed: one plan


def test_sweep_replans_after_a_failure_and_a_join():
    uavs = tuple(UavSpec(i, r) for i, r in enumerate((1, 2, 2)))
    sc = Scenario("fail-join", 4, 30, 25, uavs, on_failure="lose_coverage",
                  events=(Event(step=8, fail=1), Event(step=14, join=UavSpec(3, 2, (29, 24)))))
    planner = SweepPlanner()
    seen = []

    def on_decide(world, snap, decisions):
        seen.append((snap.step, sorted(snap.order), planner.plans))
        regions = planner.regions(snap)
        assert sorted(regions) == sorted(snap.order)    # one region per alive UAV
        owned = np.sum([m for m in regions.values()], axis=0)
        assert (owned == 1).all()                       # every cell owned exactly once

    result = run_mission(sc, planner, on_decide=on_decide)
    assert result.world.steps_to_threshold() is not None
    assert sum(audit(result).values()) == 0
    plans = {step: n for step, _, n in seen}
    assert plans[7] == 1 and plans[8] == 2 and plans[14] == 3   # re-planned at each event
    assert [ids for s, ids, _ in seen if s == 8][0] == [0, 2]
    assert [ids for s, ids, _ in seen if s == 14][0] == [0, 2, 3]


def test_sweep_handles_dynamic_and_static_obstacles():
    static = tuple((10, y) for y in range(3, 18)) + tuple((x, 12) for x in range(15, 27))
    sc = Scenario("obstacles", 2, 30, 22, tuple(UavSpec(i, r) for i, r in enumerate((1, 2, 3))),
                  static_obstacles=static,
                  dynamic=DynamicObstacles(count=6, move_prob=0.5, appear_rate=0.002, lifetime=6))
    result = run_mission(sc, SweepPlanner())
    assert result.world.steps_to_threshold() is not None
    assert sum(audit(result).values()) == 0


def test_sweep_scores_and_reasons():
    sc = TABLE3[2].scenario(5)
    world = World(sc)
    planner = SweepPlanner()
    planner.reset(sc.seed)
    for _ in range(3):
        snap = snapshot_roundtrip(world.snapshot())
        decisions = decide_team(planner, snap)
        for uid, d in decisions.items():
            v = d.values
            assert v.source == "sweep" and len(v.cells) == len(snap.actions(uid))
            assert all(0.0 < s <= 100.0 for s in v.scores) and max(v.scores) == pytest.approx(100.0)
            assert all(r for r in v.reasons)
            best = v.cells[int(np.argmax(v.scores))]
            target = planner.routes(snap)[uid][0] if planner.routes(snap)[uid] else None
            if target is not None and max(abs(best[0] - target[0]), abs(best[1] - target[1])) == 0:
                assert "advances the sweep" in v.reasons[int(np.argmax(v.scores))]
            # graded by the distance to the next lane point: farther never scores higher
            if target is not None:
                dist = [max(abs(c[0] - target[0]), abs(c[1] - target[1])) for c in v.cells]
                for a in range(len(dist)):
                    for b in range(len(dist)):
                        if dist[a] < dist[b]:
                            assert v.scores[a] > v.scores[b]
        world.apply({uid: d.cell for uid, d in decisions.items()})


def test_sweep_works_from_a_snapshot_alone_and_on_a_new_mission():
    sc = TABLE3[4].scenario(2)
    first = run_mission(sc, SweepPlanner())
    world = World(sc)
    for _ in range(6):   # six greedy steps, then a fresh sweep planner takes over mid-mission
        world.apply({u: d.cell for u, d in decide_team(make_planner("greedy"),
                                                       world.snapshot()).items()})
    fresh = SweepPlanner()
    while not world.done:
        world.apply({u: d.cell for u, d in decide_team(fresh, world.snapshot()).items()})
    assert world.reached and sum(world.rejected.values()) == 0
    assert first.world.reached
    # the same planner object on another mission without reset: the step goes back, it replans
    plans = fresh.plans
    other = World(dataclasses.replace(sc, seed=sc.seed + 1))
    while not other.done:
        other.apply({u: d.cell for u, d in decide_team(fresh, other.snapshot()).items()})
    assert other.reached and sum(other.rejected.values()) == 0
    assert fresh.plans == plans + 1


def test_partition_regions_are_connected_and_shared_by_sweep_rate():
    work = np.ones((30, 30), dtype=bool)
    sources = [(2, 2), (27, 3), (15, 27), (14, 14)]
    radii = [1, 3, 2, 3]
    labels, _ = partition(work, sources, radii)
    rates = np.array([sweep_rate(r) for r in radii], dtype=float)
    share = work.sum() * rates / rates.sum()
    for k, s in enumerate(sources):
        region = labels == k
        assert region[s[1], s[0]]
        assert connected(region, s)
        assert abs(region.sum() - share[k]) <= 0.1 * share[k] + 5, (k, region.sum(), share[k])
    # a stray piece of a region is handed to a neighbour that touches it
    lab = np.zeros((5, 5), dtype=np.int64)
    lab[:, 3:] = 1
    lab[0, 0] = 1                      # region 1's piece cut off from its UAV at (4, 4)
    fixed = connect(lab, [(1, 2), (4, 4)])
    assert fixed[0, 0] == 0 and connected(fixed == 1, (4, 4)) and connected(fixed == 0, (1, 2))


@pytest.mark.parametrize("radius", [1, 2, 3])
def test_lane_route_covers_its_work(radius):
    work = np.zeros((25, 30), dtype=bool)
    work[3:20, 5:27] = True
    work[8:12, 10:14] = False          # a hole
    route = lane_route(work, (0, 0), radius)
    assert route and missed_cells(work, route, radius) <= 0.01 * work.sum()
    assert all(0 <= x < 30 and 0 <= y < 25 for x, y in route)
    ideal = work.sum() / sweep_rate(radius)
    assert ideal <= route_steps(route, (0, 0), radius) <= 3 * ideal + 10
    assert lane_route(np.zeros((5, 5), dtype=bool), (0, 0), radius) == []


def test_sweep_is_registered_and_describes_its_plan():
    assert "sweep" in planner_names()
    planner = make_planner("sweep")
    assert isinstance(planner, SweepPlanner)
    snap = World(TABLE3[1].scenario(0)).snapshot()
    plan = describe_plan(planner, snap)
    info = plan["uavs"]
    assert plan["plan_made_at_step"] == 0 and sorted(info) == sorted(snap.order)
    total = sum(v["work_cells"] for v in info.values())
    assert total == int((snap.free & ~snap.covered).sum())
    assert all(v["waypoints_left"] > 0 for v in info.values())


# ------------------------------------------------------------------------- the CLI
def test_bench_help_and_bad_input(tmp_path):
    top = cli("--help")
    assert top.returncode == 0 and "bench" in top.stdout
    helped = cli("bench", "--help")
    assert helped.returncode == 0
    for word in ("--suite", "latency", "perf", "paper", "--quick", "--starts", "--model", "--out",
                 "--json", "Table III", "example", "maps", "--methods", "MovingAI"):
        assert word in helped.stdout, word
    no_out = cli("bench", "--suite", "paper", "--quick")
    assert no_out.returncode == 2 and "--out" in no_out.stderr
    missing = cli("bench", "--suite", "latency", "--model", tmp_path / "nope.onnx")
    assert missing.returncode == 2 and "nope.onnx" in missing.stderr
    bad = cli("bench", "--suite", "fast")
    assert bad.returncode == 2 and "--suite" in bad.stderr


def test_paper_suite_skips_a_bad_or_missing_student(tmp_path):
    from uav_coverage_tools.bench.paper import resolve_methods

    m = resolve_methods(tmp_path / "student.onnx")
    assert m.student is None and m.primary.name == "teacher" and "stand-in" in m.primary.title
    assert any("no student model" in n for n in m.notes)
    (tmp_path / "student.onnx").write_bytes(b"not a model")
    m = resolve_methods(tmp_path / "student.onnx")
    assert m.student is None and any("could not be used" in n for n in m.notes)
    assert any("leave-N-out" in n for n in m.notes)


@pytest.mark.timeout(420)
def test_SLOW_paper_quick_suite_writes_the_report_and_figures(tmp_path):
    """The reduced paper suite end to end (the slowest test here: ~20-60 s on an idle 2-core
    machine, allowed up to ~4 minutes)."""
    out = tmp_path / "paper"
    proc = cli("bench", "--suite", "paper", "--quick", "--quiet", "--out", out, timeout=400)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = (out / "REPORT.md").read_text()
    for section in ("## Table III", "## Summary", "## Fig. 4", "## Fig. 5", "## Fig. 6c",
                    "## Fig. 7", "## Fig. 8", "## Fig. 9", "## Dynamic obstacle density",
                    "steps / lower bound", "counts at its step limit"):
        assert section in report, section
    for png in ("fig4_coverage.png", "fig5_paths.png", "fig6c.png", "fig7.png", "fig8.png",
                "fig9_boxplot.png", "density.png"):
        path = out / png
        assert path.stat().st_size > 10_000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"({png})" in report
    data = json.loads((out / "results.json").read_text())
    summary = data["summary"]
    assert summary["violations"] == 0
    rows = summary["table3"]
    assert len(rows) == 7 and all(r["methods"]["sweep"]["runs"] == 3 for r in rows)
    for row in rows:                      # the lower bound is a bound
        for name in ("teacher", "greedy", "sweep"):
            assert row["methods"][name]["mean"] >= row["lower_bound"]
    s = summary["summary"]
    assert set(s) >= {"teacher", "greedy", "sweep"} and s["greedy"]["vs_greedy"] == 1.0
    assert s["sweep"]["missed"] == 0 and s["sweep"]["vs_lower_bound"] < 3.0
    if "student" not in s:
        assert "no student model" in report
    runs = [r for r in data["runs"] if r["group"] == "fig9"]
    assert runs and all(r["max_steps"] == 80 for r in runs)


@pytest.mark.timeout(300)
def test_maps_quick_suite_flies_public_maps_and_draws_the_paths(tmp_path):
    """``--suite maps --quick`` with greedy: two 32 x 32 MovingAI maps, one-site and
    scattered teams, read through the scenario map loader (a few seconds)."""
    out = tmp_path / "maps"
    proc = cli("bench", "--suite", "maps", "--quick", "--quiet", "--methods", "greedy",
               "--out", out, timeout=280)
    assert proc.returncode == 0, proc.stderr[-3000:]
    data = json.loads((out / "results.json").read_text())
    runs = data["runs"]
    assert {(r["map"], r["launch"]) for r in runs} == {
        (m, l) for m in ("room-32-32-4", "maze-32-32-4") for l in ("site", "scattered")}
    for r in runs:
        assert r["method"] == "greedy" and r["violations"] == 0 and r["max_steps"] == 200
        assert 4 <= len(r["radii"]) <= 16 and r["bound"] >= r["area_bound"] >= 1
        assert r["steps_counted"] >= r["bound"]                   # the bound is a bound
    fams = data["summary"]["families"]
    assert set(fams) == {"room", "maze"}
    o = data["summary"]["overall"]["greedy"]
    assert o["missions"] == 4 and o["vs_greedy"] == 1.0 and o["vs_lower_bound"] >= 1.0
    report = (out / "REPORT.md").read_text()
    assert "| room | greedy |" in report and "÷ expert" in report
    pngs = sorted(out.glob("paths_*.png"))
    assert [p.name for p in pngs] == ["paths_room-32-32-4_scattered_greedy.png",
                                      "paths_room-32-32-4_site_greedy.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    bad = cli("bench", "--suite", "maps", "--methods", "greedy,astar", "--out", out)
    assert bad.returncode == 2 and "--methods" in bad.stderr
    other = cli("bench", "--suite", "general", "--methods", "greedy", "--out", out)
    assert other.returncode == 2 and "--suite maps only" in other.stderr
    bad = cli("bench", "--suite", "maps", "--maps", "room-32-32-4,atlantis", "--out", out)
    assert bad.returncode == 2 and "--maps" in bad.stderr and "den312d" in bad.stderr
    one = cli("bench", "--suite", "maps", "--quick", "--quiet", "--methods", "greedy", "--maps",
              "random-32-32-20", "--out", tmp_path / "one", timeout=120)
    assert one.returncode == 0, one.stderr[-2000:]
    runs = json.loads((tmp_path / "one" / "results.json").read_text())["runs"]
    assert {r["map"] for r in runs} == {"random-32-32-20"} and len(runs) == 2


def test_maps_suite_skips_a_student_it_cannot_fly(tmp_path):
    from uav_coverage_tools.bench.maps import MapsConfig, methods

    ms, notes = methods(MapsConfig(methods=("greedy", "student"), model=tmp_path / "no.onnx"))
    assert [m.name for m in ms] == ["greedy"] and "no student model" in notes[0]
    (tmp_path / "bad.onnx").write_bytes(b"not a model")
    ms, notes = methods(MapsConfig(methods=("student", "expert"), model=tmp_path / "bad.onnx"))
    assert [m.name for m in ms] == ["expert"] and "could not be used" in notes[0]
    with pytest.raises(ValueError, match="unknown method"):
        methods(MapsConfig(methods=("astar",)))


def test_latency_json_prints_one_object():
    proc = cli("bench", "--suite", "latency", "--json", "--runs", "20", timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    data = json.loads(proc.stdout)        # stdout is exactly one JSON object
    assert data["onnx_ms"] > 0 and data["torch_ms"] > 0
    assert (data["grid"], data["agents"], data["actions"]) == (35, 8, 49)
    # the whole decision (plan update included) beside the network alone, at G=35 and G=64
    big = data["large"]
    assert (big["grid"], big["agents"], big["actions"]) == (64, 12, 49)
    for case in (data, big):
        assert not case["replanned"]         # a kept plan: decision_ms holds no fresh plan
        assert case["decision_ms"] > case["onnx_ms"] * 0.5 and case["plan_update_ms"] > 0
        assert case["plan_ms"] > case["plan_update_ms"]
        # done ahead (plan, maps, the conv part of the split network), the rest is short
        assert case["prepare_ms"] > 0 and case["after_prepare_ms"] < case["decision_ms"]
    assert {"decision_ms_max", "large_decision_ms_max"} <= set(data["targets"])
    shipped = CORE.parents[1] / "models" / "student.onnx"
    assert data["model"] == (str(shipped) if shipped.exists() else "untrained")
