"""The workspace's import rules, read from the source over every file of every package (lazy
imports too; roles in ``package_rules``): the onboard library imports neither ROS nor any
other package of the workspace, the tools import no ROS and no node package, node packages
import the core and the shared ROS-side package and never one another, and no layer of the core
or the tools imports its own or a higher one. The package.xml files: test_package_manifests.py.
"""
import sys

import pytest

import package_rules as rules
from package_rules import CORE, NODE_PACKAGES, ROS_MODULES, SHARED, TOOLS

WORKSPACE = {CORE, TOOLS, SHARED, rules.BRINGUP, *NODE_PACKAGES}


def test_every_python_package_has_a_role():
    """A new package under src/ must be given its rules here."""
    found = {p.parent.name for p in rules.SRC.glob("*/setup.py")}
    assert found == set(rules.ALL_PYTHON_PACKAGES) | {rules.BRINGUP}


def test_the_onboard_library_imports_no_ros_and_no_other_package():
    assert rules.offending(CORE, ROS_MODULES | WORKSPACE - {CORE}) == []


def test_the_tools_import_no_ros_and_no_node_package():
    """The runners start the nodes as processes (install/lib/<pkg>/<exe>), never import them."""
    assert rules.offending(TOOLS, ROS_MODULES | WORKSPACE - {CORE, TOOLS}) == []


def test_the_shared_ros_package_imports_no_node_package_and_no_tools():
    assert rules.offending(SHARED, set(NODE_PACKAGES) | {TOOLS, rules.BRINGUP}) == []


@pytest.mark.parametrize("package", NODE_PACKAGES)
def test_a_node_package_imports_the_core_and_the_shared_package_only(package):
    assert rules.offending(package, WORKSPACE - {package, CORE, SHARED}) == []


@pytest.mark.parametrize("package", [CORE, TOOLS])
def test_no_layer_imports_its_own_or_a_higher_one(package):
    """The runners never reach the CLI (nor through hosts/); world/ and scenario/ do not import
    each other."""
    assert rules.layer_breaks(package) == []


def test_the_layer_check_sees_a_runner_reaching_the_cli(tmp_path):
    """The control: a lazy import of the CLI in runner/, one of hosts/ from runner/, and two
    folders of one core layer importing each other."""
    for package, folder, text in (
            (TOOLS, "runner", "def f():\n    from ..cli.errors import CliError\n"
                              "    from ..hosts import netns\n"),
            (CORE, "bags", "from ..teacher import parse\n"),
            (CORE, "world", "from ..scenario.model import Scenario\n")):
        (tmp_path / package / package / folder).mkdir(parents=True)
        (tmp_path / package / package / folder / "x.py").write_text(text)
    assert rules.layer_breaks(TOOLS, tmp_path) == [
        f"{tmp_path.name}/{TOOLS}/{TOOLS}/runner/x.py imports {TOOLS}.cli.errors",
        f"{tmp_path.name}/{TOOLS}/{TOOLS}/runner/x.py imports {TOOLS}.hosts"]
    assert rules.layer_breaks(CORE, tmp_path) == [
        f"{tmp_path.name}/{CORE}/{CORE}/bags/x.py imports {CORE}.teacher"]


def test_the_checker_sees_an_import_of_another_node_package_or_the_tools(tmp_path):
    """The control: a node module importing another node package relatively-resolved and
    lazily, and the core importing the tools inside a function."""
    pkg = tmp_path / "uav_policy_node" / "uav_policy_node"
    pkg.mkdir(parents=True)
    (pkg / "x.py").write_text("from .chain import y\n\ndef f():\n"
                              "    from uav_coverage_sim.params import Param\n")
    names = rules.imports_of(pkg / "x.py", "uav_policy_node", tmp_path)
    assert names == {"uav_policy_node.chain": True, "uav_coverage_sim.params": False}
    assert rules.offending("uav_policy_node", {"uav_coverage_sim"}, tmp_path) == [
        f"{tmp_path.name}/uav_policy_node/uav_policy_node/x.py imports uav_coverage_sim.params"]
    core = tmp_path / CORE / CORE / "world"
    core.mkdir(parents=True)
    (core / "x.py").write_text("def f():\n    import uav_coverage_tools.cli\n")
    assert rules.offending(CORE, {TOOLS}, tmp_path) == [
        f"{tmp_path.name}/{CORE}/{CORE}/world/x.py imports uav_coverage_tools.cli"]


def test_module_level_is_told_from_lazy():
    """``imports_of`` marks what a module imports when it loads: the onboard-library manifest
    test relies on it."""
    path = rules.SRC / CORE / CORE / "planners" / "student.py"
    names = rules.imports_of(path, CORE)
    assert names["onnxruntime"] is True and names["numpy"] is True
    gemini = rules.imports_of(rules.SRC / CORE / CORE / "teacher" / "backends" / "gemini.py",
                              CORE)
    assert any(n.startswith("google") and not top for n, top in gemini.items())
    assert sys.stdlib_module_names  # the stdlib list third_party() relies on
