"""The take-off's wind check (issue 24, ``takeoff_check.py``): the decision on its own, and
the bridge core against the multicopter model in lock-step simulated time: a take-off to
takeoff_check_alt_m first, the climb to altitude_m only when the wind carried up is within
wind_limit_mps, else the vehicle stays low and lands, the wind named."""
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mavlink_harness import ALT, PathFeed, flown, make_core, run
from mavlink_peer import SAFE
from uav_mavlink_bridge.takeoff_check import (CHECK_MAX_S, CHECK_REPORTS, CLEAR_REPORTS,
                                              EARLY_REPORTS, TakeoffWindCheck, profile_factor)
from uav_mavlink_bridge.vehicle_flight import wind_factor
from uav_mavlink_bridge.vehicle_sim import VehicleSim


def _fed(speed_at_3m, n, t0=0.0):
    """A check that reached its hover (3 m) at t0 and heard ``n`` reports of that speed."""
    c = TakeoffWindCheck(3.0, 10.0, 11.0)
    c.position(3.0, t0)
    for _ in range(n):
        c.wind(0.0, speed_at_3m)
    return c


def test_the_profile_carries_the_wind_up_as_the_vehicle_model_has_it():
    # the bridge's own log profile agrees with the model's (both open terrain, z0 0.03 m)
    assert profile_factor(3.0, 10.0) == pytest.approx(wind_factor(10.0) / wind_factor(3.0))
    assert profile_factor(3.0, 10.0) == pytest.approx(math.log(10 / 0.03) / math.log(3 / 0.03))
    assert profile_factor(10.0, 10.0) == pytest.approx(1.0)
    assert profile_factor(0.0, 10.0) > 1.0 and math.isfinite(profile_factor(0.0, 10.0))


def test_calm_air_climbs_after_three_reports_and_not_before_the_hover():
    c = TakeoffWindCheck(3.0, 10.0, 11.0)
    c.position(1.0, 0.0)                  # still climbing: nothing is counted
    c.wind(0.0, 30.0)
    assert c.verdict(100.0) is None and not c.reports
    c = _fed(1.0, EARLY_REPORTS - 1)
    assert c.verdict(2.0) is None
    c.wind(0.0, 1.0)
    assert c.verdict(3.0) == "climb" and "climbing" in c.line


@pytest.mark.parametrize("at_3m,n,verdict", [
    (6.0, CLEAR_REPORTS, "climb"),        # 7.6 m/s at 10 m: clearly below 11
    (11.0, CLEAR_REPORTS, "stay"),        # 13.9 m/s at 10 m: clearly above
    (8.3, CLEAR_REPORTS, None),           # 10.5 m/s: too close to tell, the hover goes on
    (8.3, CHECK_REPORTS, "climb"),        # ... at the end, 0.5 m/s below the limit: climbs
    (8.5, CHECK_REPORTS, "stay"),         # 10.7 m/s: within 0.5 m/s of the limit: stays
])
def test_the_verdict_by_the_wind_carried_up(at_3m, n, verdict):
    c = _fed(at_3m, n)
    assert c.verdict(float(n)) == verdict, c.predicted()
    if verdict == "stay":
        assert "above wind_limit_mps = 11" in c.line and f"{at_3m:.1f} m/s" in c.line


def test_no_wind_reports_climbs_after_the_longest_hover():
    c = _fed(0.0, 0)
    assert c.verdict(CHECK_MAX_S - 0.1) is None
    assert c.verdict(CHECK_MAX_S) == "climb" and "no wind estimate" in c.line


def _takeoff_heights(peer) -> set:
    """The heights [m] of the NAV_TAKEOFF commands the vehicle received."""
    return {c["params"][3] for c in peer.commands if c["command"] == mavlink.MAV_CMD_NAV_TAKEOFF}


def _vehicle(autopilot="ardupilot", **kw):
    return VehicleSim(0, autopilot, model="multicopter", params=dict(SAFE[autopilot]),
                      position_hz=10.0, **kw)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_calm_air_takes_off_to_the_check_height_then_flies_the_mission(autopilot):
    peer = _vehicle(autopilot)
    logs, heights = [], []
    try:
        core = make_core(peer, logs, lockstep=True, takeoff_check_alt_m=3.0)
        path = [(1, 1), (2, 1)]
        ok = run(core, lambda: flown(core, path[-1]), 60, PathFeed(path, period_s=0.5),
                 each=lambda c: heights.append(peer.body.pos[2]))
        assert ok, (core.phase, logs[-5:])
        if autopilot == "ardupilot":   # NAV_TAKEOFF asks for the check's height, not ALT
            assert _takeoff_heights(peer) == {3.0}
            heights_asked = [s["alt"] for s in peer.setpoints]
        else:                          # PX4 climbs in OFFBOARD: the setpoints' height
            heights_asked = [-s["ned"][2] for s in peer.setpoints]
        # the check's height first, then altitude_m, never back
        first_high = heights_asked.index(ALT)
        assert set(heights_asked[:first_high]) <= {3.0} and set(heights_asked[first_high:]) == {ALT}
        checks = [t for _, t in logs if "take-off check" in t]
        assert len(checks) == 1 and "climbing" in checks[0], logs
        # it hovered near 3 m before it went up (the height held for a second or more)
        low = [h for h in heights if 2.0 < h < 4.0]
        assert len(low) >= 100 and abs(peer.body.pos[2] - ALT) < 1.0
        assert not core.carried_away
    finally:
        peer.stop()


def test_a_wind_beyond_the_limit_keeps_the_vehicle_low_and_lands_it():
    """14 m/s at 10 m (11 m/s at 3 m, which the airframe holds): the vehicle never climbs
    above its check height, its bridge names the wind it heard and lands it on its cell."""
    peer = _vehicle(wind=(0.0, 14.0), gust=1.0, seed=3)
    logs, heights = [], []
    try:
        core = make_core(peer, logs, lockstep=True, takeoff_check_alt_m=3.0)
        feed = PathFeed([(2, 2)], period_s=0.5)
        assert run(core, lambda: not peer.armed and core.phase == "holding", 90, feed,
                   each=lambda c: heights.append(peer.body.pos[2])), (core.phase, logs[-5:])
        line = core.carried_away
        assert "cannot hold cell (2, 2): the take-off check" in line, (line, logs[-5:])
        assert "above wind_limit_mps = 11" in line and "mode LAND" in line
        assert max(heights) < 4.5, max(heights)
        assert [k for k, _ in core.events].count("cannot_hold") == 1
        assert peer.mode == "LAND" and peer.body.pos[2] == 0.0
    finally:
        peer.stop()


def test_the_check_is_off_with_zero_and_climbs_at_once():
    peer = _vehicle()
    logs = []
    try:
        core = make_core(peer, logs, lockstep=True, takeoff_check_alt_m=0.0)
        assert run(core, lambda: flown(core, (1, 1)), 40, PathFeed([(1, 1)], period_s=0.5))
        assert _takeoff_heights(peer) == {ALT}
        assert not [t for _, t in logs if "take-off check" in t]
    finally:
        peer.stop()
