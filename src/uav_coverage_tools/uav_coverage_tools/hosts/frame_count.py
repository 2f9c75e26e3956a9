"""What a host's radio receives, counted by DDS topic and RTPS submessage kind.

Run inside one namespace (``python -m uav_coverage_tools.hosts.frame_count --iface radio0
--out counts.json``): a raw packet socket reads every frame of the interface; each incoming
frame's bytes (as ``rx_bytes`` counts them) are split over its RTPS submessages (DATA,
DATA_FRAG, HEARTBEAT, ACKNACK, GAP, ...) in proportion to their sizes, headers included, and
each submessage is put on the topic of the writer it concerns: a builtin endpoint by its
well-known id (SPDP participant announcements, SEDP endpoint announcements, liveliness), a
user writer by the topic its SEDP announcement named (announcements going out are read too, so
an ACKNACK for this host's own writer is named). The totals are rewritten to ``--out`` every
half second, so a caller diffs two readings for a window (``bench --suite swarm --frames``).

Written here rather than taken from a library: the RTPS 2.x wire layout (OMG DDSI-RTPS 2.3,
section 9.4) is all it needs, and a capture library (scapy, pyshark) would bring a dependency
and a dissector of its own for a few fields. Linux only (AF_PACKET), root (a raw socket)."""
from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import struct
import time
from collections import defaultdict
from pathlib import Path

ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4
KINDS = {0x15: "data", 0x16: "data_frag", 0x07: "heartbeat", 0x06: "acknack", 0x08: "gap",
         0x13: "heartbeat_frag", 0x12: "nack_frag"}
INFO = {0x01: "pad", 0x09: "info_ts", 0x0e: "info_dst", 0x0c: "info_src", 0x0f: "info_reply"}
BUILTIN = {b"\x00\x01\x00\xc2": "SPDP", b"\x00\x01\x00\xc7": "SPDP",
           b"\x00\x00\x03\xc2": "SEDP", b"\x00\x00\x03\xc7": "SEDP",
           b"\x00\x00\x04\xc2": "SEDP", b"\x00\x00\x04\xc7": "SEDP",
           b"\x00\x02\x00\xc2": "liveliness", b"\x00\x02\x00\xc7": "liveliness",
           b"\x00\x03\x00\xc3": "type_lookup", b"\x00\x03\x00\xc4": "type_lookup",
           b"\x00\x03\x01\xc3": "type_lookup", b"\x00\x03\x01\xc4": "type_lookup"}
PID_TOPIC_NAME, PID_ENDPOINT_GUID, PID_SENTINEL = 0x0005, 0x005A, 0x0001


def _params(buf: bytes, i: int, little: bool):
    """``(pid, value, offset after it)`` of each parameter of the list at ``buf[i:]``, the
    sentinel last."""
    fmt = "<HH" if little else ">HH"
    while i + 4 <= len(buf):
        pid, n = struct.unpack_from(fmt, buf, i)
        i += 4 + n
        yield pid, buf[i - n:i], i
        if pid == PID_SENTINEL:
            return


def _sedp_topic(payload: bytes):
    """``(endpoint GUID, topic name)`` of an SEDP announcement's parameter list, or None."""
    if len(payload) < 4:
        return None
    little = payload[1] in (0x01, 0x03)     # CDR_LE / PL_CDR_LE
    guid, topic = None, None
    for pid, value, _ in _params(payload, 4, little):
        if pid == PID_TOPIC_NAME and len(value) >= 4:
            size = struct.unpack_from("<I" if little else ">I", value)[0]
            topic = value[4:4 + size].rstrip(b"\x00").decode("utf-8", "replace")
        elif pid == PID_ENDPOINT_GUID and len(value) >= 16:
            guid = bytes(value[:16])
    return (guid, topic) if guid and topic else None


class Counter:
    def __init__(self):
        self.topics: dict[bytes, str] = {}       # GUID (prefix + entity) -> topic
        self.by: dict[str, list] = defaultdict(lambda: [0, 0])   # "topic|kind" -> frames, bytes
        self.frames = self.bytes = 0
        self.own = b""                           # this host's participant (frames going out)

    def name(self, prefix: bytes, entity: bytes) -> str:
        if entity in BUILTIN:
            return BUILTIN[entity]
        return self.topics.get(prefix + entity, f"user:{entity.hex()}")

    def frame(self, data: bytes, incoming: bool) -> None:
        if len(data) < 14 + 20 + 8 + 20 or data[12:14] != b"\x08\x00" or data[23] != 17:
            if incoming:
                self._add("other|non-udp", len(data), 1)
            return
        ihl = (data[14] & 0x0F) * 4
        rtps = data[14 + ihl + 8:]
        if rtps[:4] != b"RTPS":
            if incoming:
                self._add("other|udp", len(data), 1)
            return
        src = dst = bytes(rtps[8:20])
        if not incoming:
            self.own = src
        parts: list[tuple[str, int]] = []
        i = 20
        while i + 4 <= len(rtps):
            sid, flags = rtps[i], rtps[i + 1]
            n = struct.unpack_from("<H" if flags & 1 else ">H", rtps, i + 2)[0]
            body = rtps[i + 4:i + 4 + n] if n else rtps[i + 4:]
            kind = KINDS.get(sid)
            if sid == 0x0E and len(body) >= 12:
                dst = bytes(body[:12])
            elif kind is not None and len(body) >= 8:
                ids = body[4:12] if sid in (0x15, 0x16) else body[0:8]
                writer = bytes(ids[4:])
                # an ACKNACK/NACK_FRAG concerns the receiver's writer (INFO_DST names the
                # receiver; without it, this host); the rest the sender's
                owner = src if sid not in (0x06, 0x12) else (
                    dst if dst != src else self.own or dst)
                topic = self.name(owner, writer)
                if sid == 0x15 and topic == "SEDP":
                    self._learn(body, flags)
                parts.append((f"{topic}|{kind}", 4 + len(body)))
            if n == 0:
                break
            i += 4 + n
        if not incoming:
            return
        total = sum(s for _, s in parts) or 1
        if not parts:
            self._add("RTPS|info-only", len(data), 1)
        for key, size in parts:
            self._add(key, len(data) * size / total, 1 / len(parts))

    def _learn(self, body: bytes, flags: int) -> None:
        to_qos = struct.unpack_from("<H" if flags & 1 else ">H", body, 2)[0]
        start = 4 + to_qos
        if flags & 0x02:      # inline QoS: skip its parameter list
            for _, _, start in _params(body, start, bool(flags & 1)):
                pass
        found = _sedp_topic(bytes(body[start:]))
        if found is not None:
            self.topics[found[0]] = found[1]

    def _add(self, key: str, nbytes: float, frames: float) -> None:
        c = self.by[key]
        c[0] += frames
        c[1] += nbytes
        self.frames += frames
        self.bytes += nbytes

    def report(self) -> dict:
        return {"frames": round(self.frames), "bytes": round(self.bytes),
                "by": {k: [round(f, 2), round(b)] for k, (f, b) in sorted(self.by.items())}}


def read_counts(path: Path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {"frames": 0, "bytes": 0, "by": {}}


def diff(later: dict, earlier: dict) -> dict:
    """``later - earlier`` of two readings, by key: ``{key: bytes}``."""
    out = {}
    for k, (_, b) in later.get("by", {}).items():
        d = b - earlier.get("by", {}).get(k, [0, 0])[1]
        if d:
            out[k] = d
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--iface", required=True, help="interface to read (e.g. radio0)")
    ap.add_argument("--out", required=True, type=Path, help="JSON file of the totals")
    args = ap.parse_args(argv)
    s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    s.bind((args.iface, 0))
    s.settimeout(0.5)
    c, stop = Counter(), []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.append(1))
    last = 0.0

    def write():
        tmp = args.out.with_suffix(".tmp")
        tmp.write_text(json.dumps(c.report()))
        os.replace(tmp, args.out)

    while not stop:
        try:
            data, addr = s.recvfrom(65535)
            c.frame(data, incoming=addr[2] != PACKET_OUTGOING)
        except socket.timeout:
            pass
        except InterruptedError:
            continue
        if time.monotonic() - last >= 0.5:
            write()
            last = time.monotonic()
    write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
