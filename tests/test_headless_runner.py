"""The headless mission runner: missions, the summary, the audit and the output files."""
import json

import numpy as np
import pytest

from uav_coverage_core.planners import GreedyPlanner, RandomPlanner
from uav_coverage_tools.runner.headless import audit, run_mission, summary, write_outputs
from uav_coverage_core.scenario.model import DynamicObstacles, Event, Scenario, UavSpec
from uav_coverage_core.scenario.table3 import TABLE3
from uav_coverage_core.world.grid import chebyshev


def small_scenario(**kw):
    base = dict(name="small", seed=4, width=14, height=12,
                uavs=(UavSpec(0, 1, (0, 0)), UavSpec(1, 2), UavSpec(2, 1)),
                static_obstacles=((5, 5), (5, 6), (6, 5)),
                dynamic=DynamicObstacles(count=2, move_prob=0.4, appear_rate=0.005, lifetime=4),
                events=(Event(6, fail=2), Event(9, join=UavSpec(3, 1, (13, 11)))))
    base.update(kw)
    return Scenario(**base)


def test_small_mission_reaches_tau_without_violations():
    result = run_mission(small_scenario(), GreedyPlanner())
    s = summary(result)
    assert s["reached"] and s["steps"] == len(s["coverage"]) - 1
    assert s["coverage"][s["steps"]] >= 0.99 > max(s["coverage"][:s["steps"]])
    assert s["violations"] == {"collision": 0, "obstacle": 0, "outside": 0, "too_far": 0,
                               "swap": 0, "separation": 0}
    assert s["lower_bound"] <= s["steps"]
    assert [e.get("fail", e.get("join")) for e in s["events_log"]] == [2, 3]
    # trajectories: every alive UAV at every step, moves within the radius
    radius = {"0": 1, "1": 2, "2": 1, "3": 1}
    for uid, pts in s["trajectories"].items():
        for (t0, x0, y0), (t1, x1, y1) in zip(pts, pts[1:]):
            assert t1 == t0 + 1 and chebyshev((x0, y0), (x1, y1)) <= radius[uid]
    assert s["trajectories"]["2"][-1][0] == 6   # failed at step 6
    assert s["trajectories"]["3"][0][:1] == [9]  # joined at step 9
    assert s["trajectories"]["0"][0] == [0, 0, 0]


def test_summary_fields_and_types():
    s = summary(run_mission(small_scenario(), RandomPlanner()))
    json.dumps(s)  # plain data only
    types = {"scenario": str, "policy": str, "seed": int, "uavs": int, "max_steps": int,
             "reached": bool, "final_coverage": float, "coverage": list, "violations": dict,
             "rejected": dict, "lower_bound": int, "events_log": list, "wall_time_s": float,
             "decision_time": dict, "trajectories": dict, "final_map": dict, "grid": dict,
             "threshold": float, "steps_run": int}
    for key, kind in types.items():
        assert isinstance(s[key], kind), key
    assert s["steps"] is None or isinstance(s["steps"], int)
    assert s["policy"] == "random" and s["scenario"] == "small" and s["uavs"] == 3
    assert set(s["violations"]) == {"collision", "obstacle", "outside", "too_far", "swap",
                                    "separation"}
    assert s["final_coverage"] == s["coverage"][-1]
    assert len(s["coverage"]) == s["steps_run"] + 1
    assert {"median_ms", "p95_ms", "mean_ms", "max_ms", "count"} <= set(s["decision_time"])
    assert s["decision_time"]["count"] == s["steps_run"]


def test_mission_stops_at_max_steps_with_steps_null():
    s = summary(run_mission(small_scenario(max_steps=3), GreedyPlanner()))
    assert s["steps"] is None and not s["reached"] and s["steps_run"] == 3
    assert len(s["coverage"]) == 4


def test_same_seed_same_summary_other_seed_differs():
    def strip(s):
        return {k: v for k, v in s.items() if k not in ("wall_time_s", "decision_time")}

    a = strip(summary(run_mission(small_scenario(), RandomPlanner())))
    b = strip(summary(run_mission(small_scenario(), RandomPlanner())))
    c = strip(summary(run_mission(small_scenario(seed=5), RandomPlanner())))
    assert a == b
    assert a["trajectories"] != c["trajectories"]


def test_audit_catches_an_executed_violation():
    result = run_mission(small_scenario(max_steps=5), GreedyPlanner())
    assert sum(audit(result).values()) == 0
    rec = result.records[2]
    uid, other = list(rec.executed)[:2]
    far = (rec.before[uid][0] + 5, rec.before[uid][1])
    rec.executed[uid] = far
    rec.after[uid] = far
    rec.after[other] = far
    counts = audit(result)
    assert counts["too_far"] == 1 and counts["collision"] >= 1


def test_outputs_written_and_nonempty(tmp_path):
    result = run_mission(small_scenario(), GreedyPlanner())
    paths = write_outputs(result, tmp_path / "out")
    for key in ("summary", "coverage", "paths"):
        assert paths[key].exists() and paths[key].stat().st_size > 1000
        if key != "summary":
            assert paths[key].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    loaded = json.loads(paths["summary"].read_text())
    assert loaded["steps"] == summary(result)["steps"]


def test_writers_take_plain_data(tmp_path):
    # the ROS mission runner hands in its own dict: no World behind it
    data = {"scenario": "plain", "policy": "greedy", "grid": {"width": 6, "height": 4},
            "threshold": 0.9, "coverage": [0.2, 0.5, 0.95], "events_log": [{"step": 1, "fail": 1}],
            "trajectories": {"0": [[0, 0, 0], [1, 1, 1], [2, 2, 2]], "1": [[0, 5, 3], [1, 4, 3]]},
            "final_map": {"static_obstacles": [[3, 0]], "obstacles": [[3, 0], [0, 3]],
                          "uncovered_free": [[5, 0]]}}
    paths = write_outputs(data, tmp_path)
    assert json.loads(paths["summary"].read_text()) == data
    assert paths["paths"].stat().st_size > 1000 and paths["coverage"].stat().st_size > 1000
    with pytest.raises(ValueError, match="coverage"):
        write_outputs({k: v for k, v in data.items() if k != "coverage"}, tmp_path)


def test_table3_row_mission():
    row = TABLE3[1]  # 30x20, radii (3, 3)
    s = summary(run_mission(row.scenario(seed=0), GreedyPlanner()))
    assert s["reached"] and sum(s["violations"].values()) == 0
    assert s["lower_bound"] <= s["steps"] <= 3 * row.paper_llm_steps
    assert np.all(np.diff(s["coverage"]) >= 0)  # no failures: coverage never falls
