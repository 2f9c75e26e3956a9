"""Helpers shared by the tests that start ROS processes."""
from __future__ import annotations

import os
import signal
from pathlib import Path


def processes_mentioning(text: str) -> list[str]:
    """``pid: command line`` of every other process whose command line contains ``text``."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if text in cmd and int(pid) != os.getpid():
            found.append(f"{pid}: {cmd[:200]}")
    return found


def sigint_as_in_a_terminal() -> None:
    """``preexec_fn`` for a command that a test interrupts: SIGINT at its default, as a command
    typed in a terminal has it. A shell's ``&`` without job control (a CI script, ``nohup ...
    &``) starts its children with SIGINT ignored and Python keeps it so, so a Ctrl-C test run
    from such a shell would see the interrupt lost (the mission runs to its end, exit 0)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def bag_messages(bag, topic: str) -> list:
    """Every message of ``topic`` in the mission bag ``bag``, deserialized, in bag order."""
    from rosbags.highlevel import AnyReader
    from uav_coverage_core.bags.typestore import mission_typestore

    with AnyReader([Path(bag)], default_typestore=mission_typestore()) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [reader.deserialize(d, c.msgtype) for c, _, d in reader.messages(conns)]
