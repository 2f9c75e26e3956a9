"""Soak: the demo mission (scenarios/demo.yaml) taught live by a server that answers random
garbage, for both backends (the real google-genai and openai SDKs), headless and over ROS.

The server (``tests/test_teacher_servers.FakeLLMServer``) draws each answer at random from:
random bytes, truncated or HTML JSON, wrong types (``choices: "abc"``, ``parts: [1, 2]``,
token counts ``"many"``), an empty body, a JSON list, garbage text in a valid envelope, 50,000
nested ``[``, a 45 KB answer, HTTP 500, HTTP 429 with a short retry delay, a dropped
connection, a short silence, a body dripped byte by byte, and (1 in 12) a valid answer.

Runs, per backend:
- ``headless``: ``uav-coverage run --policy llm`` as a user runs it (a fresh process, the CLI's
  defaults, circuit breaker on);
- ``no-breaker``: the same mission in this process with the breaker off
  (``make_teacher(..., breaker_failures=0, timeout_s=2, attempts=2, decision_budget_s=4)``),
  so that every decision asks the server;
- ``ros`` (with ``--ros``, when ROS 2 is sourced): ``uav-coverage run --ros --policy llm``.
Each must reach tau with 0 violations; the script prints decisions, fallbacks, breaker
openings, decisions the breaker answered, requests served and wall time, and exits 1 if any
run failed.

    source install/setup.bash   # only for --ros
    .venv/bin/python benchmarks/soak_teacher_garbage.py [--seeds 42 7] [--ros] [--json OUT]
        [--backends gemini openai] [--runs headless no-breaker ros]
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "src" / "uav_coverage_core"))

from test_teacher_servers import (Drip, Drop, Error, FakeLLMServer, Hang, Raw,  # noqa: E402
                                  Reply, coverage_responder)

SCENARIO = ROOT / "scenarios" / "demo.yaml"
KEY = "soak-key-0123456789abcdef"
WRONG_TYPES = {
    "gemini": [b'{"candidates": [{"content": {"parts": [1, 2]}}]}',
               b'{"candidates": "abc"}',
               b'{"candidates": [{"content": {"parts": [{"text": "{}"}]}, "finishReason": '
               b'"STOP"}], "usageMetadata": {"promptTokenCount": "many"}}'],
    "openai": [b'{"choices": "abc"}', b'{"choices": [1, 2]}',
               b'{"choices": [{"message": {"content": "{}"}, "finish_reason": "stop"}], '
               b'"usage": {"prompt_tokens": "many"}}',
               b'{"choices": [{"message": {"content": [1]}}]}'],
}


def garbage_server(api: str, rng: random.Random) -> tuple[FakeLLMServer, collections.Counter]:
    served: collections.Counter = collections.Counter()
    server = FakeLLMServer(api)

    def valid(text: str) -> bytes:
        return json.dumps(server._reply_body(Reply(coverage_responder(text)), "m")).encode()

    kinds = {
        "random_bytes": lambda t: Raw(rng.randbytes(rng.randint(1, 3000))),
        "truncated": lambda t: Raw(valid(t)[:rng.randint(1, 200)]),
        "html": lambda t: Raw(b"<html><body><h1>502 Bad Gateway</h1></body></html>",
                              content_type="text/html"),
        "wrong_types": lambda t: Raw(rng.choice(WRONG_TYPES[api])),
        "empty_body": lambda t: Raw(b""),
        "json_list": lambda t: Raw(b"[1, 2, 3]"),
        "garbage_text": lambda t: Reply("".join(rng.choice("{}[]\":,abc 0123") for _ in
                                                range(rng.randint(1, 2000)))),
        "deep_nesting": lambda t: Reply("[" * 50_000),
        "huge_answer": lambda t: Reply("{" * 45_000),
        "http_500": lambda t: Error(500),
        "http_429": lambda t: Error(429, retry_delay="0.2s", retry_after="0.2"),
        "dropped": lambda t: Drop(),
        "silence": lambda t: Hang(0.5),
        "drip": lambda t: Drip(coverage_responder(t), every_s=0.05),
        "valid": lambda t: Reply(coverage_responder(t)),
    }
    weights = {k: 1.0 for k in kinds}
    weights["valid"] = sum(weights.values()) / 11.0   # about 1 answer in 12

    def behave(text: str):
        kind = rng.choices(list(kinds), weights=[weights[k] for k in kinds])[0]
        served[kind] += 1
        return kinds[kind](text)

    server.behave = behave
    return server, served


def figures(name: str, api: str, data: dict, requests: int, wall: float, ok: bool) -> dict:
    t = data.get("teacher", {})
    return {"run": name, "backend": api, "ok": ok, "reached": data.get("reached"),
            "steps": data.get("steps"), "violations": sum((data.get("violations") or {}).values()),
            "decisions": t.get("decisions"), "fallbacks": t.get("fallbacks"),
            "breaker_openings": t.get("breaker_openings"),
            "breaker_open_decisions": t.get("breaker_open_decisions"),
            "requests": requests, "wall_s": round(wall, 1)}


def cli_run(api: str, url: str, seed: int, out: Path, ros: bool) -> tuple[int, dict, str]:
    cmd = [sys.executable, "-m", "uav_coverage_tools.cli.main", "run", "--scenario",
           str(SCENARIO), "--seed", str(seed), "--policy", "llm", "--llm-backend", api,
           "--llm-model", "m", "--llm-base-url", url, "--out", str(out), "--quiet"]
    if ros:
        cmd.insert(4, "--ros")
    env = dict(os.environ, GEMINI_API_KEY=KEY, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("GOOGLE_API_KEY", None)
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
    path = out / "summary.json"
    data = json.loads(path.read_text()) if path.is_file() else {}
    return p.returncode, data, (p.stdout + p.stderr)[-2000:]


def in_process_run(api: str, url: str, seed: int) -> dict:
    from uav_coverage_tools.runner.headless import run_mission, summary
    from uav_coverage_tools.runner.mission import load_mission_scenario
    from uav_coverage_core.teacher.factory import make_teacher, teacher_report

    os.environ["GEMINI_API_KEY"] = KEY
    planner = make_teacher(api, model="m", base_url=url, timeout_s=2.0, attempts=2,
                           decision_budget_s=4.0, breaker_failures=0)
    result = run_mission(load_mission_scenario(str(SCENARIO), seed, None), planner)
    data = summary(result)
    data["teacher"] = teacher_report(planner)
    return data


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[42])
    ap.add_argument("--backends", nargs="+", default=["gemini", "openai"])
    ap.add_argument("--ros", action="store_true", help="also fly it over ROS 2")
    ap.add_argument("--runs", nargs="+", choices=["headless", "no-breaker", "ros"],
                    help="only these runs (default: headless and no-breaker, and ros with --ros)")
    ap.add_argument("--json", type=Path, help="write the figures there")
    args = ap.parse_args(argv)
    rows: list[dict] = []
    tmp = Path(tempfile.mkdtemp(prefix="soak-teacher-"))
    runs = args.runs or ["headless", "no-breaker"] + (["ros"] if args.ros else [])
    for seed in args.seeds:
        for api in args.backends:
            for name in runs:
                server, served = garbage_server(api, random.Random(f"{seed}-{api}-{name}"))
                t0 = time.monotonic()
                try:
                    if name == "no-breaker":
                        rc, data, tail = 0, in_process_run(api, server.url, seed), ""
                    else:
                        rc, data, tail = cli_run(api, server.url, seed,
                                                 tmp / f"{api}-{name}-{seed}", name == "ros")
                finally:
                    wall = time.monotonic() - t0
                    requests = len(server.requests)
                    server.close()
                ok = (rc == 0 and bool(data.get("reached"))
                      and sum((data.get("violations") or {"x": 1}).values()) == 0)
                row = figures(name, api, data, requests, wall, ok)
                row["seed"], row["served"] = seed, dict(sorted(served.items()))
                rows.append(row)
                print(f"{name:10s} {api:6s} seed {seed}: {'ok' if ok else 'FAILED'}  "
                      f"reached={row['reached']} steps={row['steps']} "
                      f"violations={row['violations']} decisions={row['decisions']} "
                      f"fallbacks={row['fallbacks']} breaker_openings={row['breaker_openings']} "
                      f"breaker_open_decisions={row['breaker_open_decisions']} "
                      f"requests={requests} wall={wall:.1f} s", flush=True)
                if not ok:
                    print(f"  exit {rc}: {tail}", flush=True)   # the run's last output
    kinds = collections.Counter()
    for r in rows:
        kinds.update(r["served"])
    print("garbage served: " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    failed = [r for r in rows if not r["ok"]]
    print(f"{len(rows) - len(failed)} of {len(rows)} runs reached tau with 0 violations")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
