"""Console entry points of uav_policy_node: each imports its node's module through
``uav_coverage_ros.entry.run_main``: a Ctrl-C while the node starts exits 0, no traceback."""
from uav_coverage_ros.entry import run_main


def policy_node():
    return run_main("uav_policy_node.policy_node")
