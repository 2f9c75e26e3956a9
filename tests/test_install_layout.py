"""The colcon install tree, as `ros2 run` and launch look at it, and the ROS-free workspace env.

Checks the built workspace (after `make setup`): every declared executable in
install/<pkg>/lib/<pkg>/, each package's ament index marker and share/<pkg>/package.xml,
the package manifests (format 3, valid for catkin_pkg), .venv/bin/uav-coverage, and that
uav_coverage_core.workspace gives a child process with nothing sourced what
`source install/setup.bash` gives it.
"""
import configparser
import os
import subprocess
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

from uav_coverage_core import workspace

ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / "install"
VENV = ROOT / ".venv"

PYTHON_PACKAGES = {
    "uav_coverage_core": [],
    "uav_coverage_tools": ["uav-coverage"],
    "uav_coverage_bringup": [],
    "uav_coverage_ros": [],
    "uav_coverage_sim": ["sim_node", "recorder_node"],
    "uav_policy_node": ["policy_node"],
    "llm_teacher_node": ["teacher_node"],
    "uav_mavlink_bridge": ["bridge_node"],
}
ALL_PACKAGES = ["uav_coverage_msgs", *PYTHON_PACKAGES]
EXECUTABLES = [(pkg, exe) for pkg, exes in PYTHON_PACKAGES.items() for exe in exes]

# What a user's shell has before sourcing anything (plus HOME for DDS/ROS log folders).
CLEAN = {"HOME": os.environ.get("HOME", "/root"), "PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"}


@pytest.mark.parametrize("pkg,exe", EXECUTABLES)
def test_executable_installed_where_ros2_run_looks(pkg, exe):
    path = INSTALL / pkg / "lib" / pkg / exe
    assert path.is_file(), f"{path} missing: console_scripts in src/{pkg}/setup.py + setup.cfg"
    assert os.access(path, os.X_OK)
    shebang = path.read_text().splitlines()[0]
    assert shebang.startswith("#!") and str(VENV / "bin" / "python") in shebang, shebang
    assert not (INSTALL / pkg / "bin" / exe).exists(), "scripts must not land in bin/"
    assert workspace.ros_executable(pkg, exe, root=ROOT) == path


@pytest.mark.parametrize("pkg", ALL_PACKAGES)
def test_ament_index_marker_and_manifest(pkg):
    prefix = INSTALL / pkg
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / pkg
    assert marker.is_file(), f"{marker} missing"
    installed = prefix / "share" / pkg / "package.xml"
    assert installed.is_file()
    assert installed.read_text() == (ROOT / "src" / pkg / "package.xml").read_text()


NODE_PACKAGES = [pkg for pkg, exes in PYTHON_PACKAGES.items()
                 if pkg not in ("uav_coverage_core", "uav_coverage_tools", "uav_coverage_ros",
                                "uav_coverage_bringup")]


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_python_package_share_folders_and_setup_cfg(pkg):
    if pkg == "uav_coverage_bringup":   # the launch files, params, scenarios and maps
        share = INSTALL / pkg / "share" / pkg
        assert (share / "launch" / "swarm.launch.py").is_file()
        for name in ("sim", "policy", "recorder", "teacher", "bridge"):
            assert workspace.params_file(name, workspace.workspace_env(ROOT)) == \
                share / "params" / f"{name}.yaml"
        assert (share / "scenarios" / "demo.yaml").is_file()
        assert (share / "maps" / "movingai" / "room-32-32-4.map").is_file()
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "src" / pkg / "setup.cfg")
    assert cfg.get("develop", "script_dir") == f"$base/lib/{pkg}"
    assert cfg.get("install", "install_scripts") == f"$base/lib/{pkg}"
    assert (ROOT / "src" / pkg / "resource" / pkg).is_file()


@pytest.mark.parametrize("pkg", ALL_PACKAGES)
def test_package_xml_format3_valid(pkg):
    manifest = parse_package(str(ROOT / "src" / pkg / "package.xml"))  # validates, raises
    assert manifest.package_format == 3
    assert manifest.name == pkg
    build_type = "ament_cmake" if pkg == "uav_coverage_msgs" else "ament_python"
    assert manifest.get_build_type() == build_type
    assert manifest.maintainers and all("@" in m.email for m in manifest.maintainers)
    runs = {d.name for d in manifest.exec_depends}
    if pkg in ("uav_coverage_sim", "uav_policy_node", "llm_teacher_node"):
        assert {"rclpy", "uav_coverage_msgs", "uav_coverage_core", "uav_coverage_ros"} <= runs
    # which node package may name another (one whose launch file it starts):
    # test_package_structure.py::test_node_packages_depend_on_the_shared_package
    if pkg == "uav_coverage_core":
        assert "rclpy" not in runs, "the core is ROS-free"


def test_msgs_package_declares_interface_group():
    manifest = parse_package(str(ROOT / "src" / "uav_coverage_msgs" / "package.xml"))
    assert [g.name for g in manifest.member_of_groups] == ["rosidl_interface_packages"]
    assert {"rosidl_default_generators"} <= {d.name for d in manifest.buildtool_depends}


def test_venv_console_script():
    script = VENV / "bin" / "uav-coverage"
    assert script.is_file() and os.access(script, os.X_OK), "make setup installs the tools -e"
    assert "uav_coverage_tools.cli.main" in script.read_text()


def test_workspace_root_found_from_a_subfolder(monkeypatch):
    monkeypatch.delenv(workspace.ENV_ROOT, raising=False)
    assert workspace.find_workspace_root(ROOT / "src" / "uav_coverage_msgs" / "msg") == ROOT
    monkeypatch.setenv(workspace.ENV_ROOT, str(ROOT / "src"))
    with pytest.raises(workspace.WorkspaceError, match=workspace.ENV_ROOT):
        workspace.find_workspace_root()


def test_installed_packages_dependencies_first():
    order = workspace.installed_packages(ROOT)
    assert sorted(order) == sorted(ALL_PACKAGES)
    for pkg in PYTHON_PACKAGES:
        if pkg not in ("uav_coverage_core", "uav_coverage_tools"):
            assert order.index("uav_coverage_msgs") < order.index(pkg)
        if pkg != "uav_coverage_core":
            assert order.index("uav_coverage_core") < order.index(pkg)
    for pkg in NODE_PACKAGES:
        assert order.index("uav_coverage_ros") < order.index(pkg)


def test_ros_executable_errors_name_the_problem():
    env = workspace.workspace_env(ROOT, base=CLEAN)
    with pytest.raises(workspace.WorkspaceError, match="no_such_pkg.*not in the ament index"):
        workspace.ros_executable("no_such_pkg", "x", env=env)
    with pytest.raises(workspace.WorkspaceError, match="no executable 'nope'.*sim_node"):
        workspace.ros_executable("uav_coverage_sim", "nope", env=env)


def test_workspace_env_equals_sourced_setup_bash():
    sourced = subprocess.run(
        ["bash", "-c", "source install/setup.bash && env -0"], cwd=ROOT, env=CLEAN,
        capture_output=True, check=True, timeout=60).stdout.decode()
    sourced = dict(item.split("=", 1) for item in sourced.split("\0") if "=" in item)
    mine = workspace.workspace_env(ROOT, base=CLEAN)
    for name in ("PYTHONPATH", "AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "COLCON_PREFIX_PATH"):
        assert mine[name] == sourced[name], name
    split = lambda v: [p for p in v.split(os.pathsep) if p]  # noqa: E731
    assert split(mine["LD_LIBRARY_PATH"])[: len(split(sourced["LD_LIBRARY_PATH"]))] == \
        split(sourced["LD_LIBRARY_PATH"])
    assert str(VENV / "lib") in split(mine["LD_LIBRARY_PATH"])
    assert mine["_ROS_WHEELS_BOOTSTRAP_COMPLETE"] == "1"
    assert split(mine["PATH"])[0] == str(VENV / "bin")


def test_child_with_workspace_env_imports_msgs_without_reexec():
    env = workspace.workspace_env(ROOT, base=CLEAN)
    code = (
        "import os\n"
        "import uav_coverage_core\n"
        "from uav_coverage_msgs.msg import Intent\n"
        "from uav_coverage_msgs.srv import AddUav\n"
        "from rclpy.serialization import serialize_message, deserialize_message\n"
        "m = Intent(uav_id=5, source='greedy')\n"
        "assert deserialize_message(serialize_message(m), Intent) == m\n"
        "r = AddUav.Request(uav_id=9, radius=2)\n"
        "assert deserialize_message(serialize_message(r), AddUav.Request) == r\n"
        "print(os.environ['LD_LIBRARY_PATH'])\n"
        "print(uav_coverage_core.__file__)\n"
    )
    out = subprocess.run([str(VENV / "bin" / "python"), "-c", code], env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    ld_path, core_file = out.stdout.splitlines()
    # The wheels' bootstrap, had it re-executed the child, would have rebuilt this from a set.
    assert ld_path == env["LD_LIBRARY_PATH"]
    assert Path(core_file).resolve().is_relative_to(ROOT / "src" / "uav_coverage_core")


def test_child_without_workspace_env_cannot_import_msgs():
    """The control for the test above: with nothing sourced the generated module is not found."""
    out = subprocess.run([str(VENV / "bin" / "python"), "-c", "import uav_coverage_msgs.msg"],
                         env=dict(CLEAN), capture_output=True, text=True, timeout=120)
    assert out.returncode != 0 and "uav_coverage_msgs" in out.stderr


def test_reexec_in_workspace_env_lets_a_clean_process_import_msgs(tmp_path):
    """What the CLI does: started with nothing sourced, from any folder, it re-executes once."""
    code = ("from uav_coverage_core.workspace import reexec_in_workspace_env\n"
            "reexec_in_workspace_env()\n"
            "import os, uav_coverage_msgs.msg\n"
            "print(os.environ['_UAV_COVERAGE_WORKSPACE_ENV'])\n")
    out = subprocess.run([str(VENV / "bin" / "python"), "-c", code], cwd=tmp_path,
                         env=dict(CLEAN), capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(ROOT)


def test_sourced_workspace_has_the_venv_underlay_as_a_ros_install_has_its_own():
    """What `source .venv/bin/activate && source install/setup.bash` gives a ROS user: the
    wheels' packages (the venv's share/) on AMENT_PREFIX_PATH after the workspace, so the
    ament index finds rclpy and std_msgs (`ros2 pkg prefix rclpy`, `ros2 interface show`)."""
    code = ("import os\n"
            "from ament_index_python.packages import get_package_prefix, "
            "get_package_share_directory\n"
            "print(os.environ['AMENT_PREFIX_PATH'])\n"
            "print(get_package_prefix('rclpy'))\n"
            "print(get_package_share_directory('std_msgs'))\n"
            "print(get_package_prefix('uav_policy_node'))\n")
    out = subprocess.run(
        ["bash", "-c", "source .venv/bin/activate && source install/setup.bash && "
                       "python -c \"$0\"", code], cwd=ROOT, env=CLEAN,
        capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    ament, rclpy_prefix, std_share, policy_prefix = out.stdout.splitlines()
    parts = ament.split(os.pathsep)
    assert str(VENV) in parts and parts[-1] == str(VENV), ament   # the underlay comes last
    assert Path(rclpy_prefix) == VENV
    assert (Path(std_share) / "msg" / "Header.msg").is_file()
    assert Path(policy_prefix) == INSTALL / "uav_policy_node"      # the overlay wins
    assert (VENV / "local_setup.bash").is_file()
    assert f'COLCON_CURRENT_PREFIX="{VENV}"' in (INSTALL / "setup.bash").read_text()
    assert workspace.chained_underlays(ROOT) == [VENV]


def test_the_student_is_installed_and_found_through_the_ament_index_from_any_folder(tmp_path):
    share = INSTALL / "uav_policy_node" / "share" / "uav_policy_node"
    installed = share / "models" / "student.onnx"
    assert installed.is_file()
    assert installed.read_bytes() == (ROOT / "models" / "student.onnx").read_bytes()
    env = workspace.workspace_env(ROOT, base=CLEAN)
    code = ("from uav_policy_node.backend import make_backend\n"
            "p = make_backend('onnx')\n"
            "print(p.model_path)\n")
    out = subprocess.run([str(VENV / "bin" / "python"), "-c", code], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip()) == installed     # the share/ copy, not the source tree
