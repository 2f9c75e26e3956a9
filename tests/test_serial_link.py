"""Issue 15, item 12: the serial ``--mavlink`` form that ``run --help`` shows
(``/dev/ttyUSB0,57600``) works after set-up: pyserial is pinned in the requirements, and the
bridge's transport opens a serial device (a pseudo-terminal here) and hears a HEARTBEAT on it."""
from __future__ import annotations

import os
import time
import tty
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

ROOT = Path(__file__).resolve().parents[1]


def test_pyserial_is_pinned_and_the_help_shows_the_serial_form():
    pins = [ln.split("#")[0].strip() for f in (ROOT / "requirements").glob("*.txt")
            for ln in f.read_text().splitlines()]
    assert any(p.startswith("pyserial==") for p in pins)
    from uav_coverage_tools.cli.main import build_parser

    text = build_parser()._subparsers._group_actions[0].choices["run"].format_help()
    assert "/dev/ttyUSB0,57600" in text


def test_the_bridge_transport_reads_a_heartbeat_over_a_serial_device():
    from uav_mavlink_bridge.link import open_transport

    master, slave = os.openpty()
    tty.setraw(slave)
    link = open_transport(f"{os.ttyname(slave)},57600", 255, 190)
    try:
        peer = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        beat = peer.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR,
                                     mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0).pack(peer)
        got = None
        end = time.monotonic() + 5
        while got is None and time.monotonic() < end:
            os.write(master, beat)
            got = link.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        assert got is not None and got.get_srcSystem() == 1
    finally:
        link.close()
        os.close(master)
        os.close(slave)
