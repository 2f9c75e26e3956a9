"""Arrival that fits the vehicle, and a vehicle that cannot hold its cell (issue 24): the
bridge core against the multicopter vehicle model on UDP 127.0.0.1 (real pymavlink both
ways), and the arrival window on its own with noisy reports. The core and the vehicle run in
lock-step simulated time (``mavlink_harness``: ``make_core(lockstep=True)``, the vehicle not
started): seeded, each flight is the same flight on a loaded machine as on an idle one."""
import math
import random
import re

import pytest

from mavlink_harness import ALT, PathFeed, flown, make_core, run
from mavlink_peer import SAFE
from uav_mavlink_bridge.arrival import ArrivalWindow, HoldWatch
from uav_mavlink_bridge.vehicle_sim import VehicleSim


def _vehicle(autopilot="ardupilot", params=None, **kw):
    kw.setdefault("position_hz", 10.0)
    return VehicleSim(0, autopilot, model="multicopter", params={**SAFE[autopilot], **(params or {})},
                      **kw)          # not started: run() advances it in simulated time


def _noisy(rng, centre, sigma, n):
    return [(centre[0] + rng.gauss(0, sigma), centre[1] + rng.gauss(0, sigma),
             ALT + rng.gauss(0, 0.3 * sigma)) for _ in range(n)]


def _windows(reports, rate_hz=5.0, window_s=1.0):
    """(single-report verdicts, window verdicts) of a stream of (x, y, alt) reports [m]."""
    w = ArrivalWindow(window_s)
    single, windowed = [], []
    for k, (x, y, a) in enumerate(reports):
        w.add(k / rate_hz, x, y, a)
        single.append(math.hypot(x, y) <= R and abs(a - ALT) <= R)
        windowed.append(w.arrived(lambda m: math.hypot(*m), ALT, R))
    return single, windowed


R = 2.0      # [m] the tolerance: WPNAV_RADIUS 200 cm


def test_a_held_vehicle_at_0_8_radius_with_noise_arrives_on_the_window():
    rng = random.Random(1)
    reports = _noisy(rng, (0.8 * R, 0.0), 0.4 * R, 200)
    single, windowed = _windows(reports)
    assert not any(windowed[:2])          # fewer than 3 reports decide nothing
    assert windowed.index(True) <= 6      # arrived within the first window and a half
    # (once is enough: the bridge's arrived_step keeps the step); and it mostly stays so,
    # more than one report alone would say
    assert sum(windowed[5:]) / len(windowed[5:]) > max(0.8, sum(single[5:]) / len(single[5:]))


def test_a_drifting_vehicle_is_never_arrived_although_single_reports_fall_inside():
    rng = random.Random(2)
    reports = _noisy(rng, (1.5 * R, 0.0), 0.4 * R, 300)
    single, windowed = _windows(reports)
    assert any(single)                    # noise puts single reports inside the radius
    assert not any(windowed)              # the window's mean never is
    # carried across: a vehicle moving at 2 m/s through the cell (reports 5 Hz) is not held
    passing = [(-6.0 + 0.4 * k, 0.0, ALT) for k in range(31)]
    assert not any(_windows(passing, window_s=1.0)[1][:8])


def test_hold_watch_tells_carried_away_from_flying_back():
    w = HoldWatch(limit_m=3.0, window_s=2.0)
    for k in range(30):                   # flying to a new cell 5 m away: distance shrinks
        w.add(k * 0.1, 5.0 - 0.15 * k)
        assert not w.carried_away()
    w.reset(10.0)                         # a new target: braking from the last move first
    for k in range(20):                   # 2 s moving away at 1 m/s: not watched yet
        w.add(10.0 + k * 0.1, 4.0 + 0.1 * k)
        assert not w.carried_away()
    for k in range(20, 45):               # still carried off at 1 m/s after that
        w.add(10.0 + k * 0.1, 4.0 + 0.1 * k)
    assert w.carried_away()


@pytest.mark.parametrize("autopilot,want,needle", [
    ("ardupilot", 2.0, "arrival tolerance 2 m from WPNAV_RADIUS"),
    ("px4", 2.5, "NAV_ACC_RAD = 10 m is more than half a cell: arrival tolerance clipped to 2.5 m")])
def test_the_tolerance_is_the_vehicles_own_radius_at_most_half_a_cell(autopilot, want, needle):
    peer = _vehicle(autopilot)
    logs = []
    try:
        core = make_core(peer, logs, lockstep=True)
        feed = PathFeed([(0, 0), (1, 0)], period_s=0.5)
        assert run(core, lambda: flown(core, (1, 0)), 40, feed), (core.phase, logs[-5:])
        assert core.tolerance_m == pytest.approx(want)
        assert [t for _, t in logs if needle in t], logs
        reads = [k for _, k in peer.rx_log if k == "PARAM_REQUEST_READ"]
        assert len(reads) >= 1 + (3 if autopilot == "ardupilot" else 4)
    finally:
        peer.stop()


def test_no_radius_answer_keeps_arrival_tolerance_m():
    peer = _vehicle()
    del peer.params["WPNAV_RADIUS"]           # a firmware without it: not answered
    logs = []
    try:
        core = make_core(peer, logs, lockstep=True, arrival_tolerance_m=1.5,
                         command_timeout_s=0.1)
        assert run(core, lambda: any("not answered" in t for _, t in logs), 20,
                   PathFeed([(0, 0)]))
        assert core.tolerance_m == 1.5
    finally:
        peer.stop()


def test_a_vehicle_in_wind_it_cannot_fly_is_landed_and_reported_with_the_wind():
    """12 m/s with 2.4 m/s gusts is beyond the model's airframe (sim_air_max 13) much of the
    time: carried off its cell, the bridge names the wind the vehicle reported, takes it down
    to 2 m over its cell (the wind drops toward the ground) and puts it in LAND; it lands near
    its cell, well inside the geofence (the grid + 5 m)."""
    peer = _vehicle(gust=2.4, gps_noise=1.0, seed=4)
    logs = []
    try:
        core = make_core(peer, logs, lockstep=True)
        path = [(0, 0), (1, 1)]
        feed = PathFeed(path, period_s=0.5)
        assert run(core, lambda: flown(core, path[-1]), 40, feed), (core.phase, logs[-5:])
        goal = list(peer.body.goal)
        peer.wind = (-12.0 * math.cos(math.radians(30)), -12.0 * math.sin(math.radians(30)))
        assert run(core, lambda: bool(core.carried_away), 30, feed), logs[-5:]
        line = core.carried_away
        assert "cannot hold cell (1, 1)" in line and "mode LAND" in line, line
        m = re.search(r", wind ([0-9.]+) m/s from ([0-9]+) deg \(the vehicle's estimate", line)
        assert m, line
        speed, frm = float(m.group(1)), float(m.group(2))
        assert 8.0 < speed < 17.0 and abs((frm - 30.0 + 180) % 360 - 180) < 25, line
        assert [k for k, _ in core.events].count("cannot_hold") == 1
        assert run(core, lambda: not peer.armed, 60, feed), (peer.mode, peer.body.pos)
        assert peer.mode == "LAND" and peer.body.pos[2] == 0.0
        assert math.dist(peer.body.pos[:2], goal[:2]) < 10.0, (peer.body.pos, goal)
        assert core.phase == "holding" and not core.arrived
    finally:
        peer.stop()


def test_a_vehicle_that_holds_8_mps_with_gusts_and_2_m_noise_is_not_landed():
    peer = _vehicle(gust=1.6, gps_noise=2.0, seed=5, wind=(0.0, 8.0))
    logs = []
    try:
        core = make_core(peer, logs, lockstep=True)
        path = [(0, 0), (1, 0), (1, 1)]
        feed = PathFeed(path, period_s=2.0)
        assert run(core, lambda: flown(core, path[-1]), 40, feed), (core.phase, logs[-5:])
        arrived = []
        run(core, lambda: False, 12.0, feed, each=lambda c: arrived.append(c.arrived))
        assert not core.carried_away and core.phase == "flying" and peer.armed
        assert sum(arrived) >= 0.9 * len(arrived)
    finally:
        peer.stop()


def test_a_vehicle_held_off_its_cell_by_the_wind_is_never_arrived():
    """No integrator (PSC_VELXY_I 0, PSC_VELXY_P 1): 10 m/s settles it some 3.5 m downwind,
    past the 2 m radius, with a noisy fix; the hold watch off, it stays there flying. While
    the states go on commanding that cell, its bridge never again says it reached it (so the
    world, which credits only on arrived_step, never credits it)."""
    peer = _vehicle(gps_noise=1.0, seed=6, params={"PSC_VELXY_I": 0.0, "PSC_VELXY_P": 1.0})
    try:
        core = make_core(peer, lockstep=True, hold_limit_m=0.0)
        path = [(0, 0)] + [(1, 0)] * 12
        feed = PathFeed(path, period_s=2.0)
        assert run(core, lambda: flown(core, (1, 0)) and core.latest[0] >= 2, 40, feed)
        peer.wind = (0.0, 10.0)
        assert run(core, lambda: not core.arrived, 10, feed)
        run(core, lambda: False, 4.0, feed)                     # settled downwind
        held_step, seen = core.arrived_step, []
        run(core, lambda: core.latest[0] >= len(path) - 1, 30, feed,
            each=lambda c: seen.append(c.frame.horizontal_distance_m(
                (c.position.fx, c.position.fy), (1, 0))))
        assert core.latest[0] == len(path) - 1 and core.phase == "flying"
        assert min(seen) > 2.0 and not core.arrived             # held off all along
        assert core.arrived_step == held_step < len(path) - 3   # no later step arrived
    finally:
        peer.stop()
