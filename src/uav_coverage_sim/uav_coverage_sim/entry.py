"""Console entry points of uav_coverage_sim: each imports its node's module through
``uav_coverage_ros.entry.run_main``: a Ctrl-C while the node starts exits 0, no traceback."""
from uav_coverage_ros.entry import run_main


def sim_node():
    return run_main("uav_coverage_sim.sim_node")


def recorder_node():
    return run_main("uav_coverage_sim.recorder_node")
