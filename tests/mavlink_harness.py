"""Drive the ROS-free bridge core against the test autopilot peer, in this process (the link
is real UDP on 127.0.0.1). Test helper, not a test.

Two clocks: ``run`` ticks the core on ``time.monotonic()`` against a peer flying in its own
thread (``peer.start()``); a core made with ``make_core(peer, lockstep=True)`` and a peer not
started run in simulated time instead: each tick of ``TICK_S`` the core ticks, then the peer
(``VehicleSim.advance``) handles everything the core sent, flies ``TICK_S`` and sends what is
due, and the core's next tick reads all of it (both sides count the datagrams and wait for
the ones still on their way on 127.0.0.1). Nothing depends on how fast the machine is: the
same seeds fly the same flight, and a timeout is simulated seconds."""
from __future__ import annotations

import select
import time

from geodesy_ref import cell_latlon, nearest_cell
from uav_mavlink_bridge.config import BridgeConfig
from uav_mavlink_bridge.core import BridgeCore, SwarmView
from uav_mavlink_bridge.link import MavLink, open_transport

ORIGIN = (47.397742, 8.545594)   # cell (0, 0)'s centre [deg]
CELL_M, HEADING, ALT = 5.0, 30.0, 10.0
TICK_S = 0.01
SIM_T0 = 1000.0   # [s] the simulated clock at the first lock-step tick
WAIT_S = 2.0      # [s, wall] the longest a lock-step side waits for a datagram on its way


class Lockstep:
    """The core's transport in simulated time: it counts what it writes (the peer handles that
    many before it flies on) and, reading, waits for every datagram the peer has sent."""

    def __init__(self, transport, peer):
        self.transport, self.peer = transport, peer
        self.written = self.read = self.ticks = 0

    @property
    def now(self) -> float:
        return SIM_T0 + self.ticks * TICK_S

    def write(self, buf) -> None:
        self.transport.write(buf)
        self.written += 1

    def recv(self):
        if self.read < self.peer.datagrams_out:
            select.select([self.transport.port], [], [], WAIT_S)
        data = self.transport.recv()
        if data:
            self.read += 1
        return data

    def close(self) -> None:
        self.transport.close()


def make_core(peer, logs: list | None = None, lockstep: bool = False, **changes) -> BridgeCore:
    conn = f"udpout:127.0.0.1:{peer.port}"
    settings = dict(connection=conn, origin_lat=ORIGIN[0], origin_lon=ORIGIN[1],
                    cell_size_m=CELL_M, heading_deg=HEADING, altitude_m=ALT,
                    autopilot=peer.autopilot, command_timeout_s=0.25,
                    mission_item_timeout_s=0.25, heartbeat_timeout_s=1.5)
    settings.update(changes)
    cfg = BridgeConfig(**settings)
    transport = open_transport(conn, cfg.system_id, cfg.component_id)
    step = Lockstep(transport, peer) if lockstep else None
    link = MavLink(step or transport, cfg.system_id, cfg.component_id, datagram=True)
    sink = logs if logs is not None else []
    core = BridgeCore(cfg, link, log=lambda level, text: sink.append((level, text)))
    core.lockstep = step
    return core


class PathFeed:
    """Plays a path as /swarm/state would: step k every ``period_s`` [s] on a width x height
    grid; the last state says the mission is over (``done``)."""

    def __init__(self, path, width=6, height=6, period_s=0.15, alive=True):
        self.path, self.w, self.h, self.period, self.alive = list(path), width, height, period_s, alive
        self.t0 = None

    def __call__(self, core: BridgeCore, now: float) -> None:
        if self.t0 is None:
            self.t0 = now
        k = min(int((now - self.t0) / self.period), len(self.path) - 1)
        core.on_state(SwarmView(k, self.w, self.h, k == len(self.path) - 1, self.path[k],
                                self.alive, tuple(self.path[: k + 1])), now)


def run(core: BridgeCore, until, timeout_s: float, feed=None, each=None) -> bool:
    """Tick ``core`` every 10 ms until ``until()`` (True) or ``timeout_s`` (False); in
    simulated time, its peer with it, for a core made with ``lockstep=True``."""
    step = getattr(core, "lockstep", None)
    if step is not None:
        for _ in range(int(round(timeout_s / TICK_S))):
            step.ticks += 1
            now = step.now
            if feed is not None:
                feed(core, now)
            core.tick(now)
            step.peer.advance(now, expect=step.written, wait_s=WAIT_S)
            if each is not None:
                each(core)
            if until():
                return True
        return False
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        now = time.monotonic()
        if feed is not None:
            feed(core, now)
        core.tick(now)
        if each is not None:
            each(core)
        if until():
            return True
        time.sleep(TICK_S)
    return False


def dedup(cells):
    return [tuple(c) for i, c in enumerate(cells) if i == 0 or tuple(c) != tuple(cells[i - 1])]


def setpoint_cells(setpoints, width=6, height=6, margin=0, tol_m=0.1):
    """The cell of every setpoint (asserting it lies within ``tol_m`` of that cell's centre,
    computed independently), and the worst distance [m]. ``margin`` [cells] widens the grid
    searched, so a target outside it would be found (and fail the caller's check)."""
    centres = {(x, y): cell_latlon(ORIGIN, CELL_M, HEADING, x, y)
               for x in range(-margin, width + margin) for y in range(-margin, height + margin)}
    cells, worst = [], 0.0
    for sp in setpoints:
        cell, d = nearest_cell(centres, (sp["lat"], sp["lon"]))
        assert d < tol_m, f"setpoint {sp} is {d:.3f} m from the nearest cell centre {cell}"
        cells.append(cell)
        worst = max(worst, d)
    return cells, worst


def flown(core: BridgeCore, last_cell) -> bool:
    return core.phase == "flying" and core.arrived and core.target == tuple(last_cell)
