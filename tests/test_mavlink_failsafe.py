"""The vehicle's own link-loss failsafe, checked by the bridge core (ROS-free) at connect against
the vehicle model on UDP 127.0.0.1: read with PARAM_REQUEST_READ, written with PARAM_SET when
asked (done only once the PARAM_VALUE echo carries the new value), an unsafe one refuses the
mission with one line naming the parameter unless allowed on purpose. Also the parameter
encodings on the wire (ArduPilot casts, PX4 copies the integer's bytes) through pymavlink."""
import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from mavlink_harness import PathFeed, flown, make_core, run
from mavlink_peer import AutopilotPeer
from uav_mavlink_bridge import mav_params as mp

PATH = [(0, 0), (1, 0), (2, 1)]
ARM = M.MAV_CMD_COMPONENT_ARM_DISARM


def fly(peer, timeout_s=10, **changes):
    logs = []
    core = make_core(peer, logs, **changes)
    ok = run(core, lambda: flown(core, PATH[-1]) or core.phase == "error", timeout_s,
             PathFeed(PATH))
    return core, logs, ok


@pytest.mark.parametrize("autopilot,params,needle", [
    ("ardupilot", {"FS_GCS_ENABLE": 0}, "FS_GCS_ENABLE = 0"),
    ("ardupilot", {"FS_GCS_TIMEOUT": 300.0}, "FS_GCS_TIMEOUT = 300 s"),
    ("px4", {"NAV_DLL_ACT": 0}, "NAV_DLL_ACT = 0"),
    ("px4", {"COM_OBL_RC_ACT": 2}, "COM_OBL_RC_ACT = 2")])
def test_unsafe_failsafe_refuses_the_mission_naming_the_parameter(autopilot, params, needle):
    peer = AutopilotPeer(0, autopilot=autopilot, params=params).start()
    try:
        core, logs, ok = fly(peer)
        assert ok and core.phase == "error", core.phase
        refused = [d for k, d in core.events if k == "refused"]
        assert len(refused) == 1 and needle in refused[0] and "\n" not in refused[0]
        assert "mission refused" in refused[0] and "allow_unsafe_failsafe" in refused[0]
        assert [t for lvl, t in logs if lvl == "error"] == refused
        run(core, lambda: False, 0.5, PathFeed(PATH))
        assert not peer.armed and peer.setpoints == []
        assert not any(c["command"] == ARM for c in peer.commands)
        reads = [k for _, k in peer.rx_log if k == "PARAM_REQUEST_READ"]
        assert len(reads) == len(mp.FAILSAFE_PARAMS[autopilot])
        assert peer.param_sets == []                      # nothing written unless asked
    finally:
        peer.stop()


@pytest.mark.parametrize("autopilot,action,want", [
    ("ardupilot", "land", {"FS_GCS_ENABLE": 5, "FS_GCS_TIMEOUT": 3.0, "FS_OPTIONS": 16}),
    ("px4", "rtl", {"NAV_DLL_ACT": 2, "COM_DL_LOSS_T": 3, "COM_OBL_RC_ACT": 3})])
def test_failsafe_set_writes_safe_values_checked_by_the_echo(autopilot, action, want):
    unsafe = ({"FS_GCS_ENABLE": 0, "FS_OPTIONS": 18} if autopilot == "ardupilot"
              else {"NAV_DLL_ACT": 0, "COM_OBL_RC_ACT": 1})
    peer = AutopilotPeer(0, autopilot=autopilot, params=unsafe).start()
    try:
        core, logs, ok = fly(peer, failsafe_set=True, failsafe_action=action,
                             failsafe_timeout_s=3.0, mode="guided")
        assert ok and core.phase == "flying", (core.phase, core.events)
        for name, value in want.items():
            assert peer.params[name][0] == value, (name, peer.params[name])
            assert core.failsafe.values[name] == value
        written = {n for _, n, _ in peer.param_sets}
        assert written == {n for n in want if n != "FS_OPTIONS" or autopilot == "ardupilot"}
        first_arm = min(c["t"] for c in peer.commands if c["command"] == ARM)
        assert max(t for t, _, _ in peer.param_sets) < first_arm      # before it flies
        assert core.failsafe.unsafe is None
    finally:
        peer.stop()


def test_a_write_the_vehicle_does_not_take_is_refused():
    peer = AutopilotPeer(0, params={"FS_GCS_ENABLE": 0}).start()
    peer.readonly = {"FS_GCS_ENABLE"}                     # PARAM_VALUE answers the old value
    try:
        core, logs, ok = fly(peer, failsafe_set=True, command_retries=1,
                             command_timeout_s=0.1)
        assert ok and core.phase == "error"
        (line,) = [d for k, d in core.events if k == "refused"]
        assert "FS_GCS_ENABLE" in line and not peer.armed
        sets = [n for _, n, _ in peer.param_sets if n == "FS_GCS_ENABLE"]
        assert len(sets) == 2                              # 1 + 1 retry, each echoed unchanged
    finally:
        peer.stop()


def test_unsafe_failsafe_flies_when_allowed_on_purpose():
    peer = AutopilotPeer(0, params={"FS_GCS_ENABLE": 0}).start()
    try:
        core, logs, ok = fly(peer, allow_unsafe_failsafe=True)
        assert ok and core.phase == "flying" and peer.armed
        assert any(lvl == "warn" and "FS_GCS_ENABLE = 0" in t for lvl, t in logs)
    finally:
        peer.stop()


def test_the_vehicles_failsafe_does_nothing_when_disabled():
    """The model itself: FS_GCS_ENABLE = 0 and a silent GCS leave it flying in GUIDED."""
    peer = AutopilotPeer(0, params={"FS_GCS_ENABLE": 0, "FS_GCS_TIMEOUT": 2.0}).start()
    try:
        core, logs, ok = fly(peer, allow_unsafe_failsafe=True)
        assert ok
        peer.cut_in = True                                 # the vehicle hears nothing more
        run(core, lambda: False, 2.6)
        assert peer.failsafes.events[-1][1:] == ("gcs_loss", "none") and peer.mode == "GUIDED"
    finally:
        peer.stop()


@pytest.mark.parametrize("ptype,value", [
    (M.MAV_PARAM_TYPE_INT32, 3), (M.MAV_PARAM_TYPE_INT32, 70000), (M.MAV_PARAM_TYPE_INT8, -5),
    (M.MAV_PARAM_TYPE_REAL32, 2.5)])
@pytest.mark.parametrize("by_bytes", [False, True])
def test_param_values_round_trip_through_pymavlink(ptype, value, by_bytes):
    enc = M.MAVLink(None, srcSystem=1, srcComponent=1)
    wire = mp.encode(value, ptype, by_bytes)
    buf = enc.param_value_encode(b"FS_GCS_ENABLE", wire, ptype, 10, 3).pack(enc)
    (msg,) = M.MAVLink(None).parse_buffer(buf)
    assert mp.name_of(msg) == "FS_GCS_ENABLE"
    assert mp.decode(msg.param_value, msg.param_type, by_bytes) == value
    if by_bytes and ptype == M.MAV_PARAM_TYPE_INT32 and value == 3:
        assert msg.param_value != 3.0                      # the bytes, not the number
