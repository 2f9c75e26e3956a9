"""Mission bags without ROS: write, read back from disk, training rows, truncated-MCAP recovery."""
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

from uav_coverage_core.bags import (MissionBagWriter, find_bags, iter_decisions,
                                    mission_typestore, needs_recovery, read_mission,
                                    recover_all, recover_bag, scan_mcap)
from uav_coverage_core.bags import typestore as ts
from uav_coverage_core.planners import GreedyPlanner
from uav_coverage_core.planners.base import ActionValues, blocked_cells, choose
from uav_coverage_tools.runner.collect import EpisodeRecorder, TimedPlanner
from uav_coverage_tools.runner.headless import run_mission
from uav_coverage_core.scenario.model import DynamicObstacles, Event, Scenario, UavSpec
from uav_coverage_core.world.msg_codec import snapshot_from_states, snapshot_roundtrip
from uav_coverage_core.world.world import World

SRC = Path(__file__).resolve().parents[1] / "src"


def scenario(**kw):
    base = dict(name="bags", seed=5, width=12, height=10,
                uavs=(UavSpec(0, 1, (0, 0)), UavSpec(1, 2), UavSpec(2, 1)),
                static_obstacles=((5, 5), (5, 6)),
                dynamic=DynamicObstacles(count=2, move_prob=0.4, appear_rate=0.0, lifetime=4),
                events=(Event(3, fail=2), Event(5, join=UavSpec(3, 1, (11, 9)))), max_steps=80)
    base.update(kw)
    return Scenario(**base)


def assert_snapshots_equal(a, b):
    assert (a.step, a.width, a.height, a.threshold) == (b.step, b.width, b.height, b.threshold)
    assert np.array_equal(a.obstacles, b.obstacles) and np.array_equal(a.covered, b.covered)
    assert a.agents == b.agents
    assert a.coverage_history == b.coverage_history


def write_steps(path, steps=8, **writer_kw):
    """Fly a few greedy steps by hand and write them; returns what was written, in order."""
    world = World(scenario())
    planner = GreedyPlanner()
    written = []
    with MissionBagWriter(path, **writer_kw) as bag:
        for _ in range(steps):
            snap = snapshot_roundtrip(world.snapshot())
            dead = [{"id": u.id, "x": u.cell[0], "y": u.cell[1], "radius": u.radius,
                     "alive": False, "path": [c[1] * world.width + c[0] for c in u.path]}
                    for u in world.uavs.values() if not u.alive]
            bag.write_states(snap, dead=dead)
            bag.write_status(world.step, world.coverage_history[-1], world.threshold,
                             alive=world.alive_ids(), rejected=[1] if world.step == 2 else [],
                             round_time_ms=1.5)
            claimed, intents = {}, []
            for k, uid in enumerate(snap.order):
                v = planner.score(snap, uid, claimed)
                # reasons with unicode, quotes and an empty one survive the round trip
                reasons = tuple(f"{r} «é» \"q\"" if i % 3 else "" for i, r in enumerate(v.reasons))
                v = ActionValues(uid, v.cells, v.scores, reasons, "greedy")
                cell = choose(v, blocked_cells(snap, uid, claimed), snap.agent(uid).cell)
                bag.write_intent(snap.step, v, cell, attempt=0, decision_time_ms=0.25 * k)
                intents.append((uid, cell, v))
                claimed[uid] = cell
            written.append((snap, intents))
            world.apply({uid: c for uid, c, _ in intents})
        counts = dict(bag.counts)
    return written, counts


def test_bag_round_trips_through_rosbags_anyreader(tmp_path):
    bag = tmp_path / "mission"
    written, counts = write_steps(bag, custom_data={"episode": "7"})
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["custom_data"] == {"episode": "7"}
    for t in meta["topics_with_message_count"]:
        assert t["topic_metadata"]["offered_qos_profiles"], t   # QoS filled, not empty
        assert t["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
    n_intents = sum(len(i) for _, i in written)
    assert counts == {"/swarm/state": 8, "/swarm/intents": n_intents, "/swarm/status": 8}

    states, intents, statuses, stamps = [], [], [], []
    with AnyReader([bag]) as reader:     # definitions from the bag only, no typestore given
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            stamps.append(t)
            assert msg.header.frame_id == "map"
            assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == t
            {"/swarm/state": states, "/swarm/intents": intents,
             "/swarm/status": statuses}[conn.topic].append(msg)
    assert all(b > a for a, b in zip(stamps, stamps[1:]))   # strictly increasing
    assert len(states) == 8 and len(intents) == n_intents
    flat = [(snap.step, uid, cell, v) for snap, its in written for uid, cell, v in its]
    for (snap, _), msg in zip(written, states):
        assert_snapshots_equal(snapshot_from_states(msg), snap)
    # the failed UAV stays in the message, not alive, with its whole path
    dead = [a for a in states[-1].agents if not a.alive]
    assert [a.id for a in dead] == [2] and len(dead[0].path) == 4
    for k, ((step, uid, cell, v), msg) in enumerate(zip(flat, intents)):
        assert (msg.step, msg.uav_id, (msg.x, msg.y), msg.attempt, msg.source) == \
            (step, uid, cell, 0, "greedy")
        assert [(a.x, a.y) for a in msg.values] == list(v.cells)
        assert np.array_equal(np.float32([a.score for a in msg.values]), np.float32(v.scores))
        assert tuple(a.reason for a in msg.values) == v.reasons
    assert [s.step for s in statuses] == list(range(8))
    assert list(statuses[2].rejected) == [1] and statuses[2].round_time_ms == pytest.approx(1.5)
    assert list(statuses[0].alive) == [0, 1, 2] and statuses[0].steps_to_threshold == -1

    # the project's reader gives the same
    rec = read_mission(bag)
    assert rec.custom_data == {"episode": "7"} and not rec.recovered
    assert [s.step for s in rec.steps] == list(range(8))
    for (snap, its), step in zip(written, rec.steps):
        assert_snapshots_equal(step.snapshot, snap)
        assert [(i.uav_id, i.cell) for i in step.intents] == [(u, c) for u, c, _ in its]
        for i, (_, _, v) in zip(step.intents, its):
            assert i.values.cells == v.cells and i.values.reasons == v.reasons
            assert np.array_equal(np.float32(i.values.scores), np.float32(v.scores))


def test_sqlite3_and_mcap_bags_read_the_same(tmp_path):
    a, _ = write_steps(tmp_path / "m", steps=3)
    write_steps(tmp_path / "s", steps=3, storage="sqlite3")
    ra, rb = read_mission(tmp_path / "m"), read_mission(tmp_path / "s")
    assert ra.counts == rb.counts and len(ra.steps) == 3
    for x, y, (snap, _) in zip(ra.steps, rb.steps, a):
        assert_snapshots_equal(x.snapshot, y.snapshot)
        assert_snapshots_equal(x.snapshot, snap)
        assert [(i.uav_id, i.cell, i.values) for i in x.intents] == \
            [(i.uav_id, i.cell, i.values) for i in y.intents]


def test_decision_rows_rebuild_the_chain(tmp_path):
    """Rows from a recorded mission: claims are the earlier UAVs' chosen cells, and the
    greedy planner given the row's snapshot and claims scores and chooses exactly the same."""
    bag = tmp_path / "ep"
    timer = TimedPlanner(GreedyPlanner())
    with MissionBagWriter(bag) as w:
        rec = EpisodeRecorder(w, timer)
        result = run_mission(scenario(), timer, on_decide=rec.on_decide)
        rec.finish(result.world)
    record = read_mission(bag)
    rows = list(iter_decisions(record))
    assert len(rows) == sum(len(r.intents) for r in result.records) == record.decisions
    assert record.rows == sum(len(r.values.cells) for r in rows) == rec.rows
    assert record.final_status.done and record.steps[-1].snapshot.agents == ()
    replay = GreedyPlanner()
    by_step = {r.step: r for r in result.records}
    for snap, uid, claimed, values, chosen in rows:
        order = snap.order
        earlier = order[:order.index(uid)]
        assert list(claimed) == list(earlier)
        assert claimed == {u: by_step[snap.step].intents[u] for u in earlier}
        assert chosen == by_step[snap.step].intents[uid]
        assert values.cells == tuple(snap.actions(uid))
        again = replay.score(snap, uid, claimed)
        assert np.array_equal(np.float32(again.scores), np.float32(values.scores))
        assert choose(again, blocked_cells(snap, uid, claimed), snap.agent(uid).cell) == chosen
    final_rows = list(iter_decisions(record, attempts="final"))
    assert [(r.uav_id, r.chosen) for r in final_rows] == [(r.uav_id, r.chosen) for r in rows]
    with pytest.raises(ValueError, match="attempts"):
        list(iter_decisions(record, attempts="last"))


def _all_messages(bag):
    with AnyReader([bag]) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


def test_truncated_mcap_is_recovered(tmp_path):
    bag = tmp_path / "cut"
    write_steps(bag, steps=40, chunk_size=4096)
    original = _all_messages(bag)
    mcap = bag / "cut.mcap"
    data = mcap.read_bytes()
    (bag / "metadata.yaml").unlink()
    mcap.write_bytes(data[: int(len(data) * 0.7)])     # a kill mid-write: 70% of the file
    assert needs_recovery(bag)
    scan = scan_mcap(mcap)
    assert not scan.complete and scan.error
    # read straight from the cut file, before any repair
    direct = read_mission(bag)
    assert direct.recovered and direct.steps
    report = recover_bag(bag)
    assert not needs_recovery(bag) and (bag / "cut.mcap.truncated").exists()
    got = _all_messages(bag)
    assert got == original[:len(got)]                  # an exact prefix: nothing altered
    assert report.messages == len(got) >= 0.6 * len(original)
    assert len(original) - len(got) < 60               # lost: about one 4 KiB chunk's worth
    rec = read_mission(bag)
    assert [s.step for s in rec.steps] == [s.step for s in direct.steps]
    assert "recovered" in report.line()
    with pytest.raises(ValueError, match="complete bag"):
        recover_bag(bag)


KILLED_WRITER = textwrap.dedent("""
    import os, signal, sys
    from uav_coverage_core.bags import MissionBagWriter
    from uav_coverage_core.planners.base import ActionValues
    bag = MissionBagWriter(sys.argv[1], chunk_size=8192)
    cells = tuple((x, 0) for x in range(9))
    for i in range(3000):
        v = ActionValues(0, cells, tuple(float(i % 100) for _ in cells), ("r",) * 9, "t")
        bag.write_intent(i, v, (0, 0))
    os.kill(os.getpid(), signal.SIGKILL)
""")


def test_sigkilled_writer_loses_at_most_one_chunk(tmp_path):
    bag = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=str(SRC / "uav_coverage_core") + os.pathsep
               + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(bag)], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == -9, proc.stderr
    assert not (bag / "metadata.yaml").exists()
    [report] = recover_all(tmp_path)
    assert report.per_topic["/swarm/intents"] == report.messages
    assert not report.complete and report.error
    assert 3000 - 60 <= report.messages <= 3000        # 8 KiB chunks of ~0.25 KiB intents
    steps = [i.step for i in read_mission(bag).orphans]
    assert steps == list(range(report.messages))       # intents only: no state, all orphans


def test_several_bags_in_a_folder_merge_into_one_mission(tmp_path):
    whole = tmp_path / "whole"
    written, _ = write_steps(whole, steps=6)
    msgs = _all_messages(whole)
    store = mission_typestore()
    # split into two parts that overlap by a step (a recovered part and its continuation)
    cut = next(k for k, (topic, _, raw) in enumerate(msgs) if topic == "/swarm/state"
               and store.deserialize_cdr(raw, ts.STATES_TYPE).step == 3)
    end_of_3 = next(k for k, (topic, _, raw) in enumerate(msgs) if topic == "/swarm/state"
                    and store.deserialize_cdr(raw, ts.STATES_TYPE).step == 4)
    types = dict(ts.MISSION_TOPICS)
    for name, part in (("a", msgs[:end_of_3]), ("b", msgs[cut:])):
        with MissionBagWriter(tmp_path / "parts" / name) as w:
            for topic, t, raw in part:
                w.write(topic, types[topic], raw, t)
    assert [p.name for p in find_bags(tmp_path / "parts")] == ["a", "b"]
    merged = read_mission(tmp_path / "parts")
    ref = read_mission(whole)
    assert [s.step for s in merged.steps] == list(range(6))
    assert merged.counts == ref.counts
    for a, b in zip(merged.steps, ref.steps):
        assert_snapshots_equal(a.snapshot, b.snapshot)
        assert [(i.uav_id, i.cell, i.attempt) for i in a.intents] == \
            [(i.uav_id, i.cell, i.attempt) for i in b.intents]


def test_writer_generic_api_and_errors(tmp_path):
    store = mission_typestore()
    T = store.types
    path = tmp_path / "g"
    with MissionBagWriter(path, connections=[("/x/status", ts.STATUS_TYPE)],
                          storage="sqlite3") as w:
        hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=5),
                                       frame_id="map")
        msg = T[ts.STATUS_TYPE](header=hdr, step=4, coverage=0.5, threshold=0.9, reached=False,
                                done=False, steps_to_threshold=-1,
                                alive=np.array([1], np.uint32), missing=np.array([], np.uint32),
                                rejected=np.array([], np.uint32), round_time_ms=2.0,
                                plan_disagreements=0, coordination="ground",
                                state_disagreements=0, resyncs=0, disagreement_rounds=0)
        w.write("/x/status", None, msg, 1_000_000_005)               # a rosbags object
        w.write("/y/status", ts.STATUS_TYPE, store.serialize_cdr(msg, ts.STATUS_TYPE))  # bytes
        with pytest.raises(ValueError, match="not open"):
            w.write("/z", None, b"\x00")
        with pytest.raises(ValueError, match="is open with type"):
            w.write("/x/status", ts.INTENT_TYPE, b"\x00")
        with pytest.raises(TypeError, match="CDR bytes"):
            w.write("/x/status", None, {"step": 1})
        with pytest.raises(ValueError, match="unknown to the bag"):
            w.add_connection("/q", "nope_msgs/msg/Nope")
        with pytest.raises(ValueError, match="finite"):
            w.write_intent(0, ActionValues(0, ((0, 0),), (float("nan"),), ("",), "x"), (0, 0))
    w.close()  # twice is fine
    with AnyReader([path]) as reader:
        got = [(c.topic, reader.deserialize(raw, c.msgtype).step) for c, _, raw in reader.messages()]
    assert got == [("/x/status", 4), ("/y/status", 4)]
    with pytest.raises(FileExistsError, match="exists already"):
        MissionBagWriter(path)
    # a quiet topic: the timer's tick puts an old chunk on disk, a young one stays in memory
    slow = MissionBagWriter(tmp_path / "slow", flush_s=0.2)
    v = ActionValues(0, ((0, 0),), (50.0,), ("",), "x")
    slow.write_intent(0, v, (0, 0))
    slow.tick()
    assert scan_mcap(tmp_path / "slow" / "slow.mcap").messages == []
    time.sleep(0.25)
    slow.tick()
    slow.write_intent(1, v, (0, 0))
    assert [m[1] > 0 for m in scan_mcap(tmp_path / "slow" / "slow.mcap").messages] == [True]
    slow.close()
    assert len(read_mission(tmp_path / "slow").orphans) == 2
    with pytest.raises(ValueError, match="storage"):
        MissionBagWriter(tmp_path / "s", storage="rosbag1")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        find_bags(tmp_path / "none")


def test_typestore_lookup(tmp_path, monkeypatch):
    share = tmp_path / "prefix" / "share" / "uav_coverage_msgs" / "msg"
    shutil.copytree(SRC / "uav_coverage_msgs" / "msg", share)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "prefix"))
    assert share in ts.candidate_msg_dirs()
    assert ts.find_msg_dir() == SRC / "uav_coverage_msgs" / "msg"     # a checkout first
    monkeypatch.setattr(ts, "_source_tree_dir", lambda package: tmp_path / "nowhere")
    assert ts.find_msg_dir() == share                                 # then the install
    store = mission_typestore(msg_dir=share)
    assert ts.INTENT_TYPE in store.fielddefs and "std_msgs/msg/Header" in store.fielddefs
    monkeypatch.setenv("AMENT_PREFIX_PATH", "")
    with pytest.raises(FileNotFoundError, match="msg_dir="):
        ts.find_msg_dir()
    with pytest.raises(FileNotFoundError, match="no .msg files"):
        ts.types_from_msg_dir(tmp_path)


def test_values_come_from_the_values_topic_when_the_chain_carries_none(tmp_path):
    """A live swarm's chain intents carry no values (radio); the recorder's
    ``/swarm/intent_values`` copy gives them. A UAV without values still claims its cell."""
    from uav_coverage_core.topics import INTENT_VALUES_TOPIC

    world = World(scenario(events=()))
    planner = GreedyPlanner()
    snap = snapshot_roundtrip(world.snapshot())
    with MissionBagWriter(tmp_path / "split") as bag:
        bag.write_states(snap)
        claimed = {}
        for uid in snap.order:
            v = planner.score(snap, uid, claimed)
            cell = choose(v, blocked_cells(snap, uid, claimed), snap.agent(uid).cell)
            bag.write_intent(snap.step, ActionValues(uid, (), (), (), "greedy"), cell,
                             plan_fingerprint=77)
            if uid != snap.order[1]:          # UAV 1's node did not publish its values
                bag.write_intent(snap.step, v, cell, topic=INTENT_VALUES_TOPIC)
            claimed[uid] = cell
    record = read_mission(tmp_path / "split")
    assert record.counts[INTENT_VALUES_TOPIC] == len(snap.order) - 1
    rows = list(iter_decisions(record))
    assert [r.uav_id for r in rows] == [u for u in snap.order if u != snap.order[1]]
    last = rows[-1]
    assert last.claimed == {u: claimed[u] for u in snap.order[:-1]}
    np.testing.assert_allclose(last.values.scores,
                               planner.score(snap, last.uav_id, last.claimed).scores, rtol=1e-6)
