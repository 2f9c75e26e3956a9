"""The benchmark suites of ``uav-coverage bench`` (issue 6).

- ``latency``: the student's decision time, ONNX Runtime against torch eager (``bench.latency``).
- ``perf``: world steps/s, the student's decision time and the ROS round time (``bench.perf``).
- ``paper``: the paper's Section IV with baselines and the lower bound (``bench.paper``).
- ``general``: missions outside the Table II training draw, per family (``bench.general``).

Shared parts (methods, jobs, the worker pool, statistics) live in ``bench.common``; the
paper suite's leave-N-out students are trained by ``bench.leave_out``.
"""

SUITES = ("latency", "perf", "paper", "general")
