# Parameters of every MAVLink bridge (`ros2 run uav_mavlink_bridge bridge_node --ros-args
# -r __ns:=/uav0 --params-file <share>/uav_coverage_bringup/params/bridge.yaml -p uav_id:=0
# -p connection:=udpout:127.0.0.1:14550`). `/**` matches every namespace, so one file serves
# the whole swarm; uav_id and connection come per node (`uav-coverage run --ros --mavlink
# udpout:HOST:14550` gives UAV i the port 14550 + i). Set the grid's place on Earth here.
/**:
  ros__parameters:
    autopilot: ardupilot        # [-] ardupilot or px4
    mode: guided                # [-] guided (ArduPilot GUIDED / PX4 OFFBOARD, cell by cell) or mission (upload the path at the end)
    system_id: 255              # [-] the bridge's own MAVLink ids (a GCS)
    component_id: 190
    target_system: 0            # [-] the vehicle's system id; 0: the first autopilot heard on the link
    target_component: 1         # [-] the autopilot's component id
    origin_lat: 47.397742       # [deg] WGS-84 latitude of cell (0, 0)'s centre
    origin_lon: 8.545594        # [deg] WGS-84 longitude of cell (0, 0)'s centre
    cell_size_m: 5.0            # [m] edge of one cell on the ground
    heading_deg: 90.0           # [deg] bearing of the grid's x axis, clockwise from north (90: x east, y north)
    altitude_m: 10.0            # [m] flight altitude above home
    altitude_layer_m: 0.0       # [m] UAV i flies altitude_m + (i mod altitude_layers) x this; 0: off
    altitude_layers: 2          # [-] layers, with altitude_layer_m
    heartbeat_timeout_s: 3.0    # [s] no vehicle heartbeat this long: link lost -> hold, UAV failed
    geofence_margin_m: 5.0      # [m] fence = grid box + margin; targets outside are refused
    arm: true                   # [-] arm the vehicle (mission mode: and start the mission)
    takeoff: true               # [-] take off to altitude_m first
    setpoint_rate_hz: 4.0       # [Hz] position target stream; PX4 needs >= 2; 0: on change only (ArduPilot)
    wait_for_arrival: true      # [-] fly every cell in order, the next once arrived
    arrival_tolerance_m: 1.0    # [m] arrived: this close to the cell centre and the altitude
    arrival_from_vehicle: true  # [-] tolerance: the vehicle's WPNAV_RADIUS / NAV_ACC_RAD (<= half a cell)
    arrival_window_s: 1.0       # [s] arrival on the mean of this long of reports (0: one report)
    hold_limit_m: 3.0           # [m] this far off its target and carried away: land, UAV failed; 0: off
    hold_window_s: 3.0          # [s] carried farther all through this long
    wind_limit_mps: 11.0        # [m/s] the vehicle's last 5 wind reports average above: land; 0: off
    takeoff_check_alt_m: 3.0    # [m] hover here for the wind check before the climb to altitude_m; 0: off
    command_timeout_s: 1.0      # [s] COMMAND_ACK wait before a resend
    command_retries: 3          # [-] resends of a command
    mission_item_timeout_s: 1.5 # [s] mission protocol timeout per packet
    mission_retries: 5          # [-] resends in a row of one mission packet
    position_rate_hz: 5.0       # [Hz] rate asked of GLOBAL_POSITION_INT / LOCAL_POSITION_NED; 0: leave it
    fail_uav_on_link_loss: true # [-] call /swarm/fail_uav when the link is lost
    failsafe_set: false         # [-] write the vehicle's link-loss failsafe (PARAM_SET, checked by the PARAM_VALUE echo)
    failsafe_action: land       # [-] what failsafe_set writes: land, rtl or hold
    failsafe_timeout_s: 5.0     # [s] the link-loss timeout failsafe_set writes (FS_GCS_TIMEOUT / COM_DL_LOSS_T)
    allow_unsafe_failsafe: false # [-] fly although a lost link would make the vehicle do nothing
