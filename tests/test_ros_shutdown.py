"""Shutdown of real node processes as a non-interactive ``ros2 launch`` does it: SIGINT, then
SIGINT again while the node cleans up (launch forwards a second one; a user presses Ctrl-C
twice). Every node exits 0 without a traceback and closes its files; nothing is logged to
/rosout after the context is shut down. A SIGINT while a node is being built (rcl and DDS
calls) is deferred until it is built, and one in a parameter error's path never cuts its one
error line and exit 2.

The nodes are started in process groups of their own with SIGINT *not* ignored (checked in
/proc: a non-interactive shell's ``&`` would ignore it and make the test pass for the wrong
reason)."""
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uav_coverage_tools.runner.ros_mission import NodeProcess, node_command, pick_domain
from uav_coverage_core.workspace import workspace_env

TEST_DOMAINS = range(150, 160)   # lock files keep concurrent runs apart


@pytest.fixture
def env():
    d = pick_domain({}, ids=TEST_DOMAINS)
    e = workspace_env()
    e.update(ROS_DOMAIN_ID=str(d.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
             PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")
    yield e
    d.release()


def sigint_ignored(pid: int) -> bool:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("SigIgn:"):
            return bool(int(line.split()[1], 16) & (1 << (signal.SIGINT - 1)))
    return False


def wait_for_line(proc: NodeProcess, text: str, timeout_s: float = 60.0) -> None:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if text in proc.log.read_text(errors="replace"):
            return
        assert proc.running, f"{proc.name} exited early:\n{proc.tail(30)}"
        time.sleep(0.05)
    raise AssertionError(f"{proc.name}: no '{text}' in {timeout_s} s:\n{proc.tail(30)}")


def interrupt_twice_and_more(proc: NodeProcess, timeout_s: float = 30.0) -> int:
    """SIGINT, then SIGINT every 2 ms until the process is gone: some land in its cleanup."""
    proc.signal(signal.SIGINT)
    t_end = time.monotonic() + timeout_s
    while proc.popen.poll() is None and time.monotonic() < t_end:
        time.sleep(0.002)
        proc.signal(signal.SIGINT)
    return proc.popen.wait(timeout=5)


def scenario(tmp_path):
    sc = tmp_path / "s.yaml"
    sc.write_text("name: stop\nseed: 1\ngrid: {width: 12, height: 12}\nthreshold: 0.99\n"
                  "max_steps: 100000\nuavs:\n  - {id: 0, radius: 1}\n")
    return sc


CASES = {
    "policy": ("uav_policy_node", "policy_node", "/uav0", lambda tmp: {"uav_id": 0}, "chain wait"),
    "sim": ("uav_coverage_sim", "sim_node", "",
            lambda tmp: {"scenario": str(scenario(tmp)), "start_timeout_s": 0.2,
                         "intent_deadline_s": 0.01}, "scenario stop"),
    "recorder": ("uav_coverage_sim", "recorder_node", "",
                 lambda tmp: {"bag_path": str(tmp / "bag")}, "recording into"),
    "teacher": ("llm_teacher_node", "teacher_node", "",
                lambda tmp: {"backend": "expert", "bag_dir": str(tmp / "tbags")}, "ready"),
}


@pytest.mark.parametrize("case", CASES)
def test_a_second_sigint_during_cleanup_exits_0_without_a_traceback(case, env, tmp_path):
    pkg, exe, ns, params, ready = CASES[case]
    cmd = node_command(pkg, exe, env=env, namespace=ns, params=params(tmp_path))
    proc = NodeProcess(case, cmd, tmp_path / f"{case}.log").start(env)
    try:
        wait_for_line(proc, ready)
        assert not sigint_ignored(proc.popen.pid)
        time.sleep(0.3)                      # spinning (the simulator: rounds going on)
        rc = interrupt_twice_and_more(proc)
    finally:
        proc.signal(signal.SIGKILL)
    text = proc.log.read_text(errors="replace")
    assert rc == 0, f"{case}: exit {rc}\n{text[-3000:]}"
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text[-3000:]
    assert "Failed to publish log message to rosout" not in text, text[-3000:]
    if case == "recorder":
        assert (tmp_path / "bag" / "metadata.yaml").is_file()   # the bag was closed
        assert "bag closed: " in text
    if case == "teacher":
        assert list((tmp_path / "tbags").glob("*/metadata.yaml"))


def importing_the_node(pid: int) -> bool:
    """The interpreter is up and the node's module is being imported: an extension module of
    the venv (rclpy's, numpy's) is mapped. The entry point itself loads none."""
    try:
        maps = Path(f"/proc/{pid}/maps").read_text().splitlines()
    except OSError:
        return False
    return any("site-packages" in line and ".so" in line for line in maps)


@pytest.mark.parametrize("case", ["policy", "sim", "teacher"])
def test_a_sigint_while_the_node_is_still_importing_exits_0_without_a_traceback(case, env,
                                                                                 tmp_path):
    """Ctrl-C right after ``ros2 launch`` (or a launch stopped while its nodes come up): the
    node is still importing rclpy, numpy, onnxruntime, the core; it ends with one line and 0,
    not a KeyboardInterrupt traceback and -2 ("process has died")."""
    pkg, exe, ns, params, ready = CASES[case]
    cmd = node_command(pkg, exe, env=env, namespace=ns, params=params(tmp_path))
    proc = NodeProcess(case, cmd, tmp_path / f"{case}.log").start(env)
    try:
        end = time.monotonic() + 10
        while not importing_the_node(proc.popen.pid) and time.monotonic() < end:
            time.sleep(0.002)
        proc.signal(signal.SIGINT)
        rc = proc.popen.wait(timeout=30)
    finally:
        proc.signal(signal.SIGKILL)
    text = proc.log.read_text(errors="replace")
    assert ready not in text, f"{case}: the SIGINT came only after the start:\n{text[-2000:]}"
    assert rc == 0, f"{case}: exit {rc}\n{text[-3000:]}"
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text[-3000:]
    assert "interrupted while starting" in text


BUILT_UNDER_SIGINT = """
import os, signal, sys
from rclpy.node import Node
from std_msgs.msg import String
from uav_coverage_ros.params import ParamError
from uav_coverage_ros.run import run_node

class Probe(Node):
    def __init__(self):
        super().__init__("probe_node")
        os.kill(os.getpid(), signal.SIGINT)     # a launch's SIGINT while the node is built
        if sys.argv[1] == "param":
            raise ParamError("parameter 'probe' = 3 is not one of 1, 2")
        for i in range(20):
            self.create_publisher(String, f"probe{i}", 1)
        print("built", flush=True)

run_node(Probe, "probe_node", ["probe", "--ros-args", "-r", "__ns:=/uav4"])
"""


@pytest.mark.parametrize("mode", ["build", "param"])
def test_a_sigint_while_the_node_is_built_waits_for_the_build(mode, env):
    """``uav_coverage_ros.run.starting``: the SIGINT that comes while rcl creates the node's
    entities is delivered once the node is built (it then shuts down as on Ctrl-C, exit 0);
    after a parameter error it is dropped: one error line in the namespace, exit 2."""
    out = subprocess.run([sys.executable, "-c", BUILT_UNDER_SIGINT, mode], env=env,
                         capture_output=True, text=True, timeout=60)
    text = out.stdout + out.stderr
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    if mode == "build":
        assert out.returncode == 0 and "built" in out.stdout, text
    else:
        errors = [line for line in text.splitlines() if "[ERROR]" in line]
        assert out.returncode == 2, text
        assert len(errors) == 1 and "[uav4.probe_node]" in errors[0], text
        assert "parameter 'probe'" in errors[0], text
