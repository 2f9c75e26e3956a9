"""What the workspace's packages are and how their imports are read, for the structure tests.

Every import of a file counts, those inside functions too; relative imports are resolved
inside the file's package. The roles:
  core    uav_coverage_core, the onboard library: ROS-free, imports no other package here;
  tools   uav_coverage_tools, the ground side: imports the core, no ROS and no node package;
  shared  uav_coverage_ros: imports the core and ROS, no node package, not the tools;
  nodes   the four node packages: the core, the shared package and ROS, never one another.
"""
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
CORE = "uav_coverage_core"
TOOLS = "uav_coverage_tools"
SHARED = "uav_coverage_ros"
BRINGUP = "uav_coverage_bringup"
NODE_PACKAGES = ("uav_coverage_sim", "uav_policy_node", "llm_teacher_node", "uav_mavlink_bridge")
ALL_PYTHON_PACKAGES = (CORE, TOOLS, SHARED, *NODE_PACKAGES)
ROS_MODULES = {"rclpy", "rcl_interfaces", "builtin_interfaces", "std_msgs", "nav_msgs",
               "geometry_msgs", "visualization_msgs", "uav_coverage_msgs", "launch",
               "launch_ros", "ament_index_python"}

# Each package's layers, lowest first: a module imports only from its own folder and lower
# layers (one layer's folders do not import each other either). The tools sit on the core.
LAYERS = {
    CORE: (("topics", "workspace", "swarm_rules", "geo", "launch_args"),  # names, rules
           ("scenario",),                                  # the mission's description
           ("world",),                                     # its rules and the round
           ("features",),
           ("planners",),
           ("bags", "teacher", "consensus")),
    TOOLS: (("runner",),                                   # missions headless and over ROS
            ("hosts", "learning"),                         # netns harness; training
            ("bench",),
            ("cli",)),                                     # the top: nothing imports it
}


def imports_of(path: Path, package: str, src: Path = SRC) -> dict[str, bool]:
    """{dotted name: imported at module level} for every import in ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = list(path.relative_to(src / package).with_suffix("").parts[:-1])
    top_level = {id(n) for n in tree.body}
    for n in tree.body:            # `try: import x` at module level is module level too
        if isinstance(n, (ast.Try, ast.If)):
            top_level.update(id(m) for m in ast.walk(n))
    names: dict[str, bool] = {}
    for node in ast.walk(tree):
        found = []
        if isinstance(node, ast.Import):
            found = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                found = [".".join(base + ([node.module] if node.module else []))]
            elif node.module:
                found = [node.module]
        for name in found:
            names[name] = names.get(name, False) or id(node) in top_level
    return names


def package_files(package: str, src: Path = SRC) -> list[Path]:
    """The package's modules: the files under src/<pkg>/<pkg>/ (not setup.py, not a build
    folder a pip install left)."""
    files = list((src / package / package).rglob("*.py"))
    assert files, f"no Python files under src/{package}"
    return files


def third_party(name: str, package: str) -> bool:
    top = name.split(".")[0]
    return top not in sys.stdlib_module_names and top != package


def offending(package: str, forbidden, src: Path = SRC) -> list[str]:
    out = []
    for path in package_files(package, src):
        for name in sorted(imports_of(path, package, src)):
            if name.split(".")[0] in forbidden:
                out.append(f"{path.relative_to(src.parent)} imports {name}")
    return out


def part_of(path: Path, package: str, src: Path = SRC) -> str:
    """The folder (or top-level module) of ``package`` that ``path`` belongs to."""
    rel = path.relative_to(src / package / package)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def layer_breaks(package: str, src: Path = SRC) -> list[str]:
    layer_of = {part: k for k, parts in enumerate(LAYERS[package]) for part in parts}
    out = []
    for path in package_files(package, src):
        part = part_of(path, package, src)
        if part == "__init__":
            continue
        assert part in layer_of, f"{package}: give {part} a layer in LAYERS"
        for name in sorted(imports_of(path, package, src)):
            bits = name.split(".")
            if bits[0] != package or len(bits) < 2 or bits[1] == part:
                continue
            if layer_of.get(bits[1], -1) >= layer_of[part]:
                out.append(f"{path.relative_to(src.parent)} imports {name}")
    return out
