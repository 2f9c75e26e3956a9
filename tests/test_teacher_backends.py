"""The real ``google-genai`` and ``openai`` SDKs against the tests' own local servers: wire
format, schema and key sent, retries (429 with the server's delay, 5xx, hangs, dropped
connections), the key kept out of logs, traces and errors, the cache and the costs."""
from __future__ import annotations

import json
import logging
import time

import pytest

from test_teacher_servers import Drop, Error, FakeLLMServer, Hang, Reply, coverage_responder
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.teacher.backends import BackendError, RetryPolicy, make_backend
from uav_coverage_core.teacher.backends.base import parse_retry_delay, scrub
from uav_coverage_core.teacher.backends.gemini import GeminiBackend
from uav_coverage_core.teacher.backends.openai_backend import OpenAIBackend
from uav_coverage_core.teacher.cache import CachedBackend, ResponseCache
from uav_coverage_core.teacher.costs import CostMeter, PriceTable
from uav_coverage_core.teacher.llm_planner import LLMPlanner
from uav_coverage_core.teacher.prompt import build_prompt
from uav_coverage_core.world.world import World

KEY = "AIzaSyTEST-s3cr3t-0123456789abcdef"
FAST = RetryPolicy(attempts=3, initial_delay=0.05, max_delay=0.2, jitter=0.0,
                   max_server_delay=5.0)


def snapshot():
    sc = Scenario("backends", 1, 12, 10, (UavSpec(0, 1, (2, 2)), UavSpec(1, 2, (8, 6))))
    return World(sc).snapshot()


def prompt():
    return build_prompt(snapshot(), 1, {0: (3, 3)})


def backend(server: FakeLLMServer, **kw):
    kw = {"timeout_s": 0.5, "retry": FAST, **kw}
    if server.api == "gemini":
        return GeminiBackend(api_key=KEY, base_url=server.url, **kw)
    return OpenAIBackend("local-model", api_key=KEY, base_url=server.url, **kw)


@pytest.fixture(params=["gemini", "openai"])
def server(request):
    with FakeLLMServer(request.param) as s:
        yield s


def test_request_carries_prompt_schema_and_key(server):
    p = prompt()
    # the first request of the file pays the SDK's first-call set-up: a timeout of 5 s, so a
    # slow machine does not turn it into a retry (the timeouts have their own tests below)
    out = backend(server, timeout_s=5.0).complete(p)
    req = server.requests[0]
    body = req["body"]
    if server.api == "gemini":
        assert req["path"] == "/v1/models/gemini-2.5-flash:generateContent"
        assert req["headers"]["x-goog-api-key"] == KEY
        gen = body["generationConfig"]
        assert gen["responseMimeType"] == "application/json"
        assert gen["responseJsonSchema"] == p.schema
        assert body["systemInstruction"]["parts"][0]["text"] == p.system
        assert body["contents"][0]["parts"][0]["text"] == p.user
        assert out.model == "gemini-2.5-flash"
    else:
        assert req["path"] == "/v1/chat/completions"
        assert req["headers"]["authorization"] == f"Bearer {KEY}"
        assert body["response_format"]["type"] == "json_schema"
        assert body["response_format"]["json_schema"]["schema"] == p.schema
        assert body["messages"] == [{"role": "system", "content": p.system},
                                    {"role": "user", "content": p.user}]
        assert out.model == "local-model"
    assert out.text == coverage_responder(p.user)
    assert (out.finish_reason, out.input_tokens, out.output_tokens) == ("STOP", 1000, 200)
    assert out.attempts == 1 and not out.cached and out.seconds > 0


def test_max_tokens_is_surfaced(server):
    server.push(Reply('{"uav_id": 1, "q_val', finish="MAX_TOKENS"))
    out = backend(server).complete(prompt())
    assert out.finish_reason == "MAX_TOKENS" and out.truncated


def test_429_waits_the_servers_retry_delay(server):
    if server.api == "gemini":
        server.push(Error(429, retry_delay="0.6s"))
        wait = 0.6
    else:
        server.push(Error(429, retry_after="1"))
        wait = 1.0
    out = backend(server).complete(prompt())
    assert out.attempts == 2 and out.finish_reason == "STOP"
    gap = server.requests[1]["t"] - server.requests[0]["t"]
    assert wait - 0.05 <= gap < wait + 0.5  # the backoff alone would be 0.05 s


@pytest.mark.parametrize("failure", [Error(500), Error(503), Hang(3.0), Drop()],
                         ids=["500", "503", "hang", "drop"])
def test_transient_failures_are_retried(server, failure):
    server.push(failure)
    b, p = backend(server), prompt()
    t0 = time.monotonic()
    out = b.complete(p)
    assert out.attempts == 2 and out.text.startswith("{")
    assert time.monotonic() - t0 < 0.5 + 0.3 + 0.5  # one timeout at most, one backoff
    assert len(server.requests) == 2


@pytest.mark.parametrize("failure,kind", [(Error(503), "server"), (Hang(3.0), "timeout"),
                                          (Drop(), "connection"), (Error(429), "rate_limit")])
def test_persistent_failures_end_in_a_backend_error(server, failure, kind):
    server.push(failure, failure, failure)
    b, p = backend(server), prompt()
    t0 = time.monotonic()
    with pytest.raises(BackendError) as e:
        b.complete(p)
    assert e.value.kind == kind and e.value.attempts == 3 and e.value.retryable
    assert time.monotonic() - t0 < 3 * 0.5 + 0.05 + 0.1 + 0.6
    assert e.value.__cause__ is None and e.value.__suppress_context__


def test_client_errors_are_not_retried(server):
    server.push(Error(400, message="bad schema"))
    with pytest.raises(BackendError) as e:
        backend(server).complete(prompt())
    assert e.value.kind == "bad_request" and e.value.status == 400 and not e.value.retryable
    assert len(server.requests) == 1 and "bad schema" in str(e.value)


def test_a_server_delay_beyond_the_limit_gives_up_at_once(server):
    server.push(Error(429, retry_delay="30s", retry_after="30"))
    b, p = backend(server), prompt()
    t0 = time.monotonic()
    with pytest.raises(BackendError, match="asks to wait 30.0 s"):
        b.complete(p)
    assert time.monotonic() - t0 < 0.5 and len(server.requests) == 1


def test_the_deadline_bounds_a_call(server):
    server.push(Hang(3.0), Hang(3.0), Hang(3.0))
    b = backend(server, timeout_s=2.0)
    t0 = time.monotonic()
    with pytest.raises(BackendError):
        b.complete(prompt(), deadline=time.monotonic() + 0.7)
    assert time.monotonic() - t0 < 1.5  # the 2 s timeout was cut to the deadline


def test_the_key_never_leaks(server, caplog, tmp_path):
    caplog.set_level(logging.DEBUG)
    b = backend(server)
    planner = LLMPlanner(b, retries=1, cache=tmp_path / "cache", decision_budget_s=5)
    server.push(Error(500, echo_key=True), Error(500, echo_key=True), Error(500, echo_key=True))
    with pytest.raises(BackendError) as e:
        b.complete(prompt())
    server.push(Error(401, echo_key=True))
    with pytest.raises(BackendError) as e401:
        b.complete(prompt())
    server.push(Error(400, echo_key=True), Error(503, echo_key=True), Reply("nonsense"))
    snap = snapshot()
    planner.score(snap, 0, {})
    planner.score(snap, 1, {0: (3, 3)})
    assert any(r["key"] == KEY for r in server.requests)  # the server got it ...
    # ... and echoed it back in its error messages (so the SDKs' exceptions held it)
    assert KEY in json.dumps(server._error_body(Error(500, echo_key=True), KEY))
    texts = [str(e.value), repr(e.value), str(e.value.args), str(e401.value), repr(b),
             json.dumps(b.describe()), repr(planner.backend), caplog.text,
             json.dumps([t.to_dict() for t in planner.traces])]
    texts += [p.read_text() for p in (tmp_path / "cache").rglob("*.json")]
    for text in texts:  # ... and nothing else shows it, not even in part
        assert KEY not in text and KEY[:12] not in text
    assert "***" in str(e.value) and e401.value.kind == "auth"
    assert planner.traces[0].fallback and "***" in planner.traces[0].errors[0]


def test_scrub_and_retry_delay_parsing():
    assert scrub(f"a {KEY} b {KEY[:12]}", [KEY, None]) == "a *** b ***"
    assert parse_retry_delay({"error": {"details": [
        {"@type": "type.googleapis.com/google.rpc.RetryInfo", "retryDelay": "17s"}]}}) == 17.0
    assert parse_retry_delay(None, {"Retry-After": "3"}) == 3.0
    assert parse_retry_delay(None, {"retry-after-ms": "250"}) == 0.25
    assert 50 < parse_retry_delay(None, {"Retry-After": time.strftime(
        "%a, %d %b %Y %H:%M:%S GMT", time.gmtime(time.time() + 60))}) <= 60
    assert parse_retry_delay({"error": {}}, {}) is None


def test_gemini_key_and_base_url_from_the_environment(monkeypatch):
    with FakeLLMServer("gemini") as s:
        monkeypatch.delenv("GOOGLE_API_KEY", raising=False)
        monkeypatch.setenv("GEMINI_API_KEY", KEY)
        monkeypatch.setenv("GOOGLE_GEMINI_BASE_URL", s.url)
        b = make_backend("gemini", timeout_s=0.5, retry=FAST, api_version="v1beta")
        assert b.complete(prompt()).finish_reason == "STOP"
        assert s.requests[0]["path"] == "/v1beta/models/gemini-2.5-flash:generateContent"
        assert s.requests[0]["key"] == KEY
        monkeypatch.delenv("GEMINI_API_KEY")
        with pytest.raises(BackendError, match="set GEMINI_API_KEY or GOOGLE_API_KEY"):
            make_backend("gemini")


def test_openai_needs_a_server_url(monkeypatch):
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    with pytest.raises(BackendError, match="OPENAI_BASE_URL"):
        OpenAIBackend("m")
    with pytest.raises(BackendError, match="response_format"):
        OpenAIBackend("m", base_url="http://127.0.0.1:9/v1", response_format="xml")
    with pytest.raises(ValueError, match="unknown LLM backend"):
        make_backend("claude")


def test_identical_prompts_are_answered_from_disk(server, tmp_path):
    cache = ResponseCache(tmp_path / "c")
    b = CachedBackend(backend(server), cache)
    first = b.complete(prompt())
    second = b.complete(prompt())
    assert len(server.requests) == 1 and cache.hits == 1 and cache.misses == 1
    assert second.cached and not first.cached and second.text == first.text
    # a rerun (new planner, same directory) costs nothing: no request, no dollars
    planner = LLMPlanner(backend(server), cache=tmp_path / "c", decision_budget_s=5)
    snap = snapshot()
    planner.score(snap, 1, {0: (3, 3)})
    assert len(server.requests) == 1 and planner.cache.hits == 1
    assert planner.meter.mission()["dollars"] == 0.0
    assert planner.meter.mission()["cache_hits"] == 1
    other = build_prompt(snap, 1, {0: (3, 2)})  # a different prompt goes to the server
    b.complete(other)
    assert len(server.requests) == 2 and len(cache) == 2


def test_failed_calls_are_not_cached(tmp_path):
    with FakeLLMServer("gemini") as s:
        s.push(Error(503), Error(503), Error(503))
        b = CachedBackend(backend(s), tmp_path)
        with pytest.raises(BackendError):
            b.complete(prompt())
        assert len(b.cache) == 0
        assert b.complete(prompt()).text and len(b.cache) == 1


def test_prices_and_meter(tmp_path):
    table = PriceTable()
    assert table.dollars("gemini-2.5-flash", 1_000_000, 1_000_000) == pytest.approx(2.80)
    assert table.dollars("models/gemini-2.5-flash-001", 1_000_000, 0) == pytest.approx(0.30)
    assert table.dollars("llama3.1", 10**6, 10**6) == 0.0
    assert PriceTable({"llama3.1": {"input": 0.1}}).dollars("llama3.1", 10**6, 10**6) == 0.1
    y = tmp_path / "prices.yaml"
    y.write_text("gemini-2.5-flash: {input: 1.0, output: 4.0}\n")
    assert PriceTable(y).dollars("gemini-2.5-flash", 10**6, 10**6) == pytest.approx(5.0)
    j = tmp_path / "prices.json"
    j.write_text(json.dumps({"m": {"input": 2, "output": 3}}))
    assert PriceTable(str(j)).dollars("m", 500_000, 0) == pytest.approx(1.0)
    for bad in ({"m": {"input": -1}}, {"m": {"inp": 1}}, {"m": 3}, [1]):
        with pytest.raises(ValueError, match="price"):
            PriceTable(bad)
    with pytest.raises(ValueError, match="does not exist"):
        PriceTable(tmp_path / "missing.yaml")
    meter = CostMeter()
    meter.record("gemini-2.5-flash", 1000, 200, 0.4)
    meter.record("gemini-2.5-flash", 1000, 200, 0.01, cached=True)
    m = meter.mission()
    assert m["calls"] == 2 and m["cache_hits"] == 1 and m["input_tokens"] == 1000
    assert m["dollars"] == pytest.approx((1000 * 0.30 + 200 * 2.50) / 1e6)
    assert m["seconds"] == pytest.approx(0.41)
    meter.reset()
    assert meter.mission()["calls"] == 0 and meter.lifetime["calls"] == 2
