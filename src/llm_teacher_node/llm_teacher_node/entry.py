"""Console entry points of llm_teacher_node: each imports its node's module through
``uav_coverage_ros.entry.run_main``: a Ctrl-C while the node starts exits 0, no traceback."""
from uav_coverage_ros.entry import run_main


def teacher_node():
    return run_main("llm_teacher_node.teacher_node")
