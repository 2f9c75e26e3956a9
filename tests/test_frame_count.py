"""The radio frame counter (hosts.frame_count) on frames built here by the RTPS 2.3 layout: an
SEDP announcement names a user writer's topic, that writer's DATA and HEARTBEAT and an ACKNACK
for it (addressed with INFO_DST) are counted on the topic; the frame's bytes are split over its
submessages; frames going out are read for names but not counted."""
import struct

from uav_coverage_tools.hosts.frame_count import Counter, diff

PEER = bytes(range(1, 13))          # a peer participant's GUID prefix
ME = bytes(range(101, 113))
WRITER = b"\x00\x00\x12\x03"         # a user writer (no key)
SEDP_W = b"\x00\x00\x03\xc2"


def _sub(sid: int, body: bytes, flags: int = 0x01) -> bytes:
    return struct.pack("<BBH", sid, flags, len(body)) + body       # E flag: little endian


def _frame(prefix: bytes, *subs: bytes) -> bytes:
    rtps = b"RTPS\x02\x03\x01\x0f" + prefix + b"".join(subs)
    udp = struct.pack(">HHHH", 7411, 7413, 8 + len(rtps), 0) + rtps
    ip = bytes([0x45, 0, 0, 0, 0, 0, 0, 0, 64, 17, 0, 0]) + bytes(8)
    return bytes(12) + b"\x08\x00" + ip + udp


def _data(writer: bytes, payload: bytes, reader: bytes = bytes(4)) -> bytes:
    return _sub(0x15, struct.pack("<HH", 0, 16) + reader + writer + bytes(8) + payload)


def _param(pid: int, value: bytes) -> bytes:
    value += bytes(-len(value) % 4)
    return struct.pack("<HH", pid, len(value)) + value


def _sedp(prefix: bytes, entity: bytes, topic: str) -> bytes:
    name = topic.encode() + b"\x00"
    plist = (b"\x00\x03\x00\x00" + _param(0x0005, struct.pack("<I", len(name)) + name)
             + _param(0x005A, prefix + entity) + struct.pack("<HH", 1, 0))
    return _data(SEDP_W, plist)


def test_user_traffic_is_counted_on_the_topic_its_announcement_named():
    c = Counter()
    c.frame(_frame(ME, _sedp(ME, WRITER, "rt/uav0/mine")), incoming=False)   # names only
    assert c.frames == 0
    c.frame(_frame(PEER, _sedp(PEER, WRITER, "rt/swarm/intents")), incoming=True)
    hb = _sub(0x07, bytes(4) + WRITER + bytes(20))
    frame = _frame(PEER, _data(WRITER, bytes(40)), hb)
    c.frame(frame, incoming=True)
    ack = _frame(PEER, _sub(0x0E, ME), _sub(0x06, bytes(4) + WRITER + bytes(12)))
    c.frame(ack, incoming=True)
    by = c.report()["by"]
    assert set(by) == {"SEDP|data", "rt/swarm/intents|data", "rt/swarm/intents|heartbeat",
                       "rt/uav0/mine|acknack"}
    data_b, hb_b = by["rt/swarm/intents|data"][1], by["rt/swarm/intents|heartbeat"][1]
    assert abs(data_b + hb_b - len(frame)) <= 1 and data_b > hb_b      # split by size
    assert by["rt/uav0/mine|acknack"] == [1, len(ack)]
    assert c.report()["bytes"] == sum(b for _, b in by.values())


def test_an_unnamed_writer_and_foreign_frames_still_count():
    c = Counter()
    c.frame(_frame(PEER, _data(b"\x00\x00\x44\x02", bytes(8))), incoming=True)
    c.frame(bytes(60), incoming=True)                   # not IPv4
    before = c.report()
    c.frame(_frame(PEER, _data(b"\x00\x01\x00\xc2", bytes(100))), incoming=True)   # SPDP
    by = c.report()["by"]
    assert "user:00004402|data" in by and "other|non-udp" in by
    assert list(diff(c.report(), before)) == ["SPDP|data"]


def test_an_announcement_after_inline_qos_still_names_its_topic():
    name = b"rt/swarm/sync\x00"
    plist = (b"\x00\x03\x00\x00" + _param(0x0005, struct.pack("<I", len(name)) + name)
             + _param(0x005A, PEER + WRITER) + struct.pack("<HH", 1, 0))
    inline = _param(0x0070, bytes(16)) + struct.pack("<HH", 1, 0)     # a key hash, sentinel
    body = struct.pack("<HH", 0, 16) + bytes(4) + SEDP_W + bytes(8) + inline + plist
    c = Counter()
    c.frame(_frame(PEER, _sub(0x15, body, flags=0x03)), incoming=True)   # E and Q flags
    c.frame(_frame(PEER, _data(WRITER, bytes(4))), incoming=True)
    assert "rt/swarm/sync|data" in c.report()["by"]
