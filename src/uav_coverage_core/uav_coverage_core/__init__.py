"""uav_coverage_core: the ROS-free core of the UAV coverage swarm.

It owns the world's rules, scenarios, planners and (later) the feature encoder and the
teacher's prompt and parsing. The ROS nodes, the headless runner, training and the benchmarks
all call this code.
"""
__version__ = "0.1.0"
