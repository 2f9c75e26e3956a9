"""Mirrored training rows: ``augment.mirror`` of an encoded decision equals the encoding of the
mirrored decision (snapshot, claims and plan costs mirrored), candidate by candidate, on states
of real missions with obstacles, several radii and non-square grids."""
from __future__ import annotations

import numpy as np
import pytest

from uav_coverage_core.features.encoder import encode
from uav_coverage_tools.learning.augment import mirror, random_mirror
from uav_coverage_core.planners.base import decide_team
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.snapshot import AgentView, Snapshot
from uav_coverage_core.world.world import World


def _flip_cell(c, w, h, fx, fy):
    return (w - 1 - c[0] if fx else c[0], h - 1 - c[1] if fy else c[1])


def _flip_snapshot(s: Snapshot, fx: bool, fy: bool) -> Snapshot:
    def grid(m):
        m = m[:, ::-1] if fx else m
        return np.ascontiguousarray(m[::-1, :] if fy else m)

    f = lambda c: _flip_cell(c, s.width, s.height, fx, fy)  # noqa: E731
    agents = tuple(AgentView(a.id, f(a.cell), a.radius, tuple(f(c) for c in a.path))
                   for a in s.agents)
    return Snapshot(s.step, s.width, s.height, s.threshold, grid(s.obstacles), grid(s.covered),
                    agents, s.coverage_history)


def _states():
    """(snapshot, uav, claims) of every decision of two short missions."""
    out = []
    for seed, (w, h) in ((3, (13, 9)), (8, (10, 12))):
        sc = Scenario("m", seed, w, h, (UavSpec(0, 1), UavSpec(1, 2), UavSpec(2, 3)),
                      static_obstacles=((4, 4), (5, 4), (2, 7)), max_steps=12)
        world = World(sc)
        while not world.done:
            snap = snapshot_roundtrip(world.snapshot())
            decisions = decide_team(GreedyPlanner(), snap)
            claimed = {}
            for uid, d in decisions.items():
                out.append((snap, uid, dict(claimed)))
                claimed[uid] = d.cell
            world.apply({u: d.cell for u, d in decisions.items()})
    return out


@pytest.mark.parametrize("fx,fy", [(True, False), (False, True), (True, True)])
def test_mirrored_row_equals_the_encoding_of_the_mirrored_state(fx, fy):
    rng = np.random.default_rng(1)
    for snap, uid, claimed in _states():
        k = len(snap.actions(uid))
        steps = rng.integers(0, 12, size=k).astype(float)      # some plan's costs
        f = encode(snap, uid, claimed, steps)
        m = mirror(f, fx, fy)
        w, h = snap.width, snap.height
        flipped = _flip_snapshot(snap, fx, fy)
        by_cell = dict(zip((_flip_cell(c, w, h, fx, fy) for c in f.cells), steps))
        ref_cells = flipped.actions(uid)
        ref = encode(flipped, uid, {j: _flip_cell(c, w, h, fx, fy) for j, c in claimed.items()},
                     np.array([by_cell[c] for c in ref_cells]))
        np.testing.assert_array_equal(m.spatial, ref.spatial)
        np.testing.assert_allclose(m.agents, ref.agents, atol=1e-6)
        np.testing.assert_array_equal(m.global_ctx, ref.global_ctx)
        assert sorted(m.cells) == sorted(ref.cells)
        pos = {c: i for i, c in enumerate(ref.cells)}
        order = [pos[c] for c in m.cells]
        np.testing.assert_allclose(m.actions, ref.actions[order], atol=1e-6)
        assert m.stay_index == f.stay_index and m.coverage == f.coverage


def test_random_mirror_draws_all_four_and_never_changes_the_input():
    snap, uid, claimed = _states()[5]
    f = encode(snap, uid, claimed)
    before = f.actions.copy()
    rng = np.random.default_rng(0)
    seen = {(random_mirror(f, rng).cells[0]) for _ in range(40)}
    assert len(seen) == 4
    np.testing.assert_array_equal(f.actions, before)
    assert mirror(f, False, False) is f


def test_training_batches_mirror_rows_only_when_asked():
    from uav_coverage_tools.learning import dataset as ds

    greedy = GreedyPlanner()
    rows = [(s, u, c, greedy.score(s, u, c), None) for s, u, c in _states() if s.width == 13]
    samples = ds.SampleSet([ds.encode_rows("e", rows)])
    idx = list(range(len(samples)))
    plain = samples.batch(idx)
    again = samples.batch(idx)
    np.testing.assert_array_equal(plain.actions, again.actions)
    mixed = samples.batch(idx, np.random.default_rng(3))
    np.testing.assert_array_equal(mixed.targets, plain.targets)       # same candidates order
    changed = [not np.array_equal(mixed.spatial[i], plain.spatial[i]) for i in idx]
    assert 0 < sum(changed) < len(idx)
