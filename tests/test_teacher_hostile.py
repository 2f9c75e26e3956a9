"""A hostile server against the real ``google-genai`` and ``openai`` SDKs (issue 15, items
1-6): every malformed 200 body is a ``BackendError`` the fallback answers, a hostile answer is
rejected without ``RecursionError`` and in one linear scan, a slow-drip or silent server costs
a decision at most its budget, a run of failures opens the circuit breaker, and bad
``--llm-base-url`` / ``--llm-cache`` values are one line and exit 2 before anything starts."""
from __future__ import annotations

import json
import time

import pytest

from test_teacher_servers import Drip, FakeLLMServer, Hang, Raw, Reply, coverage_responder
from uav_coverage_tools.cli.main import main
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.teacher.backends import BackendError, RetryPolicy
from uav_coverage_core.teacher.backends.gemini import GeminiBackend
from uav_coverage_core.teacher.backends.openai_backend import OpenAIBackend
from uav_coverage_core.teacher.factory import teacher_report
from uav_coverage_core.teacher.llm_planner import LLMPlanner
from uav_coverage_core.teacher.parse import AnswerError, extract_json
from uav_coverage_core.teacher.prompt import build_prompt
from uav_coverage_core.world.world import World

KEY = "hostile-test-key-0123456789"
FAST = RetryPolicy(attempts=3, initial_delay=0.05, max_delay=0.1, jitter=0.0)


def snapshot():
    sc = Scenario("hostile", 1, 12, 10, (UavSpec(0, 1, (2, 2)), UavSpec(1, 2, (8, 6))))
    return World(sc).snapshot()


def backend(server, timeout_s=5.0, retry=FAST):   # generous: the machine may be loaded
    if server.api == "gemini":
        return GeminiBackend(api_key=KEY, base_url=server.url, timeout_s=timeout_s, retry=retry)
    return OpenAIBackend("local", api_key=KEY, base_url=server.url, timeout_s=timeout_s,
                         retry=retry)


def valid_body(api: str) -> dict:
    server = FakeLLMServer.__new__(FakeLLMServer)
    server.api = api
    text = coverage_responder(build_prompt(snapshot(), 1, {}).user)
    return server._reply_body(Reply(text), "m")


def _gemini_bodies() -> dict:
    ok = valid_body("gemini")
    usage = dict(ok, usageMetadata={"promptTokenCount": "many", "candidatesTokenCount": 3})
    parts = dict(ok, candidates=[{"content": {"role": "model", "parts": [1, 2]},
                                  "finishReason": "STOP"}])
    return {"truncated": json.dumps(ok)[:120].encode(),
            "html": b"<html><body><h1>502 Bad Gateway</h1></body></html>",
            "parts_ints": json.dumps(parts).encode(),
            "tokens_many": json.dumps(usage).encode(),
            "candidates_str": json.dumps(dict(ok, candidates="abc")).encode(),
            "a_list": b"[1, 2, 3]",
            "deep": b"[" * 50_000,
            "binary": bytes(range(256)) * 4}


def _openai_bodies() -> dict:
    ok = valid_body("openai")
    choice = ok["choices"][0]
    return {"truncated": json.dumps(ok)[:120].encode(),
            "html": b"<!DOCTYPE html><html><body>Welcome to nginx!</body></html>",
            "choices_str": json.dumps(dict(ok, choices="abc")).encode(),
            "usage_many": json.dumps(dict(ok, usage={"prompt_tokens": "many",
                                                     "completion_tokens": 1})).encode(),
            "usage_str": json.dumps(dict(ok, usage="lots")).encode(),
            "choice_int": json.dumps(dict(ok, choices=[1])).encode(),
            "content_list": json.dumps(dict(ok, choices=[dict(choice, message={
                "role": "assistant", "content": [1, 2]})])).encode(),
            "finish_int": json.dumps(dict(ok, choices=[dict(choice, finish_reason=5)])).encode(),
            "a_list": b"[1, 2, 3]",
            "deep": b"[" * 50_000,
            "binary": bytes(range(256)) * 4}


BODIES = [("gemini", k, v) for k, v in _gemini_bodies().items()] + \
         [("openai", k, v) for k, v in _openai_bodies().items()]


@pytest.mark.parametrize("api,name,body", BODIES, ids=[f"{a}-{n}" for a, n, _ in BODIES])
def test_a_malformed_200_body_is_a_backend_error(api, name, body):
    with FakeLLMServer(api) as server:
        server.push(Raw(body, content_type="text/html" if name == "html" else
                        "application/json"))
        b = backend(server)
        with pytest.raises(BackendError) as e:
            b.complete(build_prompt(snapshot(), 1, {}))
        assert e.value.kind == "bad_response" and not e.value.retryable
        assert len(server.requests) == 1 and KEY not in str(e.value)
        # the planner's fallback decides, and the next decision asks again
        server.push(Raw(body))
        planner = LLMPlanner(b, retries=1, decision_budget_s=5)
        v = planner.score(snapshot(), 1, {})
        t = planner.traces[-1]
        assert t.fallback and v.source == f"{api}+fallback:greedy"
        assert t.errors[0].startswith("backend bad_response")
        assert planner.score(snapshot(), 1, {}).source == api   # served normally again


def test_a_reply_over_the_size_cap_is_refused_unread():
    for api in ("gemini", "openai"):
        with FakeLLMServer(api) as server:
            server.push(Raw(b" " * (2 << 20)))
            with pytest.raises(BackendError, match="bytes") as e:
                backend(server).complete(build_prompt(snapshot(), 1, {}))
            assert e.value.kind == "bad_response"


def test_50000_nested_brackets_are_rejected_without_recursion_error():
    for text in ("[" * 50_000, "{" * 50_000, '{"a": ' * 10_000, "[" * 30_000 + "]" * 30_000):
        with pytest.raises(AnswerError) as e:
            extract_json(text)
        assert e.value.kind == "too_deep" and "32" in e.value.reason
    for api in ("gemini", "openai"):   # and through the planner: the fallback flies
        with FakeLLMServer(api) as server:
            server.push(Reply("[" * 50_000), Reply("{" * 20_000))
            planner = LLMPlanner(backend(server), retries=1, decision_budget_s=5)
            v = planner.score(snapshot(), 1, {})
            assert v.source == f"{api}+fallback:greedy"
            # google-genai decodes a JSON answer itself (a RecursionError it raises is a
            # bad_response); the openai SDK hands the text over and parse.py rejects it
            words = "RecursionError" if api == "gemini" else "too_deep"
            assert words in planner.traces[0].errors[0]


def test_hostile_answers_complete_and_are_rejected():
    # each was quadratic (20,000 '{': 14 s); the figures are in benchmarks/bench_teacher_parse.py
    for text, kind in (("{" * 20_000, "too_deep"), ('{"a": } ' * 7_000, "not_json"),
                       (('{' * 30 + '"x"' + '}' * 30 + " ") * 600, "not_json"),
                       ("x" * 70_000, "too_long")):
        t0 = time.monotonic()
        with pytest.raises(AnswerError) as e:
            extract_json(text)
        assert e.value.kind == kind
        # linear: well under a second each (quadratic, 20,000 '{' took 14 s)
        assert time.monotonic() - t0 < 1.0, (kind, time.monotonic() - t0)
    assert extract_json("{}" * 1000 + ' {"a": 1}') == {}   # the first piece that parses


@pytest.mark.parametrize("api", ["gemini", "openai"])
@pytest.mark.parametrize("headers_too", [False, True], ids=["body", "headers"])
def test_a_slow_drip_costs_a_decision_at_most_its_budget(api, headers_too):
    budget = 1.5
    with FakeLLMServer(api) as server:
        drip = Drip(coverage_responder(build_prompt(snapshot(), 1, {}).user), every_s=0.1,
                    headers_too=headers_too)
        server.push(drip, drip, drip)
        planner = LLMPlanner(backend(server, timeout_s=30.0), retries=0,
                             decision_budget_s=budget)
        t0 = time.monotonic()
        v = planner.score(snapshot(), 1, {})
        took = time.monotonic() - t0
        assert v.source.endswith("+fallback:greedy") and took < budget + 0.5, took
        assert planner.traces[0].errors[0].startswith(("backend timeout", "backend deadline"))
        if not headers_too:   # the abandoned try hangs up too, at its own deadline
            deadline = time.monotonic() + 3.0
            while drip.stopped_at is None and time.monotonic() < deadline:
                time.sleep(0.05)
            assert drip.stopped_at is not None and drip.stopped_at - t0 < budget + 1.5


@pytest.mark.parametrize("api", ["gemini", "openai"])
def test_a_silent_server_opens_the_breaker_and_a_probe_closes_it(api):
    with FakeLLMServer(api) as server:
        server.push(*[Hang(30.0)] * 3)
        planner = LLMPlanner(backend(server, timeout_s=30.0), retries=0, decision_budget_s=1.0,
                             breaker_failures=2, breaker_cooldown_s=1.0)
        snap = snapshot()
        t0 = time.monotonic()
        for _ in range(6):
            assert planner.score(snap, 1, {}).source.endswith("+fallback:greedy")
        took = time.monotonic() - t0
        assert 1.8 < took < 2 * 1.0 + 1.0 and len(server.requests) == 2, took
        states = [t.breaker for t in planner.traces]
        assert states == ["closed", "closed"] + ["open"] * 4
        assert [t.breaker_opened for t in planner.traces] == [False, True] + [False] * 4
        assert "breaker open" in planner.traces[2].errors[0]
        report = teacher_report(planner)
        assert report["breaker_openings"] == 1 and report["breaker_open_decisions"] == 4
        time.sleep(1.05)   # the pause is over: one probe; it fails and reopens for 2 s
        planner.score(snap, 1, {})
        assert planner.traces[-1].breaker == "probe" and planner.traces[-1].breaker_opened
        assert planner.score(snap, 1, {}).source.endswith("fallback:greedy")
        time.sleep(2.05)   # the server answers again (script spent): the probe closes it
        assert planner.score(snap, 1, {}).source == api
        assert planner.traces[-1].breaker == "probe" and planner.breaker.open_until is None
        assert planner.score(snap, 1, {}).source == api and planner.traces[-1].breaker == "closed"
        assert teacher_report(planner)["breaker_openings"] == 2
        planner.reset()
        assert planner.breaker.openings == 0 and teacher_report(planner)["decisions"] == 0


# ------------------------------------------------------------------------------ the CLI
SCENARIO = """\
name: hostile
seed: 1
grid: {width: 8, height: 8}
threshold: 0.9
max_steps: 120
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 1, start: [7, 7]}
"""


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO)
    return path


@pytest.mark.parametrize("url,words", [("http://[bad", "cannot be read"),
                                       ("localhost:8000/v1", "http:// or https://"),
                                       ("ftp://example.org/v1", "scheme 'ftp'"),
                                       ("http://", "names no host"),
                                       ("http://localhost:99999/v1", "cannot be read"),
                                       ("http://localhost:8000/v1\n", "control character"),
                                       ("http://local host:8000/v1", "blank"),
                                       (" http://localhost:8000/v1", "blank"),
                                       ("http://localhost:0/v1", "port 0"),
                                       ("http://u:pw-canary@[bad/v1", "cannot be read")])
def test_a_bad_base_url_is_one_line_and_exit_2(tmp_path, capsys, scenario, url, words):
    out = tmp_path / "o"
    rc = main(["run", "--scenario", str(scenario), "--policy", "llm", "--llm-backend",
               "openai", "--llm-model", "m", "--llm-base-url", url, "--out", str(out),
               "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--llm-base-url" in err[0] and words in err[0], err
    assert "Traceback" not in err[0] and not out.exists() and "pw-canary" not in err[0]


def test_a_cache_naming_a_file_is_one_line_and_exit_2(tmp_path, capsys, scenario, monkeypatch):
    monkeypatch.setenv("GEMINI_API_KEY", KEY)
    (tmp_path / "f").write_text("x")
    for cache, words in ((tmp_path / "f", "is a file"), (tmp_path / "f" / "sub", "is a file")):
        rc = main(["run", "--scenario", str(scenario), "--policy", "llm", "--llm-cache",
                   str(cache), "--out", str(tmp_path / "o"), "--quiet"])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and "--llm-cache" in err[0] and words in err[0], err
        assert not (tmp_path / "o").exists()


def garbage(_text: str):
    return Raw(b'{"choices": "abc", "candidates": [{"content": {"parts": [1, 2]}}]}')


@pytest.mark.parametrize("api", ["gemini", "openai"])
def test_a_headless_mission_against_a_garbage_server_flies_on_the_fallback(
        tmp_path, capsys, scenario, monkeypatch, api):
    monkeypatch.setenv("GEMINI_API_KEY", KEY)
    with FakeLLMServer(api, behave=garbage) as server:
        rc = main(["run", "--scenario", str(scenario), "--policy", "llm", "--llm-backend", api,
                   "--llm-model", "m", "--llm-base-url", server.url, "--out",
                   str(tmp_path / "o"), "--quiet"])
    printed = capsys.readouterr()
    assert rc == 0, printed.err
    assert "the circuit breaker opened 1 time and the fallback decided" in printed.out
    data = json.loads((tmp_path / "o" / "summary.json").read_text())
    t = data["teacher"]
    assert data["reached"] and sum(data["violations"].values()) == 0
    assert t["fallbacks"] == t["decisions"] > 0 and t["breaker_openings"] >= 1
    assert t["breaker_open_decisions"] == t["decisions"] - len(server.requests)
    traces = [json.loads(x) for x in
              (tmp_path / "o" / "teacher_traces.jsonl").read_text().splitlines()]
    assert {x["breaker"] for x in traces} >= {"closed", "open"}


class _Broken(OpenAIBackend):
    def _attempt(self, prompt, timeout_s):
        raise KeyError(KEY)   # a bug in a backend, its text holding the key


def test_an_unexpected_backend_error_falls_back_without_the_key():
    planner = LLMPlanner(_Broken("m", api_key=KEY, base_url="http://127.0.0.1:9/v1"),
                         decision_budget_s=2)
    v = planner.score(snapshot(), 1, {})
    assert v.source == "openai+fallback:greedy"
    error = planner.traces[0].errors[0]
    assert error.startswith("backend KeyError") and KEY not in json.dumps(
        planner.traces[0].to_dict())


def test_a_cache_that_cannot_be_written_costs_the_cache_not_the_answer(tmp_path, monkeypatch):
    from uav_coverage_core.teacher.cache import ResponseCache

    def full(self, key, completion):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ResponseCache, "put", full)
    with FakeLLMServer("gemini") as server:
        planner = LLMPlanner(backend(server), cache=tmp_path / "c", decision_budget_s=5)
        assert planner.score(snapshot(), 1, {}).source == "gemini"


def test_the_teacher_nodes_report_line_names_the_breaker():
    """The line the teacher node logs at the end of a mission (``TeacherNode.report_line``,
    called here on a planner alone: no node, no ROS) says what the run's line says."""
    from types import SimpleNamespace

    from llm_teacher_node.teacher_node import TeacherNode

    def line(planner):
        return TeacherNode.report_line(SimpleNamespace(teacher=planner, times_s=[0.1]))

    planner = LLMPlanner(_Broken("m", api_key=KEY, base_url="http://127.0.0.1:9/v1"),
                         decision_budget_s=2, breaker_failures=2, breaker_cooldown_s=60)
    planner.score(snapshot(), 1, {})
    assert "circuit breaker" not in line(planner)          # one failure: still closed
    for _ in range(3):
        planner.score(snapshot(), 1, {})
    assert "4 fallbacks" in line(planner)
    assert "the circuit breaker opened 1x and answered 2 decisions by the fallback" in \
        line(planner), line(planner)


@pytest.mark.parametrize("api", ["gemini", "openai"])
def test_failed_calls_count_their_tries_and_seconds(tmp_path, capsys, scenario, monkeypatch,
                                                    api):
    """A server that answers every request 500 (issue 25, item 9): the run's teacher sums
    count each failed call, each of its HTTP tries and its time, not "0 calls, 0.0 s"."""
    from test_teacher_servers import Error

    monkeypatch.setenv("GEMINI_API_KEY", KEY)
    with FakeLLMServer(api, behave=lambda _text: Error(500)) as server:
        rc = main(["run", "--scenario", str(scenario), "--policy", "llm", "--llm-backend", api,
                   "--llm-model", "m", "--llm-base-url", server.url, "--out",
                   str(tmp_path / "o"), "--quiet", "--max-steps", "1"])
        tries = len(server.requests)
    printed = capsys.readouterr()
    assert rc == 0, printed.err
    t = json.loads((tmp_path / "o" / "summary.json").read_text())["teacher"]
    assert t["calls"] == 0 and t["failed_calls"] >= 1 and t["attempts"] == tries > 1
    assert t["seconds"] > 0
    assert f"0 calls (0 cached, {t['failed_calls']} more failed; {tries} HTTP tries)" in \
        printed.out, printed.out
