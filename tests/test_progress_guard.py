"""The student's progress guard (``planners.progress_guard``): a network that would stand still
forever is kept moving by the guard alone.

The network here is a tiny ONNX graph whose ``q`` is each candidate's ``stay`` feature: it
always wants to stay. Without the guard such a team covers nothing past its start; with it the
team reaches tau on rooms, mazes and random maps from one site or scattered, and no stall is
longer than the guard's two stages plus the map's diameter over the radius.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from onnx import TensorProto, helper

from onnx_helpers import save_tiny_model
from test_progress import KINDS, diameter, longest_stall, mission
from uav_coverage_core.features.encoder import encode
from uav_coverage_core.planners.progress_guard import (GUARD_REASON, STALL_STEPS, guard_scores,
                                                       guard_stage, longest_recent_stall,
                                                       progress_mask, stalled_for)
from uav_coverage_core.planners.student import StudentPlanner
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.world import World

DTYPES = {"float32": TensorProto.FLOAT, "bool": TensorProto.BOOL}


def stay_model(path: Path) -> Path:
    """``q`` = the ``stay`` feature (actions[:, :, 4]): 1 for staying, 0 for every move."""
    index = helper.make_tensor("stay_index", TensorProto.INT64, [], [4])
    node = helper.make_node("Gather", ["actions", "stay_index"], ["q"], axis=2)
    return save_tiny_model(path, node, [index])


def test_stall_lengths_read_from_the_coverage_history():
    assert stalled_for([]) == 0 and stalled_for([0.1]) == 0
    assert stalled_for([0.0, 0.1, 0.1, 0.1]) == 2
    assert stalled_for([0.0, 0.0, 0.0]) == 2          # never grew
    h = [0.0, 0.1] + [0.1] * 9 + [0.2, 0.3, 0.3, 0.3]   # a 9-step stall, then 2 steps
    assert longest_recent_stall(h, 30) == 9
    assert longest_recent_stall(h, 2) == 2             # the long one ended too long ago
    assert guard_stage(h, 4, 30) == 2 and guard_stage(h, 5, 30) == 1
    assert guard_stage(h, 4, 2) == 0 and guard_stage(h, 0, 30) == 0


def test_the_stage_read_from_the_last_values_is_the_whole_historys():
    """guard_stage reads only the last hold + 2 steps + 2 values (a decision converts a few
    dozen, not the mission's): the stage is that of the whole history."""
    rng = np.random.default_rng(0)
    for _ in range(3000):
        grows = rng.random(int(rng.integers(1, 120))) < rng.uniform(0.05, 0.9)
        h = tuple(np.cumsum(grows).astype(float).tolist())
        for steps in (1, 2, 4, 6):
            for hold in (0, 5, 30):
                s = longest_recent_stall(h, hold)
                want = 2 if s >= 2 * steps else 1 if s >= steps else 0
                assert guard_stage(h, steps, hold) == want, (h, steps, hold)


def test_kept_candidates_rank_above_the_others_in_the_networks_order():
    s = np.array([100.0, 0.0, 50.0, 20.0])
    keep = np.array([False, True, False, True])
    out, changed = guard_scores(s, keep)
    assert changed and out[1] > 0 and out[3] > out[1]
    assert min(out[keep]) > max(out[~keep]) and out[0] > out[2]
    assert guard_scores(s, np.ones(4, bool)) == (s, False)
    assert guard_scores(s, np.zeros(4, bool)) == (s, False)


def test_the_mask_keeps_gains_moves_closer_and_the_plan_only_at_stage_one():
    # a UAV of radius 1 in the covered left half of a 12 x 5 field: no candidate gains, the
    # ones to the right are closer to the uncovered half
    sc = Scenario("half", 0, 12, 5, (UavSpec(0, 1, (1, 2)),), max_steps=50)
    world = World(sc)
    world.covered[:, :6] = True
    snap = world.snapshot()
    f = encode(snap, 0, {}, np.array([3.0 if c[0] <= 1 else 5.0 for c in snap.actions(0)]))
    xs = np.array([c[0] for c in f.cells])
    mask2 = progress_mask(f.actions, 2, use_plan=True)
    assert mask2.any() and (xs[mask2] == 2).all() and (mask2 == (xs == 2)).all()
    mask1 = progress_mask(f.actions, 1, use_plan=True)   # + the plan's cheapest (x <= 1)
    assert (mask1 == ((xs == 2) | (xs <= 1))).all()
    assert (progress_mask(f.actions, 1, use_plan=False) == mask2).all()


@pytest.mark.parametrize("kind", KINDS)
def test_a_network_that_always_stays_is_kept_moving(tmp_path, kind):
    model = stay_model(tmp_path / "stays.onnx")
    for seed in range(4):
        sc, free, r = mission(kind, seed)
        off = StudentPlanner(model, watch=False, progress_guard_steps=0)
        stall, reached = longest_stall(sc, off)
        assert not reached and stall >= sc.max_steps - 1 and off.guarded == 0
        on = StudentPlanner(model, watch=False)
        stall, reached = longest_stall(sc, on)
        bound = 2 * STALL_STEPS + 2 * math.ceil(diameter(free) / r)
        assert reached, f"the guarded stay-lover missed tau on {sc.name}"
        assert stall <= bound, f"{sc.name}: {stall} steps without a new cell (bound {bound})"
        assert on.guarded > 0


def test_the_guard_says_which_candidates_it_put_down(tmp_path):
    model = stay_model(tmp_path / "stays.onnx")
    sc = Scenario("open", 0, 10, 10, (UavSpec(0, 1, (0, 0)),), max_steps=50)
    world = World(sc)
    p = StudentPlanner(model, watch=False)
    for _ in range(STALL_STEPS + 1):
        world.apply({0: (0, 0)})                     # stays: the history stalls
    v = p.score(world.snapshot(), 0, {})
    stay = v.cells.index((0, 0))
    assert v.reasons[stay] == GUARD_REASON and v.scores[stay] < max(v.scores)
    assert all(r in ("", GUARD_REASON) for r in v.reasons) and "" in v.reasons


def test_progress_guard_steps_must_not_be_negative(tmp_path):
    with pytest.raises(ValueError, match="progress_guard_steps"):
        StudentPlanner(stay_model(tmp_path / "stays.onnx"), progress_guard_steps=-1)
