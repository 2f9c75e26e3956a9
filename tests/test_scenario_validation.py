"""Scenario files: every kind of bad file is rejected with its field named; good files load to
the right dataclass values; save -> load gives back an equal scenario."""
from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from uav_coverage_core.scenario import (DynamicObstacles, Event, Scenario, ScenarioError, UavSpec,
                                        load_scenario, random_scenario, save_scenario,
                                        scenario_from_dict)

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"

GOOD = {
    "name": "good",
    "seed": 7,
    "grid": {"width": 30, "height": 25},
    "threshold": 0.99,
    "max_steps": 300,
    "on_failure": "lose_coverage",
    "obstacles": {"static": [[3, 4], [3, 5]],
                  "dynamic": {"count": 4, "move_prob": 0.3, "appear_rate": 0.01, "lifetime": 10}},
    "uavs": [{"id": 0, "radius": 1, "start": [0, 0]}, {"id": 1, "radius": 3}],
    "events": [{"step": 15, "fail": 1}, {"step": 20, "join": {"id": 2, "radius": 2, "start": [29, 24]}}],
}


def _set(path: str, value):
    """A mutation of GOOD: set ``a.b[1].c`` to ``value`` (``value is DELETE`` removes it)."""
    def mutate(d):
        keys = path.replace("]", "").replace("[", ".").split(".")
        node = d
        for k in keys[:-1]:
            node = node[int(k)] if isinstance(node, list) else node[k]
        last = int(keys[-1]) if isinstance(node, list) else keys[-1]
        if value is DELETE:
            del node[last]
        else:
            node[last] = value
    return mutate


DELETE = object()

# (id, mutation of GOOD (in place, or returning the new document), field path the message must name, words the reason must contain)
BAD_FILES = [
    ("typo-radious", _set("uavs.1", {"id": 1, "radious": 3}), "uavs[1].radious",
     ["unknown key", "allowed: id, radius, start", "did you mean 'radius'"]),
    ("typo-top-level", _set("thresold", 0.9), "thresold", ["unknown key", "threshold"]),
    ("width-zero", _set("grid.width", 0), "grid.width", ["out of range", "1..500"]),
    ("height-too-big", _set("grid.height", 501), "grid.height", ["out of range", "1..500"]),
    ("width-float", _set("grid.width", 30.5), "grid.width", ["integer", "30.5"]),
    ("width-bool", _set("grid.width", True), "grid.width", ["integer", "true"]),
    ("grid-missing-height", _set("grid", {"width": 30}), "grid.height", ["missing", "required"]),
    ("no-grid", _set("grid", DELETE), "grid", ["missing", "required"]),
    ("threshold-above-one", _set("threshold", 1.5), "threshold", ["out of range", "(0, 1]"]),
    ("threshold-zero", _set("threshold", 0), "threshold", ["out of range", "(0, 1]"]),
    ("threshold-string", _set("threshold", "high"), "threshold", ["number", "'high'"]),
    ("max-steps-zero", _set("max_steps", 0), "max_steps", ["out of range", ">= 1"]),
    ("seed-negative", _set("seed", -3), "seed", ["out of range", ">= 0"]),
    ("name-empty", _set("name", ""), "name", ["non-empty string"]),
    ("on-failure-unknown", _set("on_failure", "explode"), "on_failure",
     ["lose_coverage", "keep_coverage", "'explode'"]),
    ("static-outside", _set("obstacles.static.1", [30, 5]), "obstacles.static[1]",
     ["outside the grid", "0 <= x < 30"]),
    ("static-duplicate", _set("obstacles.static.1", [3, 4]), "obstacles.static[1]",
     ["duplicate", "obstacles.static[0]"]),
    ("static-not-a-pair", _set("obstacles.static.0", [1, 2, 3]), "obstacles.static[0]", ["[x, y]"]),
    ("static-not-a-list", _set("obstacles.static", "3,4"), "obstacles.static", ["list of cells"]),
    ("dynamic-count-negative", _set("obstacles.dynamic.count", -1), "obstacles.dynamic.count",
     ["out of range", ">= 0"]),
    ("dynamic-move-prob", _set("obstacles.dynamic.move_prob", 1.2), "obstacles.dynamic.move_prob",
     ["out of range", "[0, 1]"]),
    ("dynamic-appear-rate", _set("obstacles.dynamic.appear_rate", -0.1),
     "obstacles.dynamic.appear_rate", ["out of range", "[0, 1]"]),
    ("dynamic-lifetime", _set("obstacles.dynamic.lifetime", 0), "obstacles.dynamic.lifetime",
     ["out of range", ">= 1"]),
    ("dynamic-typo", _set("obstacles.dynamic.moveprob", 0.2), "obstacles.dynamic.moveprob",
     ["unknown key", "move_prob"]),
    ("uavs-empty", _set("uavs", []), "uavs", ["non-empty list", "at least one UAV"]),
    ("uav-missing-radius", _set("uavs.1", {"id": 1}), "uavs[1].radius", ["missing", "required"]),
    ("uav-duplicate-id", _set("uavs.1.id", 0), "uavs[1].id", ["duplicate id 0", "uavs[0]"]),
    ("uav-negative-id", _set("uavs.0.id", -1), "uavs[0].id", ["out of range", "0..2147483647"]),
    ("uav-radius-big", _set("uavs.1.radius", 11), "uavs[1].radius", ["out of range", "1..10"]),
    ("uav-radius-zero", _set("uavs.0.radius", 0), "uavs[0].radius", ["out of range", "1..10"]),
    ("uav-start-outside", _set("uavs.0.start", [0, 25]), "uavs[0].start",
     ["outside the grid", "0 <= y < 25"]),
    ("uav-start-on-obstacle", _set("uavs.0.start", [3, 5]), "uavs[0].start",
     ["static obstacle", "obstacles.static[1]"]),
    ("uavs-share-start", _set("uavs.1", {"id": 1, "radius": 2, "start": [0, 0]}), "uavs[1].start",
     ["also the start of uavs[0]"]),
    ("event-both", _set("events.0", {"step": 3, "fail": 0, "join": {"id": 5, "radius": 1}}),
     "events[0]", ["exactly one", "both"]),
    ("event-neither", _set("events.0", {"step": 3}), "events[0]", ["exactly one", "neither"]),
    ("event-after-max-steps", _set("events.0.step", 301), "events[0].step", ["out of range", "0..300"]),
    ("event-negative-step", _set("events.0.step", -1), "events[0].step", ["out of range"]),
    ("fail-unknown-uav", _set("events.0.fail", 9), "events[0].fail", ["not flying", "UAV 9"]),
    ("fail-before-join", _set("events.0", {"step": 5, "fail": 2}), "events[0].fail",
     ["not flying at step 5"]),
    ("join-id-flying", _set("events.1.join.id", 0), "events[1].join.id", ["already flying"]),
    ("join-radius", _set("events.1.join.radius", 4.0), "events[1].join.radius", ["integer"]),
    ("join-start-outside", _set("events.1.join.start", [-1, 3]), "events[1].join.start",
     ["outside the grid"]),
    ("grid-all-blocked", lambda d: d.update(grid={"width": 2, "height": 1}, uavs=[{"id": 0, "radius": 1}],
                                           events=[], obstacles={"static": [[0, 0], [1, 0]]}),
     "obstacles.static", ["every one of the 2 cells"]),
    ("too-few-free-cells", lambda d: d.update(grid={"width": 3, "height": 2}, events=[],
                                             obstacles={"static": [[1, 1]], "dynamic": {"count": 4}},
                                             uavs=[{"id": 0, "radius": 1}, {"id": 1, "radius": 1}]),
     "obstacles", ["too few free cells", "5 free cells", "2 UAVs and 4 moving"]),
    ("top-level-list", lambda d: [d["grid"]], "(top level)", ["mapping", "a list of 1"]),
]


def _write(tmp_path: Path, data, name="bad.yaml") -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return p


@pytest.mark.parametrize("case,mutate,field,words", BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_bad_file_is_rejected_naming_field_and_reason(tmp_path, case, mutate, field, words):
    data = copy.deepcopy(GOOD)
    replaced = mutate(data)          # a mutation edits in place or returns a whole new document
    data = data if replaced is None else replaced
    path = _write(tmp_path, data, f"{case}.yaml")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert str(path) in msg
    assert any(p == field or (field == "(top level)" and p == "") for p, _ in info.value.problems), \
        f"{field!r} not among {info.value.problems}"
    assert f"{field}:" in msg
    for w in words:
        assert w in msg, f"{w!r} missing from: {msg}"


def test_every_problem_is_reported_at_once(tmp_path):
    data = copy.deepcopy(GOOD)
    data["grid"]["width"] = 0
    data["uavs"][1]["radius"] = 12
    data["threshold"] = 2
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, data))
    fields = [p for p, _ in info.value.problems]
    assert {"grid.width", "uavs[1].radius", "threshold"} <= set(fields)
    assert "3 problems" in str(info.value)


@pytest.mark.parametrize("text,words", [
    ("grid: {width: 30, height: 25\nuavs: []\n", ["not valid YAML", "line"]),
    ("grid: {width: 30, height: 25}\ngrid: {width: 3, height: 3}\nuavs: [{id: 0, radius: 1}]\n",
     ["duplicate key 'grid'", "line 1"]),
    ("", ["mapping"]),
])
def test_unparsable_or_ambiguous_yaml_is_rejected(tmp_path, text, words):
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    for w in words:
        assert w in str(info.value)
    assert str(path) in str(info.value)


def test_missing_file_is_a_scenario_error(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "nope.yaml")


def test_example_file_loads_to_the_issue_values():
    s = load_scenario(SCENARIOS / "example.yaml")
    assert s == Scenario(
        name="example", seed=7, width=30, height=25, threshold=0.99, max_steps=300,
        on_failure="lose_coverage", static_obstacles=((3, 4), (3, 5)),
        dynamic=DynamicObstacles(count=4, move_prob=0.3, appear_rate=0.01, lifetime=10),
        uavs=(UavSpec(0, 1, (0, 0)), UavSpec(1, 3, None)),
        events=(Event(step=15, fail=1), Event(step=20, join=UavSpec(2, 2, (29, 24)))))


def test_demo_file_loads():
    s = load_scenario(SCENARIOS / "demo.yaml")
    assert (s.width, s.height, len(s.uavs), s.max_steps) == (30, 30, 4, 300)
    assert s.dynamic.active and s.dynamic.count > 0
    assert isinstance(s.seed, int)


def test_minimal_file_takes_the_dataclass_defaults(tmp_path):
    path = _write(tmp_path, "grid: {width: 5, height: 4}\nuavs:\n  - {id: 3, radius: 2, start: null}\n",
                  "tiny.yaml")
    s = load_scenario(path)
    base = DynamicObstacles()
    assert s.name == "tiny" and s.seed == 0
    assert (s.threshold, s.max_steps, s.on_failure) == (0.99, 300, "lose_coverage")
    assert s.static_obstacles == () and s.events == () and s.dynamic == base
    assert s.uavs == (UavSpec(3, 2, None),)


def test_partial_dynamic_block_keeps_other_defaults():
    d = copy.deepcopy(GOOD)
    d["obstacles"]["dynamic"] = {"count": 2}
    s = scenario_from_dict(d)
    assert s.dynamic == DynamicObstacles(count=2, move_prob=0.0, appear_rate=0.0, lifetime=10)


def test_join_may_reuse_the_id_of_a_failed_uav():
    d = copy.deepcopy(GOOD)
    d["events"] = [{"step": 20, "join": {"id": 1, "radius": 2}}, {"step": 15, "fail": 1}]
    s = scenario_from_dict(d)           # events are checked in step order, as the world runs them
    assert [e.step for e in s.events] == [20, 15]


def test_dict_errors_name_the_dict_source():
    d = copy.deepcopy(GOOD)
    d["max_steps"] = "lots"
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(d)
    assert "<dict>" in str(info.value) and "max_steps" in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("source", ["example", "demo", "random"])
def test_save_then_load_gives_an_equal_scenario(tmp_path, source):
    if source == "random":
        originals = [random_scenario(s, static=True, dynamic=True, fail=True, join=True,
                                     starts="mixed") for s in range(10)]
    else:
        originals = [load_scenario(SCENARIOS / f"{source}.yaml")]
    for i, s in enumerate(originals):
        path = save_scenario(s, tmp_path / "out" / f"{i}.yaml")
        assert load_scenario(path) == s
        assert scenario_from_dict(s.to_dict()) == s


def test_save_refuses_an_invalid_scenario(tmp_path):
    bad = Scenario(name="bad", seed=1, width=4, height=4, uavs=(UavSpec(0, 0),))
    with pytest.raises(ScenarioError, match=r"uavs\[0\]\.radius"):
        save_scenario(bad, tmp_path / "bad.yaml")
    assert not (tmp_path / "bad.yaml").exists()
