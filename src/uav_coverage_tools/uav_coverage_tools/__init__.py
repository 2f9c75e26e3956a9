"""uav_coverage_tools: the ground side of the UAV coverage swarm.

The ``uav-coverage`` command line (``cli``), the headless and ROS runners (``runner``), the
network-namespace hosts (``hosts``), the benchmarks (``bench``) and training and ONNX export
(``learning``). Everything here may import ``uav_coverage_core``; nothing in the core or the
node packages imports this package.
"""
__version__ = "0.1.0"
