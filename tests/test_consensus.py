"""Onboard coordination in the core (consensus): replicas that hear the same intents apply the
same rounds as the headless world; a replica made to disagree finds out at the close of the
round and takes the agreed state from a peer; a drone that hears nobody holds its cell; a UAV
left out comes back at the step its return names."""
import dataclasses

import numpy as np
import pytest

from uav_coverage_core.consensus.fingerprint import world_fingerprint
from uav_coverage_core.consensus.replica import JOIN, Replica, SwarmEvent
from uav_coverage_core.consensus.world_codec import decode_world, encode_world
from uav_coverage_core.planners.base import decide_one
from uav_coverage_core.planners.registry import make_planner
from uav_coverage_core.scenario.model import DynamicObstacles, Event, Scenario, UavSpec
from uav_coverage_core.world.msg_codec import snapshot_from_states, snapshot_roundtrip
from uav_coverage_core.world.world import World


def _scenario(n=4, dynamic=True, events=()):
    dyn = DynamicObstacles(count=3, move_prob=0.5, appear_rate=0.002, lifetime=4) if dynamic \
        else DynamicObstacles()
    return Scenario("c", 7, 16, 14, tuple(UavSpec(i, 2, (1 + 3 * i, 1)) for i in range(n)),
                    threshold=0.95, max_steps=60, dynamic=dyn, events=tuple(events))


def _decide(planner, replica, uid, claimed):
    snap = snapshot_from_states(replica.decision_view("strict"))
    return decide_one(planner, snap, uid, claimed).cell


def _round(replicas, planner, lost=lambda sender, receiver: False):
    """One round among ``replicas`` (one per UAV, plus observers with own None): each UAV
    decides on its own replica in order, its intent goes to every replica but those
    ``lost`` says; deadlines expire the rest. Returns the Closed of each replica."""
    for r in replicas:
        if r.round is None and r.syncing is None:
            r.begin()
    deciders = [r for r in replicas if r.awaits_own]
    claimed = {}
    for r in sorted(deciders, key=lambda r: r.round.order.index(r.own)):
        cell = _decide(planner, r, r.own, {u: c for u, c in claimed.items()})
        claimed[r.own] = cell
        for q in replicas:
            if q is r or not lost(r.own, q.own):
                q.offer(r.own, r.world.step, cell, 0, r.fp)
    out = []
    for q in replicas:
        if q.round is None:
            out.append(None)
            continue
        if not q.round.complete:
            q.expire()
        conflicts, closed = q.close_phase()
        assert not conflicts
        out.append(closed)
    return out


def test_replicas_fly_the_headless_mission_and_agree():
    sc = _scenario()
    planner = make_planner("greedy")
    planner.reset(sc.seed)
    world = World(sc)
    replicas = [Replica(World(sc), i) for i in range(4)] + [Replica(World(sc), None)]
    while not world.done:
        snap = snapshot_roundtrip(world.snapshot())
        claimed = {}
        for uid in snap.order:
            claimed[uid] = decide_one(planner, snap, uid, claimed).cell
        world.apply(claimed)
        closed = _round(replicas, planner)
        assert all(c.applied and c.disagreements == 0 for c in closed)
        fps = {r.fingerprint() for r in replicas}
        assert fps == {world_fingerprint(world, ((), 0))}
    assert all(r.world.done for r in replicas)
    assert all(r.world.positions() == world.positions() for r in replicas)


def test_the_state_codec_round_trips_every_field():
    sc = _scenario(events=(Event(3, fail=1), Event(5, join=UavSpec(9, 1, None))))
    w = World(sc)
    planner = make_planner("greedy")
    for _ in range(6):
        snap = snapshot_roundtrip(w.snapshot())
        w.apply({u: decide_one(planner, snap, u, {}).cell for u in snap.order[:1]})
    blob = encode_world(w, {"absent": [2]})
    copy, extra = decode_world(sc, blob)
    assert extra == {"absent": [2]}
    assert world_fingerprint(copy) == world_fingerprint(w)
    assert np.array_equal(copy.obstacles, w.obstacles)
    for _ in range(8):     # the generators too: the next steps come out alike
        w.apply({})
        copy.apply({})
        assert world_fingerprint(copy) == world_fingerprint(w)
    with pytest.raises(ValueError):
        decode_world(dataclasses.replace(sc, seed=8), blob)
    with pytest.raises(ValueError):
        decode_world(sc, b"not a state")


def test_a_replica_made_to_disagree_resyncs_from_a_peer():
    sc = _scenario(dynamic=False)
    planner = make_planner("greedy")
    replicas = [Replica(World(sc), i) for i in range(4)]
    _round(replicas, planner)
    # round 1: UAV 2's intent never reaches replica 3, which closes it without (UAV 2 stays)
    closed = _round(replicas, planner, lost=lambda s, r: s == 2 and r == 3)
    assert closed[3].missing == (2,) and not closed[0].missing
    assert replicas[3].fingerprint() != replicas[0].fingerprint()
    # round 2: the intents carry the fingerprints; replica 3 is the one out, and asks UAV 0
    closed = _round(replicas, planner)
    assert closed[3].need_sync == 0 and closed[3].disagreements == 1
    assert [c.disagreements for c in closed[:3]] == [1, 1, 1] and closed[0].applied
    replicas[3].adopt(replicas[0].state_bytes())
    assert replicas[3].resyncs == 1
    closed = _round(replicas, planner)
    assert all(c.applied and c.disagreements == 0 for c in closed)
    assert len({r.fingerprint() for r in replicas}) == 1


def test_a_drone_that_hears_nobody_holds_and_rejoins_from_the_swarm():
    sc = _scenario(dynamic=False)
    planner = make_planner("greedy")
    replicas = [Replica(World(sc), i) for i in range(4)]
    _round(replicas, planner)
    cut = {"on": True}
    lost = lambda s, r: cut["on"] and (s == 1) != (r == 1)   # noqa: E731  UAV 1 cut off
    cell = replicas[1].world.uavs[1].cell
    for k in range(3):
        closed = _round(replicas, planner, lost)
        assert closed[1].held and replicas[1].world.step == 1    # holds, never advances blind
        assert all(c.applied for i, c in enumerate(closed) if i != 1)   # the others fly on
    assert replicas[0].absent == {1} and replicas[0].world.uavs[1].cell == cell
    cut["on"] = False
    _round(replicas, planner)      # UAV 1 hears the swarm ahead of it: takes its state
    peer = replicas[1].ahead()
    assert peer == 0
    replicas[1].adopt(replicas[0].state_bytes())
    ret = replicas[1].return_event()
    assert ret is not None and ret.step == replicas[0].world.step + 4
    for r in replicas:
        r.add_event(ret)
    for _ in range(5):
        closed = _round(replicas, planner)
        assert all(c.applied for c in closed)
    assert all(not r.absent for r in replicas)
    assert len({r.fingerprint() for r in replicas}) == 1
    assert replicas[0].world.uavs[1].cell != cell or replicas[0].world.uavs[1].path[-1] == cell


def test_events_apply_at_their_step_everywhere():
    sc = _scenario(n=3, dynamic=False)
    planner = make_planner("greedy")
    replicas = [Replica(World(sc), i) for i in range(3)] + [Replica(World(sc), None)]
    _round(replicas, planner)
    for r in replicas:
        r.add_event(SwarmEvent(3, JOIN, 7, 1, (10, 10)))
    _round(replicas, planner)
    assert all(7 not in r.world.uavs for r in replicas)
    _round(replicas, planner)
    _round(replicas, planner)   # step 3 opens with UAV 7 in; it has no node: missing
    assert all({"step": 3, "join": 7, "cell": [10, 10]} in r.world.events_log for r in replicas)
    assert all(r.absent == {7} for r in replicas)
    assert len({r.fingerprint() for r in replicas}) == 1


def _flown(scenario, steps):
    """The world after ``steps`` greedy steps, and a copy of it at every step."""
    world, planner, copies = World(scenario), make_planner("greedy"), []
    for _ in range(steps):
        copies.append(decode_world(scenario, encode_world(world))[0])
        snap = world.snapshot()
        claimed, moves = {}, {}
        for uid in snap.order:
            moves[uid] = claimed[uid] = decide_one(planner, snap, uid, dict(claimed)).cell
        world.apply(moves)
    return world, copies


def test_the_steps_skipped_by_a_resync_are_rebuilt_from_the_adopted_paths():
    from uav_coverage_core.consensus.replay import replay
    sc = _scenario(events=(Event(5, join=UavSpec(9, 1, (8, 12))),))
    target, copies = _flown(sc, 14)
    start = copies[3]
    before = world_fingerprint(start)
    got = replay(start, target, lambda w: (w.step, w.positions(), world_fingerprint(w)))
    assert world_fingerprint(start) == before            # the replica's own world untouched
    assert [s for s, _, _ in got] == list(range(4, 14))
    assert [(p, f) for _, p, f in got] == [(c.positions(), world_fingerprint(c))
                                           for c in copies[4:14]]
    assert 9 in got[-1][1]                               # the UAV that joined in the gap
    assert replay(copies[13], target, lambda w: w.step) == []    # one step: nothing between


def test_nothing_is_rebuilt_from_a_world_that_had_diverged():
    from uav_coverage_core.consensus.replay import replay
    sc = _scenario(dynamic=False)
    target, copies = _flown(sc, 10)
    wrong = copies[4]
    u = wrong.uavs[0]
    wrong.apply({0: (u.cell[0], u.cell[1] + 1)})        # not the move the swarm made
    assert replay(wrong, target, lambda w: w.step) is None
    assert replay(target, copies[4], lambda w: w.step) is None   # not a later state
    # a world whose dynamic obstacles differ (same paths): the fingerprint says no
    sc2 = _scenario()
    target2, copies2 = _flown(sc2, 8)
    other = copies2[2]
    other.dynamic.rng = np.random.default_rng(12345)
    assert replay(other, target2, lambda w: w.step) is None
