"""Issue 25, item 1: a server URL's user info and query values never reach the disk or the
screen. A run is taught live by a local OpenAI-compatible server (``FakeLLMServer``, the real
``openai`` SDK) whose URL carries canary secrets; afterwards every file the run wrote (the
summary, the traces, the bag, the node logs, the scenario copy) and its stdout and stderr are
searched for them, headless and over ROS (a teacher node process on a domain of the test's).
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from cli_helpers import run_cli as cli
from test_teacher_servers import FakeLLMServer

from uav_coverage_tools.runner.ros_processes import pick_domain

USER, PASSWORD, TOKEN = "canary-user-5e1f", "canary-pass-9b7d", "canary-token-c3a0"
SECRETS = (USER, PASSWORD, TOKEN)
SCENARIO = """\
name: secrets
seed: 2
grid: {width: 8, height: 6}
threshold: 0.9
max_steps: 30
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 1, start: [7, 5]}
"""


def canary_url(server, query: bool = False) -> str:
    """The server's URL with canary user info (the server answers through it) and, with
    ``query``, a canary token (the SDK then asks a path the server does not serve: every
    decision falls back, and the URL is still written and logged)."""
    url = server.url.replace("http://", f"http://{USER}:{PASSWORD}@")
    return url + f"?token={TOKEN}" if query else url


def leaks(folder: Path, *texts: str) -> list[str]:
    """Where a canary shows: every file under ``folder`` read as bytes, and ``texts``."""
    found = []
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        data = path.read_bytes()
        found += [f"{path}: {s}" for s in SECRETS if s.encode() in data]
    found += [f"output: {s}" for t in texts for s in SECRETS if s in t]
    return found


def files_written(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def test_redact_url_strips_user_info_and_query_values():
    from uav_coverage_core.teacher.backends.base import redact_url, redact_urls

    assert redact_url("http://u:p@h:8000/v1?key=abc&x=1") == "http://***@h:8000/v1?key=***&x=***"
    assert redact_url("https://h/v1") == "https://h/v1" and redact_url("") == ""
    assert redact_urls("$ node -p base_url:=http://u:p@h/v1 -p x:=1") == \
        "$ node -p base_url:=http://***@h/v1 -p x:=1"


@pytest.mark.parametrize("query", [False, True], ids=["user-info", "query-token"])
def test_a_headless_run_writes_no_secret_of_its_server_url(tmp_path, query):
    (tmp_path / "s.yaml").write_text(SCENARIO)
    out = tmp_path / "o"
    with FakeLLMServer("openai") as server:
        proc = cli("run", "--scenario", tmp_path / "s.yaml", "--policy", "llm",
                   "--llm-backend", "openai", "--llm-model", "m", "--llm-base-url",
                   canary_url(server, query), "--out", out, env={"OPENAI_API_KEY": "k"})
        asked = len(server.requests)
    assert proc.returncode == 0, proc.stderr
    assert (asked > 0) != query          # answered through the user info; 404s with a query
    assert {"summary.json", "teacher_traces.jsonl", "bag/metadata.yaml"} <= files_written(out)
    assert json.loads((out / "summary.json").read_text())["teacher"]["backend"][
        "base_url"].startswith("http://***@127.0.0.1:")
    assert leaks(out, proc.stdout, proc.stderr) == []


@pytest.fixture
def ros_env():
    d = pick_domain({}, ids=range(200, 210))
    yield {"ROS_DOMAIN_ID": str(d.id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "OPENAI_API_KEY": "k"}
    d.release()


def test_a_ros_run_logs_and_writes_no_secret_of_its_server_url(tmp_path, ros_env):
    (tmp_path / "s.yaml").write_text(SCENARIO)
    out = tmp_path / "o"
    with FakeLLMServer("openai") as server:
        proc = cli("run", "--ros", "--scenario", tmp_path / "s.yaml", "--policy", "llm",
                   "--llm-backend", "openai", "--llm-model", "m", "--llm-base-url",
                   canary_url(server), "--out", out, "--quiet", env=ros_env, timeout=300)
        asked = len(server.requests)
    assert proc.returncode == 0, proc.stderr
    written = files_written(out)
    assert "summary.json" in written and any(f.startswith("logs/teacher") for f in written)
    assert asked > 0                     # the node did reach the server through that URL
    assert leaks(out, proc.stdout, proc.stderr) == [], sorted(written)
