"""The ROS teacher node against a server that answers garbage, drips, then hangs: a real
teacher node and simulator on a domain of their own, the real google-genai SDK against the
tests' own ``generateContent`` server. Every decision must still come in time (the expert
answers for the server), the circuit breaker must spare the server, and the bag must hold
every step with every candidate's value."""
from __future__ import annotations

import json

from teacher_mission import Mission, check_steps, fly_taught, ros_domain, scenario_file
from test_teacher_servers import Drip, FakeLLMServer, Hang, Raw
from uav_coverage_core.bags import read_mission

KEY = "AIzaSy-hostile-node-0c5e2a91"


def test_a_garbage_then_silent_server_costs_no_round_and_the_breaker_spares_it(tmp_path):
    bags = tmp_path / "bags"
    sc = scenario_file(tmp_path, "hostile", 10, 8, 0.9, ((0, 1, (0, 0)), (1, 1, (9, 7))))
    with ros_domain() as domain, FakeLLMServer("gemini", behave=lambda _t: Hang(4.0)) as server:
        # a 200 whose body is no Gemini answer, a reply dripping one byte every 0.3 s, then
        # every request hangs for longer than a decision may take
        server.push(Raw(b'{"candidates": [{"content": {"parts": [1, 2]}}]}'),
                    Drip(body=b'{"candidates": []}', every_s=0.3))
        m = Mission(tmp_path, domain, {"GEMINI_API_KEY": KEY})
        teacher = fly_taught(m, sc, dict(backend="gemini", base_url=server.url, timeout_s=0.6,
                                         attempts=1, retries=0, decision_budget_s=1.0,
                                         bag_dir=str(bags)), timeout_s=120, intent_deadline_s=3.0)
        requests = list(server.requests)
    st = m.status()
    assert st["done"] and st["reached"] and st["missing"] == [] and st["rejected"] == []
    rec = read_mission(bags)
    check_steps(rec, 2, "gemini+fallback:expert")      # every decision, every candidate
    costs = json.loads(rec.custom_data["teacher_costs"])
    assert costs["decisions"] == rec.decisions == costs["fallbacks"] > 3
    assert costs["breaker_openings"] >= 1 and costs["breaker_open_decisions"] >= 1
    # the breaker: the decisions it answered without asking never reached the server
    assert len(requests) == costs["decisions"] - costs["breaker_open_decisions"]
    # no decision waited for the drip or the hang: each asked one at most its 0.6 s timeout
    (bag,) = [d for d in bags.iterdir() if d.is_dir()]
    traces = [json.loads(x) for x in (bag / "teacher_traces.jsonl").read_text().splitlines()]
    assert [t["breaker"] for t in traces[:3]] == ["closed"] * 3 and traces[2]["breaker_opened"]
    assert "bad_response" in traces[0]["errors"][0]
    assert all("timeout" in t["errors"][0] and t["seconds"] < 1.5 for t in traces[1:3])
    assert all(t["seconds"] < 0.5 for t in traces[3:]), [t["seconds"] for t in traces]
    log = teacher.log.read_text()
    assert "circuit breaker is open" in log and KEY not in log
