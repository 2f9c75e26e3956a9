"""The test autopilot: the project's vehicle model (``uav_mavlink_bridge.vehicle_sim``) on UDP
127.0.0.1 with the settings the tests fly against. Test helper, not a test.

``AutopilotPeer(port, autopilot)``: as ``VehicleSim``, but fast (40 m/s, an acceleration and a
position gain so high that it flies straight and stops on its target, 20 Hz position
reports) and with a link-loss failsafe that acts (ArduPilot: FS_GCS_ENABLE = 7 brake,
FS_GCS_TIMEOUT = 2 s; PX4: NAV_DLL_ACT = 1 hold, COM_OBL_RC_ACT = 5 hold), so a bridge's
failsafe check passes. ``params`` overrides them (``{"FS_GCS_ENABLE": 0}``: an unsafe one).
Geodesy is the model's own (great-circle formulas on PX4's sphere), not the bridge's.
"""
from __future__ import annotations

from uav_mavlink_bridge.vehicle_model import R_PX4, sphere_destination, sphere_offset  # noqa: F401
from uav_mavlink_bridge.vehicle_sim import VehicleSim

SAFE = {"ardupilot": {"FS_GCS_ENABLE": 7, "FS_GCS_TIMEOUT": 2.0},
        "px4": {"NAV_DLL_ACT": 1, "COM_DL_LOSS_T": 5, "COM_OBL_RC_ACT": 5}}


class AutopilotPeer(VehicleSim):
    def __init__(self, port: int, autopilot: str = "ardupilot", sysid: int = 1,
                 home=(47.397742, 8.545594), local_origin=None, speed_mps: float = 40.0,
                 drop: float = 0.0, seed: int = 0, position_hz: float = 20.0,
                 item_timeout_s: float = 0.25, params: dict | None = None, **more):
        more.setdefault("accel_mps2", 1e5)
        more.setdefault("gain", 1e5)
        super().__init__(port, autopilot, sysid, home, local_origin, speed_mps=speed_mps,
                         drop=drop, seed=seed, position_hz=position_hz,
                         item_timeout_s=item_timeout_s,
                         params={**SAFE[autopilot], **(params or {})}, **more)
