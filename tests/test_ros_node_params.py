"""Node parameters and failures, as real processes over real DDS: a bad start is one error
line naming the parameter, in the UAV's namespace, exit 2 (a missing or corrupt student model,
a value of the wrong type, use_sim_time); ``ort_threads`` reaches ONNX Runtime; parameters
read only at start are read-only while a dynamic one applies; the last /swarm/status is
latched for a late subscriber; a policy node that dies stops the mission runner's mission."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from test_student_checks import broken_student
from uav_coverage_tools.runner.ros_mission import (NodeProcess, RosMission, RosMissionError,
                                                   node_command)

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "student.onnx"
TEST_DOMAINS = range(160, 170)   # lock files keep concurrent runs apart


@pytest.fixture
def env(domain):
    from uav_coverage_core.workspace import workspace_env

    e = workspace_env()
    e.update(ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
             PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")
    return e


def start(env, tmp_path, name, pkg, exe, params, ns="", params_file=None):
    cmd = node_command(pkg, exe, env=env, namespace=ns, params=params, params_file=params_file)
    return NodeProcess(name, cmd, tmp_path / f"{name}.log").start(env)


def scenario(tmp_path, name="p", side=6, max_steps=300):
    sc = tmp_path / f"{name}.yaml"
    sc.write_text(f"name: {name}\nseed: 3\ngrid: {{width: {side}, height: {side}}}\n"
                  f"threshold: 0.99\nmax_steps: {max_steps}\n"
                  "uavs:\n  - {id: 0, radius: 1, start: [0, 0]}\n"
                  "  - {id: 1, radius: 1, start: [5, 5]}\n")
    return sc


def test_a_bad_start_is_one_error_line_naming_the_parameter_in_the_uav_namespace(env, tmp_path):
    corrupt = tmp_path / "corrupt.onnx"
    corrupt.write_bytes(b"this is not an ONNX model\n" * 40)
    missing = tmp_path / "no_such_model.onnx"
    nan = broken_student(tmp_path / "nan.onnx", float("nan"))
    # a wrong type in a params file (rcl drops a -p of another type than the file's value)
    bad_file = tmp_path / "bad.yaml"
    bad_file.write_text("/**:\n  ros__parameters:\n    intent_deadline_s: abc\n")
    cases = {
        "deadline_abc": ({}, ["intent_deadline_s", "'abc'"]),
        "model_missing": ({"backend": "onnx", "model_path": str(missing)},
                          ["model_path", str(missing)]),
        "model_corrupt": ({"backend": "onnx", "model_path": str(corrupt)},
                          ["model_path", str(corrupt)]),
        "model_nan": ({"backend": "onnx", "model_path": str(nan)},    # loads; q is NaN
                      ["model_path", str(nan), "not finite"]),
        "sim_time": ({"use_sim_time": True}, ["use_sim_time", "not supported"]),
    }
    procs = {k: start(env, tmp_path, k, "uav_policy_node", "policy_node",
                      {"uav_id": 3, **params}, ns="/uav3",
                      params_file=str(bad_file) if k == "deadline_abc" else None)
             for k, (params, _) in cases.items()}
    for k, p in procs.items():
        try:
            rc = p.popen.wait(timeout=90)
        except subprocess.TimeoutExpired:
            p.signal(signal.SIGKILL)
            raise AssertionError(f"{k}: still running:\n{p.log.read_text()}") from None
        text = p.log.read_text()
        errors = [line for line in text.splitlines() if "[ERROR]" in line]
        assert rc == 2, f"{k}: exit {rc}\n{text}"
        assert len(errors) == 1 and "Traceback" not in text, f"{k}:\n{text}"
        assert "[uav3.policy_node]" in errors[0], errors[0]
        for word in cases[k][1]:
            assert word in errors[0], (k, word, errors[0])


def test_ort_threads_reach_the_onnx_runtime_session():
    """The node's ort_threads parameter is the student's intra_op_threads keyword."""
    from uav_policy_node.backend import make_backend

    three = make_backend("onnx", model_path=str(MODEL), ort_threads=3)
    one = make_backend("onnx", model_path=str(MODEL))
    assert three._session.get_session_options().intra_op_num_threads == 3
    assert one._session.get_session_options().intra_op_num_threads == 1


def test_progress_guard_steps_reach_the_student_and_spare_the_rest():
    """The node's progress_guard_steps parameter is the student's keyword; greedy, which has
    no guard, is made without it."""
    from uav_coverage_core.planners.progress_guard import STALL_STEPS
    from uav_policy_node.backend import make_backend

    assert make_backend("onnx", model_path=str(MODEL)).progress_guard_steps == STALL_STEPS
    assert make_backend("onnx", model_path=str(MODEL),
                        progress_guard_steps=0).progress_guard_steps == 0
    assert not hasattr(make_backend("greedy", progress_guard_steps=0), "progress_guard_steps")


def _set(client, node, executor, params):
    fut = client.set_parameters(params)
    executor.spin_until_future_complete(fut, timeout_sec=20)
    assert fut.done(), "no answer from the parameter service"
    return fut.result().results


def test_start_only_parameters_are_read_only_and_a_dynamic_one_applies(env, domain, tmp_path,
                                                                       monkeypatch):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    sc = scenario(tmp_path, max_steps=100000)
    mission = RosMission(sc, tmp_path / "run", uav_ids=(), deadline_s=0.02, record=False,
                         domain=domain, sim_params={"start_timeout_s": 0.2,
                                                    "start_settle_s": 0.0})
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain.id)
    node = rclpy.create_node("param_probe", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        with mission:
            mission.start()
            policy = start(mission.env, tmp_path, "policy", "uav_policy_node", "policy_node",
                           {"uav_id": 3}, ns="/uav3")
            mission.procs["uav3"] = policy          # stopped with the mission
            mission.wait_until(lambda s: s["step"] >= 3, 60, "step 3")
            pol = AsyncParameterClient(node, "/uav3/policy_node")
            sim = AsyncParameterClient(node, "/sim_node")
            assert pol.wait_for_services(30) and sim.wait_for_services(30)
            # the simulator's process holds two nodes, each under its own name (issue 11.1)
            end, names = time.monotonic() + 20, []
            while time.monotonic() < end and ("sim_services", "/") not in names:
                executor.spin_once(timeout_sec=0.1)
                names = node.get_node_names_and_namespaces()
            assert names.count(("sim_node", "/")) == 1, names
            assert names.count(("sim_services", "/")) == 1, names
            (r,) = _set(pol, node, executor, [Parameter("backend", value="random")])
            assert not r.successful and "read-only" in r.reason, r
            (r,) = _set(pol, node, executor, [Parameter("use_sim_time", value=True)])
            assert not r.successful and "use_sim_time" in r.reason, r
            fut = pol.describe_parameters(["backend", "intent_deadline_s"])
            executor.spin_until_future_complete(fut, timeout_sec=20)
            assert all(d.read_only for d in fut.result().descriptors)
            # a dynamic one: the simulator's step period, checked, then applied
            (r,) = _set(sim, node, executor, [Parameter("step_period_s", value=1e6)])
            assert not r.successful, r
            (r,) = _set(sim, node, executor, [Parameter("step_period_s", value=0.5)])
            assert r.successful, r
            time.sleep(0.6)                       # the round under way ends
            s0, t0 = mission.status()["step"], time.monotonic()
            time.sleep(2.0)
            rate = (mission.status()["step"] - s0) / (time.monotonic() - t0)
            assert rate <= 2.5, f"{rate:.1f} steps/s with step_period_s 0.5"
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_the_last_state_and_status_are_latched_for_a_late_subscriber(tmp_path, domain,
                                                                      monkeypatch):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from uav_coverage_msgs.msg import AgentStates
    from uav_coverage_ros import qos

    mission = RosMission(scenario(tmp_path), tmp_path / "run", uav_ids=(0, 1),
                         deadline_s=0.5, record=False, domain=domain)
    with mission:
        mission.start()
        final = mission.wait_done(120)
        time.sleep(1.0)                           # nothing is published any more
        t0 = time.monotonic()
        out = subprocess.run([sys.executable, "-m", "uav_coverage_sim.swarm_ctl", "--timeout",
                              "10", "status"], env=mission.env, capture_output=True, text=True,
                             timeout=60)
        waited = time.monotonic() - t0
        # a node that comes after the mission gets its final state at once, as a policy node
        # started late gets the current one (it subscribes with qos.STATE)
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain.id)
        node = rclpy.create_node("late_joiner", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        states = []
        node.create_subscription(AgentStates, "/swarm/state",
                                 lambda m: states.append((int(m.step), len(m.decision_order))),
                                 qos.STATE)
        try:
            end = time.monotonic() + 15
            while not states and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.1)
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert out.returncode == 0 and got["success"], out.stdout + out.stderr
    assert got["done"] and got["step"] == final["step"]
    assert waited < 9.0
    assert states and states[-1] == (final["step"], 0), states   # the final state: no order


def test_a_policy_node_that_cannot_start_stops_the_mission(tmp_path, domain):
    missing = tmp_path / "none.onnx"
    mission = RosMission(scenario(tmp_path), tmp_path / "run", policy="onnx", uav_ids=(0, 1),
                         record=False, domain=domain,
                         policy_params={"model_path": str(missing)})
    t0 = time.monotonic()
    with mission:
        mission.start()
        with pytest.raises(RosMissionError, match=r"node uav[01] exited with status 2") as e:
            mission.wait_done(120)
    assert "model_path" in str(e.value) and time.monotonic() - t0 < 60
    assert not any(p.running for p in mission.procs.values())


def test_a_policy_node_that_dies_mid_mission_stops_the_mission(tmp_path, domain):
    mission = RosMission(scenario(tmp_path, max_steps=100000), tmp_path / "run",
                         uav_ids=(0, 1), record=False, domain=domain, step_period_s=0.05)
    with mission:
        mission.start()
        mission.wait_until(lambda s: s["step"] >= 3, 90, "step 3")
        os.killpg(mission.procs["uav1"].popen.pid, signal.SIGKILL)   # a crash, not kill()
        with pytest.raises(RosMissionError, match="node uav1 exited"):
            mission.wait_until(lambda s: False, 30, "never")
    assert not mission.procs["sim"].running
