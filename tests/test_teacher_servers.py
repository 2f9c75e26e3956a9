"""Local HTTP servers that speak the Gemini ``generateContent`` and the OpenAI
``chat/completions`` wire formats, for the teacher tests (the real SDKs talk to them).

A server answers from a script of behaviours first (``Reply``, ``Error``, ``Hang``, ``Drop``,
``Raw``: any status and body bytes, ``Drip``: a body one byte at a time), then from
``behave(prompt text)`` when given (a behaviour or None), then from its responder: a function
of the request's prompt text. ``coverage_responder`` plays
a sensible LLM: it reads the reachable cells and their new-cell counts from the prompt and
scores them. Every request is recorded (path, headers, JSON body, arrival time).

The tests at the bottom check the servers themselves with plain ``urllib`` requests.
"""
from __future__ import annotations

import collections
import http.server
import json
import re
import socket
import threading
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from typing import Callable, Optional

GEMINI_PATH = re.compile(r"^/(v1|v1beta)/models/([^/:]+):generateContent$")
OPENAI_PATH = "/v1/chat/completions"


@dataclass
class Reply:
    text: str
    finish: str = "STOP"
    input_tokens: int = 1000
    output_tokens: int = 200


@dataclass
class Error:
    status: int
    retry_delay: Optional[str] = None   # Gemini RetryInfo.retryDelay, e.g. "0.6s"
    retry_after: Optional[str] = None   # Retry-After header, seconds
    message: str = "simulated failure"
    echo_key: bool = False              # put the received key into the error message


@dataclass
class Hang:
    seconds: float = 3.0


@dataclass
class Drop:
    pass


@dataclass
class Raw:
    """Exactly these bytes as the body (no JSON encoding), with this status and type."""
    body: bytes
    status: int = 200
    content_type: str = "application/json"


@dataclass
class Drip:
    """A valid reply (``text``) or ``body`` bytes sent one byte every ``every_s`` [s]; with
    ``headers_too`` the status line and headers drip as well. ``stopped_at`` is set (server
    clock) when the client hung up."""
    text: str = ""
    every_s: float = 0.2
    headers_too: bool = False
    body: Optional[bytes] = None
    stopped_at: Optional[float] = None


_STATUS = {400: "INVALID_ARGUMENT", 401: "UNAUTHENTICATED", 403: "PERMISSION_DENIED",
           429: "RESOURCE_EXHAUSTED", 500: "INTERNAL", 503: "UNAVAILABLE"}


def prompt_text(api: str, body: dict) -> str:
    """The user prompt inside a request body."""
    if api == "gemini":
        return "".join(p.get("text", "") for c in body.get("contents", [])
                       for p in c.get("parts", []))
    return str(body.get("messages", [{}])[-1].get("content", ""))


_CELL_LINE = re.compile(r"^\s+\[(\d+),(\d+)\]: (\d+) new cells(.*)$", re.MULTILINE)


def answer_for(uav_id: int, position, cells, scores=None, reasons=None) -> str:
    """A valid answer text."""
    scores = scores or [50.0] * len(cells)
    reasons = reasons or ["ok"] * len(cells)
    return json.dumps({"uav_id": uav_id, "current_position": list(position),
                       "q_values": [{"cell": list(c), "score": s, "reason": r}
                                    for c, s, r in zip(cells, scores, reasons)]})


_SAFETY_LINE = re.compile(r"^- \[(\d+),(\d+)\] at distance \d+$", re.MULTILINE)


def coverage_responder(text: str) -> str:
    """Scores each reachable cell by the new-cell count the prompt lists (cells visited before
    score low); when no cell gains anything, by closeness to the uncovered cells the safety
    section names."""
    uav = int(re.search(r"^- id: (\d+)$", text, re.MULTILINE).group(1))
    pos = [int(v) for v in re.search(r"^- position: \[(\d+),(\d+)\]$", text,
                                     re.MULTILINE).groups()]
    rows = _CELL_LINE.findall(text)
    best = max((int(n) for *_, n, _ in rows), default=0)
    cells = [(int(x), int(y)) for x, y, _, _ in rows]
    targets = [(int(x), int(y)) for x, y in _SAFETY_LINE.findall(text)]
    if best == 0 and targets:
        dist = [min(max(abs(c[0] - t[0]), abs(c[1] - t[1])) for t in targets) for c in cells]
        scores = [max(0.0, 100.0 - 5.0 * d) for d in dist]
    else:
        scores = [round(100.0 * int(n) / (best or 1), 2) if "visited" not in tag else 1.0
                  for _, _, n, tag in rows]
    return answer_for(uav, pos, cells, scores, [f"{n} new cells" for *_, n, _ in rows])


class FakeLLMServer:
    """``api``: "gemini" or "openai". ``url``: the base URL to give the SDK."""

    def __init__(self, api: str, responder: Callable[[str], str] = coverage_responder,
                 behave: Optional[Callable[[str], object]] = None):
        assert api in ("gemini", "openai")
        self.api = api
        self.responder = responder
        self.behave = behave
        self.script: collections.deque = collections.deque()
        self.requests: list[dict] = []
        self._stop = threading.Event()
        self._lock = threading.Lock()
        handler = self._handler_class()
        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        self.httpd.daemon_threads = True
        self.httpd.block_on_close = False
        self._thread = threading.Thread(target=self.httpd.serve_forever,
                                        kwargs={"poll_interval": 0.05}, daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        return self.httpd.server_address[1]

    @property
    def url(self) -> str:
        base = f"http://127.0.0.1:{self.port}"
        return base if self.api == "gemini" else base + "/v1"

    def push(self, *behaviours) -> None:
        self.script.extend(behaviours)

    def close(self) -> None:
        self._stop.set()
        self.httpd.shutdown()
        self.httpd.server_close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---------------------------------------------------------------- wire format
    def _reply_body(self, r: Reply, model: str) -> dict:
        if self.api == "gemini":
            return {"candidates": [{"content": {"role": "model", "parts": [{"text": r.text}]},
                                    "finishReason": r.finish, "index": 0}],
                    "usageMetadata": {"promptTokenCount": r.input_tokens,
                                      "candidatesTokenCount": r.output_tokens,
                                      "totalTokenCount": r.input_tokens + r.output_tokens},
                    "modelVersion": model}
        finish = {"STOP": "stop", "MAX_TOKENS": "length"}.get(r.finish, r.finish.lower())
        return {"id": "chatcmpl-local", "object": "chat.completion", "created": int(time.time()),
                "model": model,
                "choices": [{"index": 0, "message": {"role": "assistant", "content": r.text},
                             "finish_reason": finish}],
                "usage": {"prompt_tokens": r.input_tokens, "completion_tokens": r.output_tokens,
                          "total_tokens": r.input_tokens + r.output_tokens}}

    def _error_body(self, e: Error, key: str) -> dict:
        msg = e.message + (f" (key {key})" if e.echo_key else "")
        if self.api == "gemini":
            err = {"code": e.status, "message": msg, "status": _STATUS.get(e.status, "UNKNOWN")}
            if e.retry_delay:
                err["details"] = [{"@type": "type.googleapis.com/google.rpc.RetryInfo",
                                   "retryDelay": e.retry_delay}]
            return {"error": err}
        return {"error": {"message": msg, "type": "server_error", "code": str(e.status)}}

    def _handler_class(self):
        server = self

        class Handler(http.server.BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args):
                pass

            def _send(self, status: int, body: dict, headers: Optional[dict] = None):
                data = json.dumps(body).encode()
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                for k, v in (headers or {}).items():
                    self.send_header(k, v)
                self.end_headers()
                self.wfile.write(data)

            def do_POST(self):
                n = int(self.headers.get("Content-Length", 0))
                raw = self.rfile.read(n)
                try:
                    body = json.loads(raw or b"{}")
                except ValueError:
                    body = {"_raw": raw.decode(errors="replace")}
                if server.api == "gemini":
                    m = GEMINI_PATH.match(self.path)
                    if not m:
                        return self._send(404, {"error": {"code": 404, "message": "no route",
                                                          "status": "NOT_FOUND"}})
                    model, key = m.group(2), self.headers.get("x-goog-api-key", "")
                else:
                    if self.path != OPENAI_PATH:
                        return self._send(404, {"error": {"message": "no route"}})
                    model = body.get("model", "")
                    key = self.headers.get("Authorization", "").removeprefix("Bearer ")
                with server._lock:
                    server.requests.append({"path": self.path, "headers": {k.lower(): v for k, v in self.headers.items()},
                                            "body": body, "t": time.monotonic(), "key": key})
                    b = server.script.popleft() if server.script else None
                if b is None and server.behave is not None:
                    b = server.behave(prompt_text(server.api, body))
                if b is None:
                    b = Reply(server.responder(prompt_text(server.api, body)))
                if isinstance(b, Hang):
                    server._stop.wait(b.seconds)
                    self.close_connection = True
                    return
                if isinstance(b, Drop):
                    self.close_connection = True
                    self.connection.shutdown(socket.SHUT_RDWR)
                    return
                if isinstance(b, Error):
                    headers = {"Retry-After": b.retry_after} if b.retry_after else {}
                    return self._send(b.status, server._error_body(b, key), headers)
                if isinstance(b, Raw):
                    return self._send_raw(b.status, b.body, b.content_type)
                if isinstance(b, Drip):
                    return self._drip(b, model)
                return self._send(200, server._reply_body(b, model))

            def _send_raw(self, status: int, data: bytes, content_type: str):
                self.send_response(status)
                self.send_header("Content-Type", content_type)
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def _drip(self, b: Drip, model: str):
                data = b.body if b.body is not None else json.dumps(
                    server._reply_body(Reply(b.text), model)).encode()
                head = (f"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\n"
                        f"Content-Length: {len(data)}\r\n\r\n").encode()
                self.close_connection = True
                if not b.headers_too:
                    self.wfile.write(head)
                    head = b""
                try:
                    for byte in head + data:
                        if server._stop.wait(b.every_s):
                            return
                        self.wfile.write(bytes([byte]))
                except OSError:   # the client hung up
                    b.stopped_at = time.monotonic()

        return Handler


# ------------------------------------------------------------- the servers' own checks
def _post(url: str, body: dict, headers: dict) -> tuple[int, dict]:
    req = urllib.request.Request(url, json.dumps(body).encode(), method="POST",
                                 headers={"Content-Type": "application/json", **headers})
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def test_gemini_server_speaks_generate_content():
    with FakeLLMServer("gemini", lambda text: "echo:" + text) as s:
        s.push(Error(429, retry_delay="2s"))
        code, body = _post(s.url + "/v1beta/models/gemini-2.5-flash:generateContent",
                           {"contents": [{"role": "user", "parts": [{"text": "hi"}]}]},
                           {"x-goog-api-key": "k1"})
        assert code == 429 and body["error"]["details"][0]["retryDelay"] == "2s"
        code, body = _post(s.url + "/v1/models/gemini-2.5-flash:generateContent",
                           {"contents": [{"role": "user", "parts": [{"text": "hi"}]}]},
                           {"x-goog-api-key": "k1"})
        assert code == 200
        assert body["candidates"][0]["content"]["parts"][0]["text"] == "echo:hi"
        assert body["usageMetadata"]["promptTokenCount"] == 1000
        assert [r["key"] for r in s.requests] == ["k1", "k1"]
        code, _ = _post(s.url + "/v1/models/x:streamGenerateContent", {}, {})
        assert code == 404


def test_openai_server_speaks_chat_completions():
    with FakeLLMServer("openai", lambda text: "echo:" + text) as s:
        code, body = _post(s.url + "/chat/completions",
                           {"model": "m", "messages": [{"role": "user", "content": "hi"}]},
                           {"Authorization": "Bearer k2"})
        assert code == 200 and body["choices"][0]["message"]["content"] == "echo:hi"
        assert body["usage"]["completion_tokens"] == 200 and s.requests[0]["key"] == "k2"
