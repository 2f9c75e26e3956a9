# Parameters of the simulator node (`ros2 run uav_coverage_sim sim_node --ros-args
# --params-file <share>/uav_coverage_bringup/params/sim.yaml -p scenario:=FILE`). `/**` matches any node name and
# namespace. Units: s = seconds, cells = grid cells, m = metres; ranges in the node's
# parameter descriptors (`ros2 param describe /sim_node <name>`).
/**:
  ros__parameters:
    seed: -1                  # [-] -1: the scenario's seed
    max_steps: -1             # [steps] -1: the scenario's max_steps
    min_separation: -1.0      # [cells] closest two UAVs may pass in the air; -1: the scenario's (default 1)
    # intent_deadline_s [s], the wait for a round's intents (and each re-decision): by
    # default uav_coverage_core.swarm_rules.SIM_DEADLINE_S; the deciding nodes wait half of it
    max_retries: 2            # [-] re-decisions asked after a rejection, per round
    step_period_s: 0.0        # [s] least time between two states; 0: as fast as rounds go
    publish_markers: true     # [-] /swarm/markers for RViz and Foxglove
    cell_size_m: 1.0          # [m] edge of one grid cell in the map frame
    wait_for_subscribers: 0   # [-] /swarm/state subscriptions to wait for; 0: one per UAV
    wait_for_publishers: 0    # [-] /swarm/intents publishers to wait for; 0: one per UAV
    start_timeout_s: 30.0     # [s] start anyway after this long
    start_settle_s: 0.5       # [s] extra wait once they are all matched
    linger_s: -1.0            # [s] after the mission: exit after this long; -1: keep serving
    status_file: ""           # [path] JSON progress file for supervisors without ROS; "": none
    wait_for_arrival: false   # [-] also wait each round for the vehicles (MAVLink bridges'
                              #     /uavN/arrived_step) to reach their cells
    arrival_timeout_s: 30.0   # [s] then go on without the vehicles not there yet
    arrival_max_timeouts: 3   # [-] with wait_for_arrival: fail a UAV whose vehicle missed this many timeouts in a row; 0: never
    chaining: waves           # [-] strict | waves: wait only for the UAVs that can interact
    wave_rule: greedy         # [-] greedy (any policy-node backend) | local (expert, onnx, random)
    pack_state: true          # [-] /swarm/state with bit grids and paths as moves
    compress_state: true      # [-] and those deflated (RFC 1951): a third of the bytes
