"""The lane plan a student reads (``PlanTracker(plan_kind)``): trained against one kind, the
model carries it in its ``model_config``, and the drone's planner keeps that kind; training's
encoded rows equal what the drone computes for the same mission; each kind has its own feature
cache; an unknown kind is refused with a message naming it, at every entry (tracker, model
config, training arguments, a model file)."""
from __future__ import annotations

import json

import numpy as np
import onnx
import pytest

from uav_coverage_core.bags.reader import iter_decisions, read_mission
from uav_coverage_core.features.encoder import FEATURE_VERSION, encode
from uav_coverage_core.features.onnx_io import META_MODEL_CONFIG
from uav_coverage_core.planners.expert import ExpertPlanner
from uav_coverage_core.planners.plan_tracker import PlanTracker
from uav_coverage_core.planners.student import (StudentModelError, StudentPlanner,
                                                default_model_path, plan_kind)
from uav_coverage_core.scenario.generator import family_scenario
from uav_coverage_core.scenario.table3 import TABLE3
from uav_coverage_core.world.world import World
from uav_coverage_tools.learning import dataset as ds
from uav_coverage_tools.learning.config import TrainArgs
from uav_coverage_tools.learning.export import export_onnx, read_metadata, set_metadata
from uav_coverage_tools.learning.model import ModelConfig, StudentNet
from uav_coverage_tools.runner.collect import CollectConfig, collect


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("bags")
    cfg = CollectConfig(teacher="expert", seed=5, sides=(12,), radii=(1, 2), uavs=(2, 3),
                        max_steps=40, compare_greedy=False, map_share=1.0)
    collect(out, cfg, 3, progress=False)
    return out


def _with_config(tmp_path, name, **changes):
    """The shipped student with its model_config changed by ``changes`` (None: key removed)."""
    proto = onnx.load(str(default_model_path()))
    meta = {p.key: p.value for p in proto.metadata_props}
    cfg = json.loads(meta[META_MODEL_CONFIG])
    for k, v in changes.items():
        if v is None:
            cfg.pop(k, None)
        else:
            cfg[k] = v
    set_metadata(proto, {**meta, META_MODEL_CONFIG: json.dumps(cfg)})
    path = tmp_path / name
    onnx.save(proto, str(path))
    return path


def test_unknown_kinds_are_refused_by_name(tmp_path):
    for make in (lambda: PlanTracker("lanes"), lambda: ModelConfig(plan_kind="lanes"),
                 lambda: TrainArgs(plan_kind="lanes")):
        with pytest.raises(ValueError, match=r"plan_kind must be one of auto, flown.*'lanes'"):
            make()
    bad = _with_config(tmp_path, "bad_kind.onnx", plan_kind="spiral")
    with pytest.raises(StudentModelError, match=r"bad_kind.onnx.*'spiral'.*auto, flown"):
        StudentPlanner(bad)


def test_the_model_names_the_plan_the_drone_keeps(tmp_path):
    shipped = StudentPlanner()
    named = json.loads(shipped.metadata[META_MODEL_CONFIG]).get("plan_kind", "auto")
    assert plan_kind(shipped.metadata) == named == shipped.plan.plan_kind
    assert StudentPlanner(_with_config(tmp_path, "auto.onnx", plan_kind="auto")).plan.plan_kind \
        == "auto"
    old = StudentPlanner(_with_config(tmp_path, "old.onnx", plan_kind=None))
    assert old.plan.plan_kind == "auto"                    # exported before the key existed
    # a network trained against the flown plan, exported: its file names the kind
    path = export_onnx(StudentNet(ModelConfig(d=16, cnn_channels=(4, 4, 4),
                                              head_hidden=(16, 16, 16), plan_kind="flown")),
                       tmp_path / "flown.onnx")
    assert json.loads(read_metadata(path)[META_MODEL_CONFIG])["plan_kind"] == "flown"
    flown = StudentPlanner(path)
    assert flown.plan.plan_kind == "flown"
    snap = World(family_scenario("rooms", 2)).snapshot()
    flown.score(snap, snap.order[0], {})
    assert flown.plan._expert.last_flights         # it chose its plan by flying the kinds
    # a reload that changes the kind gives the planner a tracker of the new kind
    _with_config(tmp_path, "flown.onnx", plan_kind="auto")
    assert flown.check_reload() and flown.plan.plan_kind == "auto"


def test_a_flown_tracker_keeps_the_experts_choice_of_plan():
    # a rooms mission: the expert picks its plan by flying its kinds ahead; the flown tracker
    # (no memory of advice) flies the same and keeps the same plan
    snap = World(family_scenario("rooms", 2)).snapshot()
    teacher = ExpertPlanner(track_advice=False, plan_kind="flown")
    teacher.plan_costs(snap, 0)
    tracker = PlanTracker("flown")
    costs = tracker.costs(snap, 0)
    assert tracker._expert.last_plan_kind == teacher.last_plan_kind
    # the flights are the teacher's own (advice tracked): the same steps, the same choice
    assert tracker._expert.last_flights == teacher.last_flights
    assert set(tracker._expert.last_flights) == {"lanes", "regions", "nearest", "greedy"}
    np.testing.assert_array_equal(costs, teacher.plan_costs(snap, 0))


def test_training_rows_equal_the_drones_features_and_kinds_cache_apart(data_dir):
    auto = ds.load_episodes(data_dir)
    flown = ds.load_episodes(data_dir, plan_kind="flown")
    cache = data_dir / ds.DEFAULT_CACHE
    assert (cache / f"v{FEATURE_VERSION}").is_dir()
    assert (cache / f"v{FEATURE_VERSION}-flown").is_dir()
    assert {e.meta["plan_kind"] for e in auto} == {"auto"}
    assert {e.meta["plan_kind"] for e in flown} == {"flown"}
    differ = 0
    for ep, ep_auto in zip(flown, auto):
        rows = list(iter_decisions(read_mission(data_dir / ep.episode_id)))
        assert len(rows) == ep.rows
        plan = PlanTracker("flown")                 # what a drone flying this model keeps
        for r, row in enumerate(rows):
            f = encode(row.snapshot, row.uav_id, row.claimed, plan.costs(row.snapshot, row.uav_id))
            g = ep.features(r)
            for name in ("spatial", "agents", "actions", "action_mask", "global_ctx"):
                np.testing.assert_array_equal(getattr(f, name), getattr(g, name), err_msg=name)
            differ += not np.array_equal(g.actions, ep_auto.features(r).actions)
    assert differ > 0          # the kinds give other plan_steps somewhere: the cache must split
    again = ds.load_episodes(data_dir, plan_kind="flown")
    np.testing.assert_array_equal(again[0].actions, flown[0].actions)


def test_the_greedy_kind_shows_the_way_to_the_nearest_uncovered_cell(monkeypatch):
    # greedy keeps no route; its plan costs are those of the nearest kind (steps to the nearest
    # uncovered cell), not zeros that would leave a student reading them nowhere to go
    import uav_coverage_core.planners.expert as expert

    monkeypatch.setattr(expert, "FLOWN_KINDS", ("greedy",))
    snap = World(family_scenario("rooms", 2)).snapshot()
    tracker = PlanTracker("flown")
    nearest = ExpertPlanner(track_advice=False, plan_kind="nearest")
    for uav in snap.order:
        costs = tracker.costs(snap, uav)
        np.testing.assert_array_equal(costs, nearest.plan_costs(snap, uav))
    assert tracker._expert.last_plan_kind == "greedy"
    assert costs.max() > 0


def test_off_its_route_the_tracker_keeps_its_kind_where_the_teacher_flies_again(monkeypatch):
    # one UAV flies away from its route: the flown tracker makes a new plan of the kind in use
    # without a flight (milliseconds on a drone); a planner that re-flies (the teacher's rule)
    # flies every kind again
    import uav_coverage_core.planners.expert as expert

    flights = []
    real = expert.fly
    monkeypatch.setattr(expert, "fly", lambda *a, **k: flights.append(1) or real(*a, **k))
    world = World(TABLE3[6].scenario(0))             # 30 x 25, 6 UAVs: flown picks lanes
    tracker = PlanTracker("flown")
    refly = ExpertPlanner(track_advice=False, plan_kind="flown")
    snap = world.snapshot()
    tracker.costs(snap, snap.order[0])
    kind = tracker._expert.last_plan_kind
    assert kind in ("lanes", "regions")
    calls = {"tracker": [], "refly": []}
    runaway = snap.order[0]
    for _ in range(30):
        snap = world.snapshot()
        for who, p in (("tracker", tracker), ("refly", refly)):
            n, made = len(flights), (p.plans_made)
            (p.costs if who == "tracker" else p.plan_costs)(snap, runaway)
            if p.plans_made != made:
                reason = (p._expert if who == "tracker" else p).last_replan_reason
                calls[who].append((reason, len(flights) - n))
        wp = tracker._expert._state.tracks[runaway].route
        goal = wp[tracker._expert._state.tracks[runaway].ptr] if wp else snap.agent(runaway).cell
        far = max(snap.actions(runaway), key=lambda c: max(abs(c[0] - goal[0]), abs(c[1] - goal[1])))
        world.apply({runaway: far})
        if len(calls["tracker"]) > 0 and len(calls["refly"]) > 1:
            break
    off = [c for c in calls["tracker"] if "off its route" in c[0]]
    assert off and all(n == 0 for _, n in off), calls
    assert tracker._expert.last_plan_kind == kind
    assert any("off its route" in r and n > 0 for r, n in calls["refly"][1:]), calls
