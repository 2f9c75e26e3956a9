"""The radio medium: one process that carries Ethernet frames between the TAP devices of the
harness's namespaces, with per-link delay, jitter, loss, rate and partitions (``link``).

``python -m uav_coverage_tools.hosts.medium SPEC.json`` reads ``{"ports": [{"name": "ground",
"tap": "uctab12cd0"}, ...], "link": Link.to_dict(), "control": "/path/medium.sock",
"ready": "/path/medium.ready", "seed": 0}``, creates one TAP per port (``/dev/net/tun``,
``IFF_TAP | IFF_NO_PI``, not persistent: a TAP goes away with this process), writes the
``ready`` file and forwards until SIGINT/SIGTERM. The harness moves each TAP into its
namespace (a TAP keeps its file descriptor there).

Forwarding is a learning switch: a frame goes to the port its destination MAC was last seen
on; broadcast, multicast (DDS simple discovery) and unknown destinations go to every other
port. Each copy is scheduled on a timer heap: it leaves the sender's radio once the frames
before it are out (``rate``), travels ``delay ± jitter`` (never overtaking the frame before
it on the same pair) and is lost with probability ``loss``. A partitioned port neither sends
nor receives. Only the TAPs made here ever get frames.

Control (unix stream socket, one JSON object per line each way):
``{"cmd": "partition", "ports": ["uav2"]}``, ``{"cmd": "heal", "ports": ["uav2"]}`` (no
``ports``: all), ``{"cmd": "set", "port": "uav1" | "*", "link": {...}}`` (frames from or to
that port; ``*``: every pair), ``{"cmd": "stats"}`` (per port counters), ``{"cmd": "ping"}``.
"""
from __future__ import annotations

import ctypes
import fcntl
import heapq
import json
import os
import random
import selectors
import signal
import socket
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .link import Link

TUNSETIFF = 0x400454CA
IFF_TAP = 0x0002
IFF_NO_PI = 0x1000
MAX_FRAME = 65536
MAX_QUEUE_S = 2.0        # [s] a sender's radio queue: frames that would wait longer are dropped
READ_BURST = 64          # frames read from one TAP per wake-up


def open_tap(name: str) -> int:
    """A new TAP device ``name`` (root namespace), non-blocking; its file descriptor."""
    fd = os.open("/dev/net/tun", os.O_RDWR | os.O_NONBLOCK)
    try:
        fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TAP | IFF_NO_PI))
    except OSError:
        os.close(fd)
        raise
    return fd


@dataclass
class Port:
    name: str
    tap: str
    fd: int = -1
    link: Link | None = None       # an override for frames from or to this port
    partitioned: bool = False
    tx_free: float = 0.0           # monotonic [s] when the sender's radio is free again
    counts: dict = field(default_factory=lambda: {
        "from_host_frames": 0, "from_host_bytes": 0, "to_host_frames": 0, "to_host_bytes": 0,
        "lost": 0, "partition_drops": 0, "queue_drops": 0})


class Medium:
    def __init__(self, spec: dict):
        self.ports = [Port(p["name"], p["tap"]) for p in spec["ports"]]
        self.by_name = {p.name: i for i, p in enumerate(self.ports)}
        self.link = Link.from_dict(spec.get("link", {}))
        self.rng = random.Random(spec.get("seed", 0))
        self.macs: dict[bytes, int] = {}
        self.heap: list = []
        self.seq = 0
        self.last: dict[tuple[int, int], float] = {}   # last delivery time per (src, dst)
        self.sel = selectors.DefaultSelector()
        self.control_path = spec.get("control", "")
        self.running = True

    # ------------------------------------------------------------------ set-up
    def open(self) -> None:
        for i, p in enumerate(self.ports):
            p.fd = open_tap(p.tap)
            self.sel.register(p.fd, selectors.EVENT_READ, ("tap", i))
        if self.control_path:
            Path(self.control_path).unlink(missing_ok=True)
            srv = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            srv.bind(self.control_path)
            srv.listen(8)
            srv.setblocking(False)
            self.sel.register(srv, selectors.EVENT_READ, ("listen", None))

    def pair_link(self, s: int, d: int) -> Link:
        return self.ports[d].link or self.ports[s].link or self.link

    # -------------------------------------------------------------- forwarding
    def on_frame(self, s: int, frame: bytes, now: float) -> None:
        src = self.ports[s]
        src.counts["from_host_frames"] += 1
        src.counts["from_host_bytes"] += len(frame)
        if len(frame) < 14:
            return
        self.macs[frame[6:12]] = s
        dst = frame[0:6]
        if dst[0] & 1 or dst not in self.macs:
            dests = [d for d in range(len(self.ports)) if d != s]
        else:
            d = self.macs[dst]
            dests = [] if d == s else [d]
        if src.partitioned:
            src.counts["partition_drops"] += len(dests)
            return
        rate = (src.link or self.link).rate_bps
        depart = now
        if rate > 0:
            start = max(now, src.tx_free)
            if start - now > MAX_QUEUE_S:
                src.counts["queue_drops"] += len(dests)
                return
            src.tx_free = start + len(frame) * 8.0 / rate
            depart = src.tx_free
        for d in dests:
            port = self.ports[d]
            if port.partitioned:
                port.counts["partition_drops"] += 1
                continue
            link = self.pair_link(s, d)
            if link.loss and self.rng.random() < link.loss:
                port.counts["lost"] += 1
                continue
            delay = link.delay_s
            if link.jitter_s:
                delay = max(0.0, delay + self.rng.uniform(-link.jitter_s, link.jitter_s))
            t = max(depart + delay, self.last.get((s, d), 0.0))
            self.last[(s, d)] = t
            self.seq += 1
            heapq.heappush(self.heap, (t, self.seq, d, frame))

    def deliver_due(self, now: float) -> None:
        while self.heap and self.heap[0][0] <= now:
            _, _, d, frame = heapq.heappop(self.heap)
            port = self.ports[d]
            try:
                os.write(port.fd, frame)
            except (BlockingIOError, OSError):
                port.counts["queue_drops"] += 1
                continue
            port.counts["to_host_frames"] += 1
            port.counts["to_host_bytes"] += len(frame)

    def read_tap(self, i: int, now: float) -> None:
        fd = self.ports[i].fd
        for _ in range(READ_BURST):
            try:
                frame = os.read(fd, MAX_FRAME)
            except BlockingIOError:
                return
            except OSError as e:      # the device went away (its namespace was deleted)
                print(f"medium: TAP {self.ports[i].tap} failed: {e}", file=sys.stderr)
                self.sel.unregister(fd)
                return
            self.on_frame(i, frame, now)

    # ------------------------------------------------------------------ control
    def command(self, req: dict) -> dict:
        cmd = req.get("cmd")
        if cmd == "ping":
            return {"ok": True}
        if cmd == "stats":
            return {"ok": True, "queued": len(self.heap), "ports": {
                p.name: {**p.counts, "partitioned": p.partitioned} for p in self.ports}}
        if cmd in ("partition", "heal"):
            names = req.get("ports") or list(self.by_name)
            unknown = [n for n in names if n not in self.by_name]
            if unknown:
                return {"ok": False, "error": f"unknown port(s) {unknown}; "
                                              f"known: {list(self.by_name)}"}
            for n in names:
                self.ports[self.by_name[n]].partitioned = cmd == "partition"
            return {"ok": True}
        if cmd == "set":
            link = Link.from_dict(req.get("link", {}))
            name = req.get("port", "*")
            if name == "*":
                self.link = link
                for p in self.ports:
                    p.link = None
            elif name in self.by_name:
                self.ports[self.by_name[name]].link = link
            else:
                return {"ok": False, "error": f"unknown port {name!r}"}
            return {"ok": True}
        return {"ok": False, "error": f"unknown command {cmd!r}"}

    def on_control(self, conn: socket.socket, buf: bytearray) -> None:
        try:
            data = conn.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:
            self.sel.unregister(conn)
            conn.close()
            return
        buf += data
        while b"\n" in buf:
            line, _, rest = bytes(buf).partition(b"\n")
            buf[:] = rest
            try:
                answer = self.command(json.loads(line))
            except (ValueError, TypeError) as e:
                answer = {"ok": False, "error": f"bad request: {e}"}
            try:
                conn.setblocking(True)
                conn.sendall((json.dumps(answer) + "\n").encode())
                conn.setblocking(False)
            except OSError:
                pass

    # --------------------------------------------------------------------- loop
    def run(self) -> None:
        while self.running:
            now = time.monotonic()
            # at most 1 s, so a stop signal is seen (select is retried after a handler)
            timeout = 1.0 if not self.heap else min(1.0, max(0.0, self.heap[0][0] - now))
            try:
                events = self.sel.select(timeout)
            except InterruptedError:
                continue
            now = time.monotonic()
            for key, _ in events:
                kind, arg = key.data
                if kind == "tap":
                    self.read_tap(arg, now)
                elif kind == "listen":
                    conn, _ = key.fileobj.accept()
                    conn.setblocking(False)
                    self.sel.register(conn, selectors.EVENT_READ, ("conn", bytearray()))
                else:
                    self.on_control(key.fileobj, arg)
            self.deliver_due(time.monotonic())

    def close(self) -> None:
        for p in self.ports:
            if p.fd >= 0:
                os.close(p.fd)
                p.fd = -1
        if self.control_path:
            Path(self.control_path).unlink(missing_ok=True)


class MediumClient:
    """Talks to a running medium over its control socket."""

    def __init__(self, path: str | os.PathLike, timeout_s: float = 5.0):
        self.path, self.timeout_s = str(path), timeout_s

    def call(self, **req) -> dict:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            s.settimeout(self.timeout_s)
            s.connect(self.path)
            s.sendall((json.dumps(req) + "\n").encode())
            buf = b""
            while not buf.endswith(b"\n"):
                chunk = s.recv(65536)
                if not chunk:
                    break
                buf += chunk
        answer = json.loads(buf or b"{}")
        if not answer.get("ok"):
            raise RuntimeError(f"medium: {answer.get('error', 'no answer')}")
        return answer


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m uav_coverage_tools.hosts.medium SPEC.json", file=sys.stderr)
        return 2
    try:   # the harness's death ends the medium too (its TAPs go with it)
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)
    except (OSError, AttributeError):
        pass
    spec = json.loads(Path(argv[0]).read_text())
    medium = Medium(spec)

    def stop(signum, frame):
        medium.running = False

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    try:
        medium.open()
    except OSError as e:
        print(f"medium: cannot create the TAP devices: {e}", file=sys.stderr)
        medium.close()
        return 2
    if spec.get("ready"):
        Path(spec["ready"]).write_text(str(os.getpid()))
    print(f"medium: {len(medium.ports)} ports, link {medium.link.describe()}", flush=True)
    try:
        medium.run()
    finally:
        medium.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
