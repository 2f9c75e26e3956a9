# Parameters of the mission recorder (`ros2 run uav_coverage_sim recorder_node --ros-args
# --params-file <share>/uav_coverage_bringup/params/recorder.yaml -p bag_path:=DIR`).
/**:
  ros__parameters:
    topics: ["/swarm/state", "/swarm/intents", "/swarm/intent_values", "/swarm/status",
             "/occupancy", "/coverage", "/swarm/markers"]
    discover_packages: ["uav_coverage_msgs"]   # also record e.g. /uavN/rejection
    discover_period_s: 0.5    # [s] how often to look for new topics
    chunk_kib: 64             # [KiB] MCAP chunk: about the most a SIGKILL loses
    flush_s: 1.0              # [s] a chunk older than this is written out
