"""What ``uav-coverage run`` checks before it creates a folder or starts a process, so a run
that cannot finish is refused at once with one line (``CliError``, exit 2) instead of failing
after the nodes started: the ``--out`` text, that the folder can be written and no other run
holds it (``out_lock``), the student model, ``ROS_DOMAIN_ID`` and, for
``--ros``, every limit the ROS processes will meet (their parameter ranges and the host's
memory for one process per UAV).

ROS-free: the limits are the declared parameter ranges of the nodes, copied here as numbers
(``tests/test_run_limits.py`` holds them equal to the nodes' own declarations).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Optional

from uav_coverage_core.swarm_rules import choose_model, mission_uav_ids
from .errors import CliError

# the nodes' parameter ranges (sim_node / policy_node wait_for_subscribers, bridge uav_id)
MAX_WAIT_FOR_SUBSCRIBERS = 1000
MAX_BRIDGE_UAV_ID = 1_000_000
# [MB] resident memory (VmRSS) of one node process, measured by benchmarks/bench_node_memory.py
# (greedy / expert policy node 72-73, student 114, simulator 82, recorder 86) and rounded up;
# the runner starts one policy node per UAV (and one bridge per UAV with --mavlink), plus the
# simulator and the recorder (docs/limits.md: "How many UAVs a host carries")
NODE_RSS_MB = 80
STUDENT_NODE_RSS_MB = 120
FIXED_NODES_MB = 2 * 90


def check_out_text(text: str) -> None:
    """``--out ""`` (or blanks) would write into the current folder: refuse it."""
    if not str(text).strip():
        raise CliError("--out is empty: give the output folder, e.g. --out runs/mission")


def check_student(policy: str, model: Optional[str] = None) -> Optional[str]:
    """Load the student model the run would fly (``swarm_rules.choose_model``: ``--model``,
    else ``$UAV_COVERAGE_STUDENT_MODEL``, else models/student.onnx) and refuse a bad one now. Returns
    its absolute path (None for other policies): the run hands it on (the planner's, or every
    policy node's ``model_path``), so what flies is the very file checked here."""
    if policy not in ("student", "onnx"):
        if model is not None:
            raise CliError(f"--model is for --policy student (the .onnx file it flies), "
                           f"not --policy {policy}")
        return None
    from uav_coverage_core.planners.student import StudentModelError, StudentPlanner
    from uav_coverage_core.planners.student_probe import first_decision_problem
    try:
        planner = StudentPlanner(choose_model(model), watch=False)
    except StudentModelError as e:
        raise CliError(str(e)) from None
    problem = first_decision_problem(planner)     # a NaN model loads: refuse it here
    if problem:
        raise CliError(f"student model {planner.model_path}: {problem}")
    return str(Path(planner.model_path).resolve())


def check_writable(out: Path) -> None:
    """Refuse an output folder no file can be made in (before the mission flies, not in
    ``write_outputs`` after it): a probe file is made and removed."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".uav-coverage-probe-", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise CliError(f"--out {out} cannot be written ({e.strerror or e}): give a folder "
                       "you can write to") from None


def out_lock(out: Path):
    """The acquired lock of ``out`` (``runner.ros_guard.OutLock``), held while a headless run
    flies and writes; CliError when another run holds it."""
    from ..runner.ros_guard import OutLock, OutLockBusy
    try:
        return OutLock(out).acquire()
    except OutLockBusy as e:
        raise CliError(str(e)) from None
    except OSError as e:
        raise CliError(f"--out {out} cannot be written ({e.strerror or e}): give a folder "
                       "you can write to") from None


OFFLINE_POLICIES = {"rollout": "the rollout teacher flies the whole team ahead for every "
                               "decision (a teacher for collect, seconds a step)"}


def check_ros_policy(policy: str) -> None:
    """An offline-only policy (one that needs more time than a ROS round gives) is refused for
    ``--ros``, naming what to run instead."""
    if policy in OFFLINE_POLICIES:
        raise CliError(f"--policy {policy} is headless only: {OFFLINE_POLICIES[policy]}; "
                       f"fly it without --ros, or collect with it (uav-coverage collect "
                       f"--teacher {policy})")


def check_domain_env(env: Optional[dict] = None) -> None:
    """A set ``ROS_DOMAIN_ID`` must be a whole number 0..232 (the runner's own check)."""
    env = os.environ if env is None else env
    if not env.get("ROS_DOMAIN_ID", "").strip():
        return
    from ..runner.ros_processes import RosMissionError, pick_domain
    try:
        pick_domain(env)        # a set id is only parsed, nothing is locked
    except RosMissionError as e:
        raise CliError(f"{e} (or unset it: the runner then picks a free one)") from None


def mem_available_mb() -> Optional[float]:
    """``MemAvailable`` of /proc/meminfo [MB], None where it cannot be read."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    return None


def ros_uav_limit(policy: str, mavlink: bool, available_mb: Optional[float]) -> tuple[int, str]:
    """``(most UAVs, why)`` a ROS run of ``policy`` can carry on this host: the nodes'
    ``wait_for_subscribers`` range and ``available_mb`` [MB] over the processes per UAV."""
    # sim waits for one state subscription per policy node (or the teacher's 2), per bridge and
    # the recorder; a policy node waits for every policy node + the simulator + the recorder
    if policy == "llm":
        per_uav_subs, fixed_subs = (1 if mavlink else 0), 3
    else:
        per_uav_subs, fixed_subs = 1 + (1 if mavlink else 0), 2
    most = (MAX_WAIT_FOR_SUBSCRIBERS - fixed_subs) // max(per_uav_subs, 1)
    why = f"the nodes' wait_for_subscribers range (<= {MAX_WAIT_FOR_SUBSCRIBERS})"
    rss = STUDENT_NODE_RSS_MB if policy in ("student", "onnx") else NODE_RSS_MB
    per_uav_mb = (0 if policy == "llm" else rss) + (NODE_RSS_MB if mavlink else 0)
    if available_mb is not None and per_uav_mb:
        by_memory = int((available_mb - FIXED_NODES_MB) // per_uav_mb)
        if by_memory < most:
            most = max(by_memory, 0)
            why = (f"this host's {available_mb / 1024:.1f} GB of available memory at about "
                   f"{per_uav_mb} MB of node processes per UAV")
    return most, why


def check_ros_limits(scenario, policy: str, mavlink: bool,
                     available_mb: Optional[float] = None) -> None:
    """Refuse a ROS run the nodes cannot carry: too many UAVs (ids of joins included: every
    one gets its node up front) for the parameter ranges or the host's memory, or an id a
    MAVLink bridge cannot take."""
    ids = mission_uav_ids(scenario)
    if mavlink and ids and ids[-1] > MAX_BRIDGE_UAV_ID:
        raise CliError(f"UAV id {ids[-1]} is too large for --mavlink: the bridge takes ids "
                       f"0..{MAX_BRIDGE_UAV_ID}; renumber the UAVs in the scenario")
    if available_mb is None:
        available_mb = mem_available_mb()
    most, why = ros_uav_limit(policy, mavlink, available_mb)
    if len(ids) > most:
        raise CliError(f"{len(ids)} UAVs (joins included) are too many for --ros here: at most "
                       f"{most}, set by {why}; fly it headless (no --ros) or with fewer UAVs")
