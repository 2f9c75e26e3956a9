"""Recover a mission bag whose recorder was killed (SIGKILL, power loss): no metadata.yaml, an
MCAP file cut off mid-record. The ``mcap`` package's ``StreamReader`` reads the file record by
record up to the cut; every message of the complete chunks (schemas and channels included)
is written again into a readable bag with the same topics, types, QoS and timestamps.

``recover_bag(bag_dir)`` repairs the bag in place: the cut file is kept beside it as
``<name>.mcap.truncated`` (or deleted), and ``bag_dir`` becomes a complete bag.
"""
from __future__ import annotations

import shutil
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2.metadata import parse_qos

from .typestore import typestore_from_schemas

TRUNCATED_SUFFIX = ".truncated"


@dataclass
class McapScan:
    """What could be read from one MCAP file, in file order.

    schemas:  {schema id: (message type, encoding, definition text)}
    channels: {channel id: (topic, schema id, message encoding, metadata dict)}
    messages: [(channel id, log time [ns since the epoch], CDR bytes)]
    complete: the footer was reached (the file was closed properly).
    error:    why reading stopped before the footer ("" when complete).
    bytes_total: the file's size [bytes].
    """

    path: Path
    schemas: dict[int, tuple[str, str, str]] = field(default_factory=dict)
    channels: dict[int, tuple[str, int, str, dict]] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)
    complete: bool = False
    error: str = ""
    bytes_total: int = 0

    def topic_of(self, channel_id: int) -> str:
        return self.channels[channel_id][0]

    def msgtype_of(self, channel_id: int) -> str:
        return self.schemas[self.channels[channel_id][1]][0]

    def typestore(self):
        """A Jazzy typestore with the types whose definitions the file holds."""
        return typestore_from_schemas({name: text for name, enc, text in self.schemas.values()
                                       if enc == "ros2msg"})


def scan_mcap(path: str | Path) -> McapScan:
    """Read ``path`` with ``mcap``'s StreamReader until its footer or the point it breaks."""
    path = Path(path)
    scan = McapScan(path, bytes_total=path.stat().st_size)
    with path.open("rb") as f:
        try:
            for rec in StreamReader(f, record_size_limit=scan.bytes_total + 1).records:
                if isinstance(rec, Schema):
                    scan.schemas[rec.id] = (rec.name, rec.encoding, rec.data.decode())
                elif isinstance(rec, Channel):
                    scan.channels[rec.id] = (rec.topic, rec.schema_id, rec.message_encoding,
                                             dict(rec.metadata))
                elif isinstance(rec, Message):
                    scan.messages.append((rec.channel_id, rec.log_time, bytes(rec.data)))
                elif isinstance(rec, Footer):
                    scan.complete = True
        except (McapError, struct.error, EOFError, ValueError, IndexError, KeyError) as e:
            scan.error = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
    # a message whose channel or schema record was lost cannot be typed: drop it
    scan.messages = [m for m in scan.messages if m[0] in scan.channels
                     and scan.channels[m[0]][1] in scan.schemas]
    return scan


@dataclass
class RecoveryReport:
    """The outcome of ``recover_bag``: messages rewritten (per topic), whether the source had
    been closed properly after all, and where reading stopped."""

    source: list[Path]
    bag: Path
    messages: int
    per_topic: dict[str, int]
    complete: bool
    error: str

    def line(self) -> str:
        topics = ", ".join(f"{t}: {n}" for t, n in sorted(self.per_topic.items())) or "none"
        how = "complete file" if self.complete else f"cut off ({self.error or 'no footer'})"
        return f"recovered {self.messages} messages into {self.bag} [{topics}]; source {how}"


def needs_recovery(bag_dir: str | Path) -> bool:
    """A folder with MCAP files but no metadata.yaml (a recorder that never closed)."""
    d = Path(bag_dir)
    return d.is_dir() and not (d / "metadata.yaml").exists() and any(d.glob("*.mcap"))


def _write_bag(scans: list[McapScan], dst: Path) -> tuple[int, dict[str, int]]:
    from .writer import MissionBagWriter, qos_profile

    schemas: dict[str, str] = {}
    for s in scans:
        schemas.update({name: text for name, enc, text in s.schemas.values() if enc == "ros2msg"})
    store = typestore_from_schemas(schemas)
    rows = []   # (t_ns, topic, msgtype, qos, data)
    for s in scans:
        offered = {}
        for cid, (topic, _, _, meta) in s.channels.items():
            try:
                offered[cid] = parse_qos(meta.get("offered_qos_profiles", "")) or [qos_profile()]
            except Exception:  # noqa: BLE001 - a damaged QoS string must not stop a recovery
                offered[cid] = [qos_profile()]
        for cid, t, data in s.messages:
            rows.append((t, s.topic_of(cid), s.msgtype_of(cid), offered[cid], data))
    rows.sort(key=lambda r: r[0])    # stable: equal stamps keep their file order
    per_topic: dict[str, int] = {}
    with MissionBagWriter(dst, connections=(), typestore=store) as bag:
        for t, topic, msgtype, qos, data in rows:
            if topic not in bag.topics:
                bag.add_connection(topic, msgtype, qos=qos)
            elif bag.topics[topic] != msgtype:
                continue     # a second type on one topic: not a mission bag's; keep the first
            bag.write(topic, msgtype, data, t)
            per_topic[topic] = per_topic.get(topic, 0) + 1
    return sum(per_topic.values()), per_topic


def recover_bag(src: str | Path, dst: Optional[str | Path] = None, *,
                keep_truncated: bool = True) -> RecoveryReport:
    """Rewrite the readable part of the cut MCAP file(s) of bag folder ``src`` (or one
    ``.mcap`` file) as a complete bag.

    dst: a new bag folder (must not exist); the source is left as it is. None: repair ``src``
         in place (the cut files renamed to ``*.mcap.truncated``, or deleted when
         ``keep_truncated`` is False).
    """
    src = Path(src)
    if src.is_file():
        files, folder = [src], src.parent
    elif src.is_dir():
        files, folder = sorted(src.glob("*.mcap")), src
    else:
        raise FileNotFoundError(f"no bag at {src}: give a bag folder or an .mcap file")
    if not files:
        raise FileNotFoundError(f"no .mcap file in {src}: nothing to recover")
    if dst is None and (folder / "metadata.yaml").exists():
        raise ValueError(f"{folder} has a metadata.yaml: it is a complete bag, not one to "
                         "recover in place (pass dst= to copy it)")
    scans = [scan_mcap(f) for f in files]
    complete = all(s.complete for s in scans)
    error = "; ".join(f"{s.path.name}: {s.error}" for s in scans if s.error)
    if dst is not None:
        n, per_topic = _write_bag(scans, Path(dst))
        return RecoveryReport(files, Path(dst), n, per_topic, complete, error)
    # in place: write next to it, then swap, so a crash here never loses the cut file
    tmp_parent = folder.parent / f".{folder.name}.recovering"
    if tmp_parent.exists():
        shutil.rmtree(tmp_parent)
    tmp = tmp_parent / folder.name          # same folder name: same .mcap name inside
    n, per_topic = _write_bag(scans, tmp)
    for f in files:
        if keep_truncated:
            f.rename(f.with_name(f.name + TRUNCATED_SUFFIX))
        else:
            f.unlink()
    for item in tmp.iterdir():
        item.rename(folder / item.name)
    shutil.rmtree(tmp_parent)
    return RecoveryReport(files, folder, n, per_topic, complete, error)


def recover_all(root: str | Path, **kwargs) -> list[RecoveryReport]:
    """Repair in place every bag folder under ``root`` (itself included) that
    ``needs_recovery``; what a recorder calls on its output folder before it starts."""
    root = Path(root)
    found = [root] if needs_recovery(root) else []
    if root.is_dir():
        found += [d for d in sorted(root.rglob("*")) if d.is_dir() and needs_recovery(d)]
    return [recover_bag(d, **kwargs) for d in found]


def merge_bags(folders, dst: str | Path) -> tuple[int, dict[str, int]]:
    """Write every message of the .mcap files of bag ``folders`` (complete or cut, e.g. the
    parts of a restarted recorder) into one new complete bag ``dst``, in time order:
    ``(messages, {topic: count})``."""
    scans = [scan_mcap(f) for d in folders for f in sorted(Path(d).glob("*.mcap"))]
    if not scans:
        raise FileNotFoundError(f"no .mcap file in {', '.join(map(str, folders))}")
    return _write_bag(scans, Path(dst))
