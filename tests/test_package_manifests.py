"""Every package.xml against the code (imports read by ``package_rules``), the launch files and
rosdep: each package names what it imports; the onboard library names numpy, onnxruntime and
PyYAML only, and its three corners that import more (bags, the image and GeoJSON map readers,
the LLM backends) do so lazily or are named by every package that uses them; every key
resolves under rosdep; exec_depends cover what a launch file starts.
"""
import ast
import sys

import pytest

import package_rules as rules
from package_rules import BRINGUP, CORE, NODE_PACKAGES, ROOT, ROS_MODULES, SHARED, SRC, TOOLS

WORKSPACE_PACKAGES = {p.parent.name for p in SRC.glob("*/package.xml")}
ROS_PACKAGES = ROS_MODULES | WORKSPACE_PACKAGES
# third-party module -> the rosdep key a package.xml names for it
ROSDEP_KEYS = {
    "numpy": "python3-numpy", "yaml": "python3-yaml", "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm", "onnxruntime": "python3-onnxruntime-pip",
    "onnx": "python3-onnx-pip", "torch": "python3-torch", "rosbags": "python3-rosbags-pip",
    "mcap": "python3-mcap-pip", "pymavlink": "python3-pymavlink-pip",
    "google": "python3-google-genai-pip", "openai": "python3-openai-pip",
    "httpx": "python3-httpx", "httpx2": "python3-httpx",
    "PIL": "python3-pil", "shapely": "python3-shapely",
}
# What a drone installs for the onboard library, and nothing else at module level.
ONBOARD_KEYS = {"python3-numpy", "python3-yaml", "python3-onnxruntime-pip"}
# The onboard library's corners that import more: {module prefix: (extra, its modules)}. A
# package importing a corner names the corner's keys (the core's setup.py: extras_require).
CORNERS = {
    f"{CORE}.bags": ("bags", {"rosbags", "mcap"}),
    f"{CORE}.scenario.maps.rosmap": ("maps", {"PIL"}),
    f"{CORE}.scenario.maps.geojson": ("maps", {"shapely"}),
    f"{CORE}.teacher.backends.gemini": ("llm", {"google", "httpx", "httpx2"}),
    f"{CORE}.teacher.backends.openai_backend": ("llm", {"openai", "httpx", "httpx2"}),
    f"{CORE}.teacher.backends.http_guard": ("llm", {"httpx", "httpx2"}),
}
# Keys that ros/rosdistro resolves (read from a fetched copy of github.com/ros/rosdistro,
# 2026-08-22): rosdep/python.yaml defines the python3-* ones, jazzy/distribution.yaml
# releases the ROS packages. Everything else a package.xml names is a package of this
# workspace or a key of its own rosdep file, rosdep/uav_coverage.yaml.
ROSDISTRO_PYTHON_KEYS = {
    "python3-numpy", "python3-yaml", "python3-matplotlib", "python3-tqdm", "python3-torch",
    "python3-onnxruntime-pip", "python3-rosbags-pip", "python3-openai-pip",
    "python3-pymavlink-pip", "python3-httpx", "python3-serial", "python3-pytest",
    "python3-pil", "python3-shapely",
}
ROSDISTRO_JAZZY_PACKAGES = ROS_MODULES - {"uav_coverage_msgs"} | {
    "ament_cmake", "rosidl_default_generators", "rosidl_default_runtime"}
REPO_ROSDEP_FILE = ROOT / "rosdep" / "uav_coverage.yaml"


def manifest(package: str):
    from catkin_pkg.package import parse_package

    return parse_package(str(SRC / package / "package.xml"))


def exec_depends(package: str) -> set[str]:
    return {d.name for d in manifest(package).exec_depends}


def corner_of(path) -> tuple | None:
    dotted = ".".join(path.relative_to(SRC / CORE).with_suffix("").parts)
    return next((c for prefix, c in CORNERS.items() if dotted.startswith(prefix)), None)


def needed_keys(package: str) -> set[str]:
    """The exec_depend keys ``package``'s imports call for: its own third-party imports (in the
    core: outside the corners), the ROS and workspace packages, the keys of every core corner
    it imports."""
    keys = set()
    for path in rules.package_files(package):
        corner = corner_of(path) if package == CORE else None
        for name in rules.imports_of(path, package):
            top = name.split(".")[0]
            if not rules.third_party(name, package):
                continue
            if top in ROS_PACKAGES:
                keys.add(top)
                keys |= {ROSDEP_KEYS[m] for prefix, (_, mods) in CORNERS.items()
                         if name.startswith(prefix) and package != CORE for m in mods}
            elif corner and top in corner[1]:
                continue           # named by the corner's users
            else:
                assert top in ROSDEP_KEYS, (f"{path.relative_to(ROOT)} imports {top}: add its "
                                            "rosdep key to ROSDEP_KEYS and to package.xml")
                keys.add(ROSDEP_KEYS[top])
    return keys


@pytest.mark.parametrize("package", rules.ALL_PYTHON_PACKAGES)
def test_package_xml_names_every_package_its_code_imports(package):
    runs = exec_depends(package)
    need = needed_keys(package)
    assert need - runs == set(), f"src/{package}/package.xml lacks exec_depend {need - runs}"
    stale = {d for d in runs & ROS_PACKAGES if d not in need and d != "uav_coverage_msgs"}
    if package == TOOLS:             # the runners start these nodes as processes
        stale -= set(NODE_PACKAGES)
    assert stale == set(), f"src/{package}/package.xml depends on {stale}, imported nowhere"


def test_the_onboard_library_names_numpy_onnxruntime_and_yaml_only():
    assert exec_depends(CORE) - {"python3-pytest"} == ONBOARD_KEYS
    setup = ast.parse((SRC / CORE / "setup.py").read_text())
    kwargs = {kw.arg: ast.literal_eval(kw.value) for n in ast.walk(setup)
              if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup"
              for kw in n.keywords if kw.arg in ("install_requires", "extras_require")}
    assert sorted(kwargs["install_requires"]) == ["PyYAML", "numpy", "onnxruntime"]
    assert set(kwargs["extras_require"]) == {extra for extra, _ in CORNERS.values()}


def test_the_rest_of_the_onboard_library_reaches_a_corner_only_lazily():
    """Loading any other module of the core loads no corner, so none of their SDKs: only using
    a map reader, an LLM backend or the bags needs one (the drone's own check, with a fresh
    environment: test_drone_without_torch.py)."""
    for path in rules.package_files(CORE):
        if corner_of(path):
            continue
        for name, top_level in rules.imports_of(path, CORE).items():
            assert not (top_level and any(name.startswith(p) for p in CORNERS)), \
                f"{path.relative_to(ROOT)} imports {name} when it loads"


def test_the_manifest_check_sees_a_corner_used_without_its_keys(monkeypatch):
    """The control: a package importing the bags without naming rosbags is caught."""
    real = rules.imports_of

    def more(path, package, src=SRC):
        names = dict(real(path, package, src))
        if package == SHARED and path.name == "names.py":
            names[f"{CORE}.bags.reader"] = True
        return names

    monkeypatch.setattr(rules, "imports_of", more)
    assert {"python3-rosbags-pip", "python3-mcap-pip"} <= needed_keys(SHARED) - exec_depends(SHARED)


def repo_rosdep_keys() -> dict:
    import yaml

    return yaml.safe_load(REPO_ROSDEP_FILE.read_text())


def all_keys(package: str) -> set[str]:
    m = manifest(package)
    groups = (m.build_depends, m.buildtool_depends, m.build_export_depends, m.exec_depends,
              m.test_depends, m.doc_depends)
    return {d.name for g in groups for d in g}


@pytest.mark.parametrize("package", sorted(WORKSPACE_PACKAGES))
def test_every_key_a_package_xml_names_resolves(package):
    """``rosdep install --from-paths src`` can resolve every key: a workspace package, a key
    rosdistro defines, or one of the repository's own rosdep file."""
    known = WORKSPACE_PACKAGES | ROSDISTRO_PYTHON_KEYS | ROSDISTRO_JAZZY_PACKAGES
    unknown = all_keys(package) - known - set(repo_rosdep_keys())
    assert unknown == set(), (f"src/{package}/package.xml: {sorted(unknown)} resolve nowhere: "
                              "use a key of rosdistro's rosdep/python.yaml or add one to "
                              "rosdep/uav_coverage.yaml")


def pinned_requirements() -> dict[str, str]:
    pins = {}
    for req in (ROOT / "requirements").glob("*.txt"):
        for line in req.read_text().splitlines():
            line = line.split("#")[0].strip()
            if "==" in line:
                name, version = line.split("==")
                pins[name.split("[")[0].lower()] = version
    return pins


def test_the_repo_rosdep_file_installs_pinned_pypi_packages_each_used():
    """Each key of rosdep/uav_coverage.yaml is a pip install of a package requirements/
    pins, for Debian and Ubuntu at least, named by some package.xml, and not one rosdistro
    already has."""
    pins = pinned_requirements()
    keys = repo_rosdep_keys()
    used = set().union(*(all_keys(p) for p in WORKSPACE_PACKAGES))
    assert keys and not set(keys) & ROSDISTRO_PYTHON_KEYS
    for key, rule in keys.items():
        assert key.endswith("-pip") and key in used, key
        for os_name in ("debian", "ubuntu"):
            for name in rule[os_name]["pip"]["packages"]:
                assert name.lower() in pins, f"{key}: {name} is not pinned in requirements/"


def launched_packages(folder) -> set[str]:
    """The packages whose executables the launch files in ``folder`` start (``Node(package=``)."""
    out = set()
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "Node":
                for kw in node.keywords:
                    if kw.arg == "package" and isinstance(kw.value, ast.Constant):
                        out.add(kw.value.value)
    return out


def test_only_the_bringup_package_has_launch_files():
    assert sorted(p.parent.parent.name for p in SRC.glob("*/launch/*.py")) and \
        {p.parent.parent.name for p in SRC.glob("*/launch/*.py")} == {BRINGUP}


def test_exec_depends_cover_what_the_launch_files_start():
    launched = launched_packages(SRC / BRINGUP / "launch")
    assert launched >= {"uav_coverage_sim", "uav_policy_node"}
    need = launched | {"launch", "launch_ros"}
    runs = exec_depends(BRINGUP)
    assert need - runs == set(), f"src/{BRINGUP}/package.xml lacks exec_depend {need - runs}"


def test_the_launch_check_sees_a_package_a_launch_file_starts(tmp_path):
    """The control: a launch file starting another package's node is seen."""
    (tmp_path / "a.launch.py").write_text(
        "from launch_ros.actions import Node\n"
        "def f():\n    return [Node(package='uav_policy_node', executable='policy_node')]\n")
    assert launched_packages(tmp_path) == {"uav_policy_node"}
    assert sys.stdlib_module_names
