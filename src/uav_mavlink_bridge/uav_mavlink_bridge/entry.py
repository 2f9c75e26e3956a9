"""Console entry points of uav_mavlink_bridge: each imports its node's module through
``uav_coverage_ros.entry.run_main``: a Ctrl-C while the node starts exits 0, no traceback."""
from uav_coverage_ros.entry import run_main


def bridge_node():
    return run_main("uav_mavlink_bridge.bridge_node")


def vehicle_sim():
    return run_main("uav_mavlink_bridge.vehicle_cli")
