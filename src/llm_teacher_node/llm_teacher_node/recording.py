"""What the teacher node records: one rosbag2 bag (MCAP) per node run under ``bag_dir``.

The bag holds the topics the student is trained from, as the CDR bytes that came over DDS:
``/swarm/state`` (AgentStates), ``/swarm/intents`` (every Intent heard, as the chain carries
it), ``/swarm/intent_values`` (the same intents with the values and reasons of every candidate:
the teacher's own, and the policy nodes' that publish them) and ``/swarm/status``; beside them in the bag folder,
``teacher_traces.jsonl`` (one line per decision: tries, errors, tokens, dollars, seconds).
On close (SIGINT, SIGTERM, the end) the MCAP summary and ``metadata.yaml`` are written, the
mission's costs stored in its ``custom_data``.

What a SIGKILL can lose is bounded: a chunk is written out once it holds ``chunk_kib`` KiB or
is ``flush_s`` old, and the trace lines are flushed one by one. On the next start every cut
bag under ``bag_dir`` is recovered in place (``bags.recover``) before the new bag opens beside
it; ``bags.reader.read_mission(bag_dir)`` reads the parts back as one mission. Several teacher
nodes (each teaching some of the UAVs) may share one ``bag_dir``: a writer holds the lock file
``bag_dir/.<bag>.lock`` while it writes, and a bag whose lock is held is never "recovered".
"""
from __future__ import annotations

import fcntl
import json
import os
import time
from pathlib import Path
from typing import Callable, Optional

from uav_coverage_core.bags import MissionBagWriter, needs_recovery, recover_bag
from uav_coverage_core.bags.recover import RecoveryReport
from uav_coverage_core.bags.typestore import INTENT_TYPE, mission_typestore
from uav_coverage_core.topics import INTENT_VALUES_TOPIC
from uav_coverage_core.teacher.factory import trace_line

TRACES_FILE = "teacher_traces.jsonl"


def new_bag_name() -> str:
    """``teacher_<UTC date-time>_<pid>``: sorts in start order, unique per process."""
    return time.strftime("teacher_%Y%m%d-%H%M%S", time.gmtime()) + f"_{os.getpid()}"


class MissionRecording:
    """The bag of this node run. ``msg_dir``: the interface package's ``.msg`` folder (the
    definitions stored in the bag); ``log``: a function taking one line."""

    def __init__(self, bag_dir: str | Path, msg_dir: Path, *, chunk_kib: int, flush_s: float,
                 custom_data: dict[str, str], log: Callable[[str], None]):
        root = Path(bag_dir)
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ValueError(f"parameter 'bag_dir': cannot create {root}: "
                             f"{e.strerror or e}") from None
        self.recovered = recover_cut_bags(root, log)
        self.path = root / new_bag_name()
        self._lock = _try_lock(lock_path(self.path))
        self.bag = MissionBagWriter(self.path, typestore=mission_typestore(msg_dir),
                                    chunk_size=int(chunk_kib) * 1024, flush_s=float(flush_s),
                                    custom_data=custom_data)
        # the intents with their values (the chain's own carry none, to spare the radio)
        self.bag.add_connection(INTENT_VALUES_TOPIC, INTENT_TYPE)
        self._traces = open(self.path / TRACES_FILE, "a", encoding="utf-8")

    def write(self, topic: str, data: bytes, t_ns: int) -> None:
        """One message of a mission topic, as received (CDR bytes), at ``t_ns`` [ns since
        the epoch]."""
        if not self.bag.closed:
            self.bag.write(topic, None, data, t_ns)

    def trace(self, trace) -> None:
        """One decision's ``TeacherTrace``, flushed at once."""
        if not self._traces.closed:
            self._traces.write(trace_line(trace) + "\n")
            self._traces.flush()

    def tick(self) -> None:
        """From a timer: write out a chunk older than ``flush_s``."""
        if not self.bag.closed:
            self.bag.tick()

    @property
    def counts(self) -> dict[str, int]:
        return dict(self.bag.counts)

    def close(self, report: dict) -> None:
        """Store the mission's teacher sums, then close the bag (metadata.yaml) and traces."""
        if not self.bag.closed:
            self.bag.set_custom_data("teacher_costs", json.dumps(report, sort_keys=True))
            self.bag.close()
        if not self._traces.closed:
            self._traces.close()
        if self._lock is not None:
            lock_path(self.path).unlink(missing_ok=True)
            self._lock.close()
            self._lock = None


def lock_path(bag: Path) -> Path:
    """The lock file a writer holds beside its bag folder."""
    return bag.parent / f".{bag.name}.lock"


def _try_lock(path: Path):
    """The open, exclusively locked file at ``path``; None when another process holds it."""
    f = open(path, "a")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        return None
    return f


def recover_cut_bags(root: Path, log: Callable[[str], None]) -> list[RecoveryReport]:
    """Recover in place every bag under ``root`` that a killed writer left without
    metadata.yaml; bags whose writer still holds its lock are left alone."""
    found = [root] if needs_recovery(root) else []
    found += [d for d in sorted(root.rglob("*")) if d.is_dir() and needs_recovery(d)]
    reports = []
    for bag in found:
        lock: Optional[object] = _try_lock(lock_path(bag))
        if lock is None:
            log(f"{bag}: being written by a running node; left as it is")
            continue
        try:
            reports.append(recover_bag(bag))
            log(reports[-1].line())
        finally:
            lock_path(bag).unlink(missing_ok=True)
            lock.close()
    return reports
