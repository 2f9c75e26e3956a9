"""12 m/s at the edge of the grid (issue 24): a vehicle that takes off on an edge cell with
the wind toward the near fence (the grid's box + geofence_margin_m 5 m: 7.5 m from the cell's
centre) in 12 m/s with 2.4 m/s gusts and 2 m GNSS noise is landed by its bridge and ends
inside the geofence, every seed; at 8 m/s with 1.6 m/s gusts the same vehicle is not landed.
The bridge core and the multicopter model run in lock-step simulated time on UDP 127.0.0.1
(``mavlink_harness``), so each seed is the same flight on any machine."""
import math

import pytest

from mavlink_harness import CELL_M, PathFeed, make_core, run
from mavlink_peer import SAFE
from uav_mavlink_bridge.vehicle_sim import VehicleSim

HEADING = math.radians(30.0)     # the harness's grid: x along 30 deg
FENCE_X_M = -(0.5 + 1.0) * CELL_M   # the fence's -x side [m along x from cell (0, 0)]


def _edge_flight(seed: int, wind: float, seconds: float):
    """Take off on cell (0, 0), hold it with the wind blowing toward -x (the near fence):
    (peer, core, the smallest x of the reports [m], the reports' last x [m])."""
    toward = (-math.cos(HEADING), -math.sin(HEADING))
    peer = VehicleSim(0, "ardupilot", model="multicopter", params=dict(SAFE["ardupilot"]),
                      wind=(wind * toward[0], wind * toward[1]), gust=0.2 * wind,
                      gps_noise=2.0, seed=seed, position_hz=10.0)
    xs = []
    core = make_core(peer, lockstep=True)
    feed = PathFeed([(0, 0)], period_s=0.5)
    run(core, lambda: not peer.armed and core.phase == "holding", seconds, feed,
        each=lambda c: xs.append(c.position.fx * CELL_M) if c.position else None)
    return peer, core, min(xs), xs[-1]


def _true_x(peer) -> float:
    n, e, _ = peer.body.pos
    return n * math.cos(HEADING) + e * math.sin(HEADING)


@pytest.mark.parametrize("seed", range(6))
def test_at_12_mps_a_vehicle_on_the_edge_is_landed_inside_its_geofence(seed):
    peer, core, _, last_x = _edge_flight(seed, 12.0, 120.0)
    try:
        assert "cannot hold cell (0, 0)" in core.carried_away, core.events
        assert not peer.armed and peer.mode == "LAND" and peer.body.pos[2] == 0.0
        assert core.phase == "holding"
        # it ends inside the fence: where it is and where it last said it was
        assert _true_x(peer) > FENCE_X_M + 1.0, (_true_x(peer), FENCE_X_M)
        assert last_x > FENCE_X_M + 1.0, (last_x, FENCE_X_M)
    finally:
        peer.stop()


@pytest.mark.parametrize("seed", range(2))
def test_at_8_mps_the_same_vehicle_holds_its_edge_cell(seed):
    peer, core, min_x, _ = _edge_flight(seed, 8.0, 120.0)
    try:
        assert not core.carried_away and peer.armed and core.phase == "flying"
        assert min_x > FENCE_X_M + 1.0, (min_x, FENCE_X_M)
    finally:
        peer.stop()
