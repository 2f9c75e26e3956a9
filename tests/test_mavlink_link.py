"""Link safety of the bridge core (ROS-free) against the test autopilot peer on UDP 127.0.0.1:
a heartbeat timeout leads to a hold command within the timeout and no more moves; garbage on
the link (random bytes, bad CRC, unknown ids, truncated packets, foreign systems, nonsense
positions, unexpected protocol packets) is counted and survived."""
import random

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from mavlink_harness import PathFeed, dedup, flown, make_core, run, setpoint_cells
from mavlink_peer import AutopilotPeer
from uav_mavlink_bridge.link import MavLink

PATH = [(0, 0), (1, 0), (2, 1), (3, 1), (3, 2)]
LATER = PATH + [(4, 2), (4, 3), (5, 3)]   # cells the simulator still sends after the loss


@pytest.mark.parametrize("autopilot,hold", [("ardupilot", (1.0, 17.0, 0.0)),   # BRAKE
                                            ("px4", (1.0, 4.0, 3.0))])         # AUTO LOITER
def test_link_loss_commands_a_hold_within_the_timeout(autopilot, hold):
    peer = AutopilotPeer(0, autopilot=autopilot).start()
    try:
        core = make_core(peer, heartbeat_timeout_s=1.5)
        assert run(core, lambda: flown(core, PATH[-1]), 15, PathFeed(PATH))
        peer.heartbeats = False                          # the vehicle goes silent
        hb_before = peer.hb_out_t
        feed = PathFeed(LATER, period_s=0.1)

        def hold_seen():
            return any(c["command"] == M.MAV_CMD_DO_SET_MODE and c["params"][:3] == hold
                       for c in peer.commands)
        assert run(core, hold_seen, 4, feed), core.phase
        t_last_hb = peer.hb_out_t
        assert t_last_hb is not None and t_last_hb >= hb_before
        t_hold = next(c["t"] for c in peer.commands if c["params"][:3] == hold)
        assert 1.5 <= t_hold - t_last_hb <= 1.5 + 0.15, t_hold - t_last_hb
        assert core.link_lost and core.phase == "holding"
        assert [e for e in core.events if e[0] == "link_lost"]
        run(core, lambda: False, 0.8, feed)              # cells keep coming: none is flown
        assert all(s["t"] < t_hold for s in peer.setpoints)
        assert peer.mode == ("BRAKE" if autopilot == "ardupilot" else "HOLD")
    finally:
        peer.stop()


def test_garbage_on_the_link_is_counted_and_survived():
    peer = AutopilotPeer(0).start()
    try:
        core = make_core(peer)
        sent = []
        positions = []

        def inject(c):
            if c.position is not None:
                positions.append((c.position.fx, c.position.fy))
            if c.phase != "connecting" and len(sent) < 400:
                sent.append(peer.send_garbage())
        assert run(core, lambda: flown(core, PATH[-1]), 20, PathFeed(PATH), each=inject)
        run(core, lambda: False, 0.2)            # take in what is still on its way
        s = core.link.stats
        rounds = len(sent)
        assert rounds >= 50 and sum(sent) == 9 * rounds
        assert s.malformed >= 4 * rounds         # random bytes, bad CRC, unknown id, truncated
        assert s.unknown_id >= rounds and s.truncated >= rounds and s.bad_data >= rounds
        assert s.foreign >= rounds               # a heartbeat from system 77
        # a position at lat 214 deg, a MISSION_REQUEST_INT and a COMMAND_ACK out of the blue
        # (a stray ack arriving while a DO_SET_MODE waits is taken as its answer)
        assert s.unexpected >= 3 * rounds - 5
        assert s.handler_errors == 0
        assert all(-1 < fx < 6 and -1 < fy < 6 for fx, fy in positions)
        cells, _ = setpoint_cells(peer.setpoints)
        assert dedup(cells) == dedup(PATH)
    finally:
        peer.stop()


class _Datagrams:
    """A transport that hands out a fixed list of datagrams."""

    def __init__(self, grams):
        self.grams = list(grams)

    def recv(self):
        return self.grams.pop(0) if self.grams else b""

    def write(self, buf):
        pass


def test_parser_never_loses_a_good_packet_to_a_bad_datagram():
    rng = random.Random(5)
    enc = M.MAVLink(None, srcSystem=1, srcComponent=1)
    grams, good = [], 0
    for i in range(3000):
        junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 120)))
        if i % 3 == 0:
            junk = bytes([rng.choice((0xFD, 0xFE))]) + junk     # looks like a packet start
        grams.append(junk)
        if i % 10 == 0:
            grams.append(enc.heartbeat_encode(2, 3, 0, 0, 0).pack(enc))
            good += 1
    link = MavLink(_Datagrams(grams), 255, 190, datagram=True)
    got = []
    while link.transport.grams:
        got += link.poll()
    assert [m.get_type() for m in got].count("HEARTBEAT") == good == 300
    assert link.stats.bad_data + link.stats.truncated + link.stats.unknown_id >= 2000
