"""uav_coverage_core: the onboard library of the UAV coverage swarm, ROS-free.

It owns the world's rules and the simulator's round (``world``), scenarios (``scenario``), the
feature encoder (``features``), the planners and the ONNX student (``planners``), the teacher's
prompt and parsing (``teacher``), bags (``bags``) and topic names (``topics``). The ROS nodes
and the ground-side tools (``uav_coverage_tools``: CLI, runners, training, benchmarks) call
this code; nothing here imports them. A drone needs numpy, onnxruntime and PyYAML only.
"""
__version__ = "0.1.0"
