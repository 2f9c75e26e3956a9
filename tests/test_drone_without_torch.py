"""A drone needs no torch: a fresh virtual environment gets only what the policy node, the
shared ROS package and the onboard library declare (their package.xml keys, resolved as rosdep
would: the ROS wheels for the ROS keys, the pinned PyPI package for each python3-* key; the
onboard library's own setup.py install_requires), then its policy nodes fly the ONNX student in
a mission against the simulator of this workspace, over real DDS. The mission must be the one
the student flies headless; torch, the LLM SDKs, matplotlib and the tools must not even be
importable there.
"""
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

from uav_coverage_core.planners.registry import make_planner
from uav_coverage_core.scenario.loader import load_scenario
from uav_coverage_tools.runner.headless import run_mission, summary
from uav_coverage_tools.runner.ros_mission import RosMission, pick_domain
from uav_coverage_tools.runner.ros_processes import NodeProcess, node_command
from uav_coverage_tools.runner.ros_summary import summary_from_bag

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
DRONE_PACKAGES = ("uav_policy_node", "uav_coverage_ros", "uav_coverage_core")
# rosdep keys -> what installs them on a drone (rosdistro's rosdep/python.yaml pip names; the
# ROS packages come with the Jazzy wheels of requirements/ros.txt; uav_coverage_msgs is built)
PIP_OF_KEY = {"python3-numpy": "numpy", "python3-yaml": "PyYAML",
              "python3-onnxruntime-pip": "onnxruntime"}
ROS_KEYS = {"rclpy", "rcl_interfaces", "builtin_interfaces", "ament_index_python", "std_msgs",
            "rosidl_default_runtime"}
NEVER = ("torch", "google.genai", "openai", "matplotlib", "onnx", "tqdm", "uav_coverage_tools",
         "rosbags", "pymavlink")
SCENARIO = """\
name: drone-venv
seed: 5
grid: {width: 10, height: 10}
threshold: 0.95
max_steps: 60
obstacles: {static: [[4, 4], [4, 5], [7, 2]]}
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 2, start: [9, 9]}
"""


def pins() -> dict[str, str]:
    out = {}
    for req in (ROOT / "requirements").glob("*.txt"):
        for line in req.read_text().splitlines():
            line = line.split("#")[0].strip()
            if "==" in line:
                name, version = line.split("==")
                out[name.split("[")[0].lower()] = version
    return out


def drone_keys() -> set[str]:
    """The exec_depend keys of the drone's packages, through the workspace packages they name."""
    todo, seen, keys = list(DRONE_PACKAGES), set(), set()
    workspace = {p.parent.name for p in SRC.glob("*/package.xml")}
    while todo:
        pkg = todo.pop()
        if pkg in seen:
            continue
        seen.add(pkg)
        for dep in parse_package(str(SRC / pkg / "package.xml")).exec_depends:
            (todo.append if dep.name in workspace else keys.add)(dep.name)
    return keys


def run(cmd, **kw):
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, **kw)
    assert proc.returncode == 0, f"{cmd}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="module")
def drone(tmp_path_factory):
    """(venv folder, env of a drone's process): the fresh environment, built once."""
    keys = drone_keys()
    unknown = keys - set(PIP_OF_KEY) - ROS_KEYS - {"uav_coverage_msgs"}
    assert not unknown, f"the drone's packages name {unknown}: say how a drone installs them"
    venv = tmp_path_factory.mktemp("drone") / "venv"
    run([sys.executable, "-m", "venv", str(venv)])
    py = venv / "bin" / "python"
    p = pins()
    constraints = venv.parent / "constraints.txt"
    constraints.write_text("".join(f"{n}=={v}\n" for n, v in sorted(p.items())))
    pip = [str(py), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    wanted = [f"{PIP_OF_KEY[k]}=={p[PIP_OF_KEY[k].lower()]}" for k in sorted(keys & set(PIP_OF_KEY))]
    run(pip + ["-r", str(ROOT / "requirements" / "ros.txt"), f"setuptools=={p['setuptools']}",
               *wanted])
    # copies, so pip's in-tree build leaves nothing in src/; the model the node installs
    copies = venv.parent / "src"
    for pkg in DRONE_PACKAGES:
        shutil.copytree(SRC / pkg, copies / pkg, ignore=shutil.ignore_patterns(
            "build", "*.egg-info", "__pycache__"))
    (copies.parent / "models").mkdir()
    shutil.copy(ROOT / "models" / "student.onnx", copies.parent / "models" / "student.onnx")
    # the onboard library with its own install_requires; the ROS packages as colcon would
    run(pip + ["--no-build-isolation", "-c", str(constraints), str(copies / "uav_coverage_core")])
    run(pip + ["--no-build-isolation", "--no-deps", str(copies / "uav_coverage_ros"),
               str(copies / "uav_policy_node")])
    assert (venv / "share" / "uav_policy_node" / "models" / "student.onnx").is_file()
    # `ros2 run` looks in <prefix>/lib/<pkg>/ (colcon's setup.cfg place); pip put it in bin/
    (venv / "lib" / "uav_policy_node").mkdir(exist_ok=True)
    (venv / "lib" / "uav_policy_node" / "policy_node").symlink_to(venv / "bin" / "policy_node")
    msgs = ROOT / "install" / "uav_coverage_msgs"
    env = {"HOME": os.environ.get("HOME", "/root"), "LANG": "C.UTF-8",
           "PATH": f"{venv / 'bin'}:/usr/bin:/bin", "VIRTUAL_ENV": str(venv),
           "AMENT_PREFIX_PATH": f"{msgs}:{venv}",
           "PYTHONPATH": str(msgs / "lib" / "python3.11" / "site-packages"),
           "LD_LIBRARY_PATH": str(msgs / "lib"), "PYTHONUNBUFFERED": "1",
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "RCUTILS_COLORIZED_OUTPUT": "0"}
    return venv, env


def test_the_drone_environment_has_no_torch_no_llm_sdk_and_no_tools(drone):
    venv, env = drone
    code = ("import importlib.util as u, sys\n"
            "import uav_policy_node.policy_node, uav_coverage_core.planners.student\n"
            "def has(m):\n"
            "    try:\n        return u.find_spec(m) is not None\n"
            "    except ModuleNotFoundError:\n        return False\n"
            f"print([m for m in {NEVER!r} if has(m)])\n"
            "print(sorted({m.split('.')[0] for m in sys.modules}))\n")
    out = run([str(venv / "bin" / "python"), "-c", code], env=env).stdout.splitlines()
    assert out[0] == "[]", f"importable on the drone: {out[0]}"
    loaded = set(eval(out[1]))
    assert {"rclpy", "numpy", "onnxruntime", "uav_coverage_core"} <= loaded
    free = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "list", "--format=freeze"],
                          capture_output=True, text=True, env=env).stdout.lower()
    assert "torch" not in free and "google-genai" not in free and "matplotlib" not in free


class DroneMission(RosMission):
    """The simulator and recorder from this workspace; each policy node from the drone's
    environment, as its own computer would start it."""

    drone_env: dict = {}

    def _start(self, name, pkg, exe, namespace="", params=None):
        if pkg != "uav_policy_node":
            return super()._start(name, pkg, exe, namespace, params)
        env = dict(self.drone_env, ROS_DOMAIN_ID=self.env["ROS_DOMAIN_ID"])
        cmd = node_command(pkg, exe, env=env, namespace=namespace, params=params)
        assert cmd[0].startswith(self.drone_env["VIRTUAL_ENV"]), cmd
        proc = NodeProcess(name, cmd, self.out_dir / "logs" / f"{name}.log").start(env)
        self.procs[name] = proc
        return proc


def test_a_drone_without_torch_flies_the_student_mission(drone, tmp_path):
    venv, env = drone
    sc = tmp_path / "drone.yaml"
    sc.write_text(SCENARIO)
    domain = pick_domain({}, ids=range(215, 225))
    DroneMission.drone_env = env
    mission = DroneMission(sc, tmp_path / "run", policy="onnx", uav_ids=(0, 1), domain=domain,
                           deadline_s=3.0)
    try:
        with mission:
            mission.start()
            mission.wait_done(120)
            time.sleep(0.5)
    finally:
        domain.release()
    log = (tmp_path / "run" / "logs" / "uav1.log").read_text()
    assert "onnx" in log.lower(), log[-2000:]
    scenario = load_scenario(sc)
    ros = summary_from_bag(tmp_path / "run" / "bag", scenario, "student")
    head = summary(run_mission(scenario, make_planner("student")))
    assert ros["reached"] and ros["trajectories"] == head["trajectories"]
    assert ros["steps"] == head["steps"]
