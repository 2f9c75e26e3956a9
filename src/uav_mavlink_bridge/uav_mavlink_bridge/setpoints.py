"""Position targets for a cell, never outside the geofence. No ROS here.

ArduPilot: ``SET_POSITION_TARGET_GLOBAL_INT`` in ``MAV_FRAME_GLOBAL_RELATIVE_ALT_INT``
(lat, lon [deg * 1e7], alt [m above home]). PX4: ``SET_POSITION_TARGET_LOCAL_NED`` in
``MAV_FRAME_LOCAL_NED`` ([m] from the EKF origin, down = -altitude). Both with a type mask
that uses the position only (velocity, acceleration, yaw and yaw rate ignored).

Every target is checked twice: the cell against the fence, then the value as it goes on the
wire converted back to the grid (so a conversion fault cannot leave the fence either). A
refused target is counted in ``refused`` and not sent.
"""
from __future__ import annotations

from typing import Optional

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .geo import Geofence, GridFrame
from .mission import e7

POSITION_ONLY = (mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_VY_IGNORE
                 | mavlink.POSITION_TARGET_TYPEMASK_VZ_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
                 | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                 | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                 | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)   # = 3576


class SetpointBuilder:
    """Builds the target message for a cell; ``fence`` must be set (from the grid's size)
    before anything is built. ``ned_origin`` [deg]: PX4's EKF origin (GPS_GLOBAL_ORIGIN)."""

    def __init__(self, frame: GridFrame, autopilot: str, altitude_m: float, margin_m: float):
        self.frame, self.autopilot = frame, autopilot
        self.altitude_m, self.margin_m = altitude_m, margin_m
        self.fence: Optional[Geofence] = None
        self.ned_origin: Optional[tuple[float, float]] = None
        self.refused = 0          # [targets] refused by the fence
        self.last_refusal = ""

    def set_grid(self, width: int, height: int) -> None:
        if self.fence is None or (self.fence.width, self.fence.height) != (width, height):
            self.fence = Geofence(width, height, self.frame.cell_size_m, self.margin_m)

    def allowed(self, cell: tuple[int, int]) -> bool:
        """Whether ``cell`` is inside the fence (counted as refused when not)."""
        if self.fence is not None and self.fence.contains(*cell):
            return True
        self._refuse(f"cell {tuple(cell)} is outside the geofence "
                     f"{self.fence.bounds if self.fence else '(no grid yet)'}")
        return False

    def _refuse(self, why: str) -> None:
        self.refused += 1
        self.last_refusal = why

    def build(self, encoder, cell: tuple[int, int], time_boot_ms: int,
              target: tuple[int, int]):
        """The message for ``cell``, or None when refused by the fence (or, on PX4, while the
        EKF origin is not known: not counted)."""
        if not self.allowed(cell):
            return None
        boot = int(time_boot_ms) & 0xFFFFFFFF
        if self.autopilot == "ardupilot":
            lat, lon = self.frame.cell_to_geodetic(*cell)
            lat_i, lon_i = e7(lat), e7(lon)
            if not self.fence.contains(*self.frame.geodetic_to_grid(lat_i * 1e-7, lon_i * 1e-7)):
                self._refuse(f"cell {tuple(cell)}: its lat/lon maps outside the fence")
                return None
            return encoder.set_position_target_global_int_encode(
                boot, target[0], target[1], mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                POSITION_ONLY, lat_i, lon_i, float(self.altitude_m), 0, 0, 0, 0, 0, 0, 0, 0)
        if self.ned_origin is None:   # the caller waits for GPS_GLOBAL_ORIGIN first
            return None
        n, e, d = self.frame.cell_to_ned(*cell, self.altitude_m, self.ned_origin)
        if not self.fence.contains(*self.frame.ned_to_grid(n, e, self.ned_origin)):
            self._refuse(f"cell {tuple(cell)}: its NED target maps outside the fence")
            return None
        return encoder.set_position_target_local_ned_encode(
            boot, target[0], target[1], mavlink.MAV_FRAME_LOCAL_NED, POSITION_ONLY,
            n, e, d, 0, 0, 0, 0, 0, 0, 0, 0)
