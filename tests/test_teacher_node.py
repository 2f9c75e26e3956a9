"""The live teacher: headless (``uav-coverage run --policy llm|expert``) and as the ROS teacher
node in the intent chain, recording the mission into a bag; real processes on isolated ROS
domains, started as ``ros2 run`` would; the real google-genai SDK against the tests' own
``generateContent`` server. Also the corrective re-query the node sends after a rejection."""
from __future__ import annotations

import json
import signal
import time
from types import SimpleNamespace

import pytest

from teacher_mission import (Mission, check_steps, fly_taught, ros_domain, scenario_file, stop,
                             wait_for)
from test_teacher_servers import Error, FakeLLMServer, Reply
from uav_coverage_core.bags import read_mission, scan_mcap
from uav_coverage_tools.cli.main import main
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.msg_codec import states_fields
from uav_coverage_core.world.world import World

SECRET = "AIzaSy-teacher-node-s3cr3t-4e1c9b77"


# ------------------------------------------------------------------------------ headless
def run_cli(*args) -> int:
    return main(["run", *map(str, args), "--quiet"])


def test_headless_llm_expert_flies_like_expert_and_records(tmp_path, capsys):
    sc = scenario_file(tmp_path)
    assert run_cli("--scenario", sc, "--policy", "expert", "--out", tmp_path / "e") == 0
    assert run_cli("--scenario", sc, "--policy", "llm", "--llm-backend", "expert",
                   "--out", tmp_path / "t") == 0
    out = capsys.readouterr().out
    e = json.loads((tmp_path / "e" / "summary.json").read_text())
    t = json.loads((tmp_path / "t" / "summary.json").read_text())
    for d, folder in ((e, "e"), (t, "t")):
        assert d["reached"] and sum(d["violations"].values()) == 0
        assert (tmp_path / folder / "paths.png").stat().st_size > 1000
    assert (e["policy"], t["policy"]) == ("expert", "llm")
    # the expert answering the teacher's prompts through the parser picks the same moves
    assert t["trajectories"] == e["trajectories"] and t["steps"] == e["steps"]
    decisions = 3 * t["steps_run"]
    assert t["teacher"]["calls"] == t["teacher"]["decisions"] == decisions
    assert t["teacher"]["dollars"] == 0 and t["teacher"]["fallbacks"] == 0
    assert "teacher expert (expert): " + f"{decisions} calls" in out
    lines = (tmp_path / "t" / "teacher_traces.jsonl").read_text().splitlines()
    traces = [json.loads(x) for x in lines]
    assert len(traces) == decisions and {x["source"] for x in traces} == {"expert"}
    rec = read_mission(tmp_path / "t" / "bag")
    assert rec.counts["/swarm/state"] == t["steps_run"] + 1 and rec.decisions == decisions
    assert all(i.values.reasons and all(i.values.reasons) for s in rec.steps
               for i in s.intents)
    assert "teacher" not in e and not (tmp_path / "e" / "bag").exists()


def test_headless_gemini_without_key_is_one_clear_error(tmp_path, capsys, monkeypatch):
    for k in ("GEMINI_API_KEY", "GOOGLE_API_KEY"):
        monkeypatch.delenv(k, raising=False)
    rc = run_cli("--scenario", scenario_file(tmp_path), "--policy", "llm", "--llm-backend",
                 "gemini", "--out", tmp_path / "g")
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "GEMINI_API_KEY" in err[0] and "GOOGLE_API_KEY" in err[0]
    assert not (tmp_path / "g" / "summary.json").exists()
    assert run_cli("--scenario", scenario_file(tmp_path), "--policy", "greedy",
                   "--llm-backend", "expert", "--out", tmp_path / "x") == 2
    assert "--policy llm only" in capsys.readouterr().err


def test_headless_gemini_costs_and_a_cached_rerun_is_free(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("GEMINI_API_KEY", SECRET)
    monkeypatch.delenv("GOOGLE_API_KEY", raising=False)
    sc = scenario_file(tmp_path, "tiny", 8, 8, 0.9, ((0, 1, (0, 0)), (1, 1, (7, 7))))
    with FakeLLMServer("gemini") as server:
        args = ("--scenario", sc, "--policy", "llm", "--llm-backend", "gemini",
                "--llm-base-url", server.url, "--llm-cache", tmp_path / "cache")
        assert run_cli(*args, "--out", tmp_path / "a") == 0
        first = len(server.requests)
        assert run_cli(*args, "--out", tmp_path / "b") == 0
        assert len(server.requests) == first        # every answer came from the cache
    a = json.loads((tmp_path / "a" / "summary.json").read_text())["teacher"]
    b = json.loads((tmp_path / "b" / "summary.json").read_text())["teacher"]
    assert a["calls"] == first and a["cache_hits"] == 0 and a["fallbacks"] == 0
    assert (a["input_tokens"], a["output_tokens"]) == (1000 * first, 200 * first)
    assert a["dollars"] == pytest.approx(first * (1000 * 0.30 + 200 * 2.50) / 1e6)
    assert b["cache_hits"] == b["calls"] == first and b["dollars"] == 0
    assert all(r["key"] == SECRET for r in server.requests)
    for folder in (tmp_path / "a", tmp_path / "b", tmp_path / "cache"):
        for f in folder.rglob("*"):
            assert not f.is_file() or SECRET.encode() not in f.read_bytes(), f
    assert SECRET not in capsys.readouterr().out


# ------------------------------------------------------------------ the corrective re-query
def test_a_rejection_is_asked_again_naming_the_conflict(monkeypatch):
    from uav_coverage_core.planners.chain import IntentChain
    from uav_coverage_core.teacher.correction import CorrectingPlanner, conflict_of
    from uav_coverage_core.teacher.factory import make_teacher

    monkeypatch.setenv("GEMINI_API_KEY", SECRET)
    world = World(Scenario("rej", 1, 10, 8, (UavSpec(0, 1, (2, 2)), UavSpec(1, 1, (4, 2)))))
    f = states_fields(world.snapshot())
    msg = SimpleNamespace(**{**f, "agents": [SimpleNamespace(**a) for a in f["agents"]]})
    with FakeLLMServer("gemini") as server:
        teacher = make_teacher("gemini", base_url=server.url, timeout_s=2.0, attempts=2)
        planner = CorrectingPlanner(teacher)
        chain = IntentChain(1, planner, deadline_s=0.5)
        assert chain.on_state(msg) is None                         # waits for UAV 0
        first = chain.on_intent(0, 0, (3, 3), 0)
        assert first is not None and first.decision.cell != (3, 3)
        rejection = SimpleNamespace(reason=1, x=first.decision.cell[0],
                                    y=first.decision.cell[1], other_uav_id=0,
                                    detail="held or claimed by UAV 0")
        planner.conflict = conflict_of(rejection)
        again = chain.on_rejection(0, 0, [first.decision.cell, (3, 3)])
        prompt = server.requests[-1]["body"]["contents"][0]["parts"][0]["text"]
    assert again.attempt == 1 and again.decision.cell not in (first.decision.cell, (3, 3))
    cell = f"[{first.decision.cell[0]},{first.decision.cell[1]}]"
    assert f"Your move to {cell} collides with UAV 0" in prompt
    assert teacher.traces[-1].corrective and not teacher.traces[0].corrective
    assert planner.conflict is None and len(server.requests) == 2


def test_a_cut_bag_is_recovered_unless_its_writer_holds_the_lock(tmp_path):
    from llm_teacher_node.recording import _try_lock, lock_path, recover_cut_bags
    from uav_coverage_core.bags import MissionBagWriter

    snap = World(Scenario("cut", 1, 8, 6, (UavSpec(0, 1, (1, 1)),))).snapshot()
    bag = tmp_path / "teacher_a"
    lock = _try_lock(lock_path(bag))
    writer = MissionBagWriter(bag, chunk_size=1)      # every message its own chunk
    for _ in range(5):
        writer.write_states(snap)
    writer.flush()                                    # "killed": never closed
    lines = []
    assert recover_cut_bags(tmp_path, lines.append) == [] and "running node" in lines[0]
    lock.close()                                      # the writer is gone
    (report,) = recover_cut_bags(tmp_path, lines.append)
    assert report.per_topic == {"/swarm/state": 5} and (bag / "metadata.yaml").is_file()
    assert not lock_path(bag).exists() and read_mission(bag).counts["/swarm/state"] == 1


# ----------------------------------------------------------------------------- over ROS
@pytest.fixture
def mission(tmp_path):
    with ros_domain() as domain:
        m = Mission(tmp_path, domain)
        try:
            yield m
        finally:
            m.stop()


def test_teacher_node_flies_a_mission_and_records_every_step(mission, tmp_path):
    bags = tmp_path / "bags"
    teacher = mission.teacher("teacher", backend="expert", bag_dir=str(bags))
    sim = mission.sim(scenario_file(tmp_path))
    assert sim.popen.wait(timeout=60) == 0, sim.tail()
    st = mission.status()
    assert st["done"] and st["reached"] and st["missing"] == [] and st["rejected"] == []
    assert stop(teacher) == 0                        # SIGINT: the bag is closed
    log = teacher.log.read_text()
    assert "bag closed" in log and "the mission is over" in log
    (bag,) = [d for d in bags.iterdir() if d.is_dir()]
    assert (bag / "metadata.yaml").is_file()
    rec = read_mission(bags)
    assert not rec.recovered and [s.step for s in rec.steps] == list(range(st["step"] + 1))
    assert rec.final_status.done and rec.final_status.steps_to_threshold == st["steps_to_threshold"]
    check_steps(rec, 3, "expert")
    assert rec.decisions == 3 * st["step"]
    traces = (bag / "teacher_traces.jsonl").read_text().splitlines()
    assert len(traces) == rec.decisions
    costs = json.loads(rec.custom_data["teacher_costs"])
    assert costs["decisions"] == rec.decisions and costs["dollars"] == 0


def test_a_killed_teacher_recovers_its_bag_and_continues(mission, tmp_path):
    bags = tmp_path / "bags"
    first = mission.teacher("teacher1", backend="expert", bag_dir=str(bags), flush_s=0.3)
    sc = scenario_file(tmp_path, "kill", 16, 14, 0.95, ((0, 1, (0, 0)), (1, 1, (15, 13)),
                                                        (2, 1, (8, 7))))
    sim = mission.sim(sc, step_period_s=0.1, intent_deadline_s=0.3)
    wait_for(lambda: (mission.status() or {}).get("step", 0) >= 15, 60, "step 15")
    killed_ns = time.time_ns()
    stop(first, signal.SIGKILL)
    at_kill = mission.status()["step"]
    (cut,) = [d for d in bags.iterdir() if d.is_dir()]
    assert not (cut / "metadata.yaml").exists()
    second = mission.teacher("teacher2", backend="expert", bag_dir=str(bags))
    assert sim.popen.wait(timeout=90) == 0, sim.tail()
    assert stop(second, signal.SIGTERM) == 0         # SIGTERM closes the bag too
    st = mission.status()
    assert st["done"] and st["reached"]
    log = second.log.read_text()
    assert "recovered " in log and str(cut) in log
    truncated = list(cut.glob("*.mcap.truncated"))
    assert len(truncated) == 1 and (cut / "metadata.yaml").is_file()
    kept = read_mission(cut)
    n_kept = sum(kept.counts.values())
    assert n_kept == len(scan_mcap(truncated[0]).messages)
    # states published before the kill: steps 0..at_kill; a flush every 0.3 s at one step
    # per 0.1 s loses at most the last few
    # published before the kill: states and statuses of steps 0..at_kill, 3 intents a step;
    # a chunk is written out every 0.3 s (about 3 steps): only the last moments are lost
    lost_s = (killed_ns - max(i.t_ns for s in kept.steps for i in s.intents)) / 1e9
    assert lost_s < 1.5 and kept.counts["/swarm/state"] >= at_kill + 1 - 7
    assert n_kept >= 0.6 * 5 * (at_kill + 1)
    check_steps(kept, 3, "expert", partial_ends=True)
    new = [d for d in bags.iterdir() if d.is_dir() and d != cut]
    assert len(new) == 1 and (new[0] / "metadata.yaml").is_file()
    cont = read_mission(new[0])
    assert cont.steps[0].step > kept.steps[-1].step and cont.steps[-1].step == st["step"]
    assert cont.final_status.done and cont.final_status.reached
    check_steps(cont, 3, "expert", partial_ends=True)
    whole = read_mission(bags)
    assert whole.recovered is False and whole.steps[-1].step == st["step"]
    assert len(whole.steps) == len(kept.steps) + len(cont.steps)
    print(f"kill at step {at_kill}: kept {n_kept} messages {kept.counts}, the last "
          f"{lost_s:.2f} s before the kill lost; continued over {len(cont.steps)} steps")


def test_teacher_node_over_gemini_keeps_the_key_secret(tmp_path):
    bags = tmp_path / "bags"
    sc = scenario_file(tmp_path, "g8", 8, 8, 0.9, ((0, 1, (0, 0)), (1, 1, (7, 7))))
    with ros_domain() as domain, FakeLLMServer("gemini") as server:
        # the first decision: a 429 (retried after the asked delay), an answer that is not
        # JSON (asked again), then 500s echoing the key until the tries are spent (the
        # expert answers); every later decision is answered at once
        server.push(Error(429, retry_delay="0.2s"), Reply("not json at all"),
                    *[Error(500, echo_key=True)] * 3)
        m = Mission(tmp_path, domain, {"GEMINI_API_KEY": SECRET})
        teacher = fly_taught(m, sc, dict(backend="gemini", base_url=server.url, timeout_s=5.0,
                                         attempts=3, bag_dir=str(bags)), intent_deadline_s=10.0)
        requests = list(server.requests)
    st = m.status()
    assert st["done"] and st["reached"]
    assert all(r["key"] == SECRET for r in requests)
    rec = read_mission(bags)
    check_steps(rec, 2, "gemini")
    sources = [i.source for s in rec.steps for i in s.intents]
    assert sources[0] == "gemini+fallback:expert" and set(sources[1:]) == {"gemini"}
    assert all(r.endswith(" new cells") for s in rec.steps[1:] for i in s.intents
               for r in i.values.reasons)
    costs = json.loads(rec.custom_data["teacher_costs"])
    calls = len(requests) - 4        # the 429 and the three 500s answered nothing
    assert costs["calls"] == calls == costs["decisions"] == rec.decisions
    assert costs["fallbacks"] == 1 and costs["errors"] == 2
    assert costs["dollars"] == pytest.approx(calls * (1000 * 0.30 + 200 * 2.50) / 1e6)
    log = teacher.log.read_text()
    assert "1000 in + 200 out tokens, $0.00080" in log
    assert "HTTP 500" in log and "(key ***)" in log and "fallback" in log
    assert f"${costs['dollars']:.4f}" in log
    for f in [*tmp_path.rglob("*")]:
        assert not f.is_file() or SECRET.encode() not in f.read_bytes(), f
