"""Find the colcon workspace and build the environment its ROS nodes need, without ROS.

The workspace root is the folder that holds `src/` and `install/` (colcon's isolated install,
one prefix per package under `install/`). `workspace_env()` computes, from the `.dsv` files
colcon writes into every prefix, the same PYTHONPATH, LD_LIBRARY_PATH, AMENT_PREFIX_PATH and
CMAKE_PREFIX_PATH that `source install/setup.bash` gives (its chained underlay, the venv,
included), with no bash involved. It also puts
`.venv/bin` on PATH and does what the ROS wheels' bootstrap (`ros_wheels_bootstrapper.pth`) would
do on every start of a venv Python: LD_LIBRARY_PATH gets `<venv>/lib` and the wheels'
`site-packages/ros_*.libs` folders, and `_ROS_WHEELS_BOOTSTRAP_COMPLETE=1` skips its re-exec.

`ros_executable(pkg, exe)` finds `<prefix>/lib/<pkg>/<exe>` the way `ros2 run` does: the first
prefix on AMENT_PREFIX_PATH whose ament index (`share/ament_index/resource_index/packages/<pkg>`)
knows the package.

This module imports nothing from ROS, so the CLI can call it before rclpy is importable.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

ENV_ROOT = "UAV_COVERAGE_WORKSPACE"   # set to force the workspace root
ENV_MARK = "_UAV_COVERAGE_WORKSPACE_ENV"  # set in an env made by workspace_env(): its root
BOOTSTRAP_FLAG = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"
INDEX_PACKAGES = Path("share", "ament_index", "resource_index", "packages")


class WorkspaceError(RuntimeError):
    """The workspace, its install tree or an executable in it is missing."""


def _is_root(path: Path) -> bool:
    return (path / "src").is_dir() and (path / "install").is_dir()


def find_workspace_root(start: str | os.PathLike | None = None) -> Path:
    """Return the workspace root: the nearest folder at or above `start` with src/ and install/.

    Looks, in order, at $UAV_COVERAGE_WORKSPACE, then upwards from `start` (when given), from
    this file (the core lives in <root>/src/uav_coverage_core) and from the current directory.
    Raises WorkspaceError, naming what to run, when none is found.
    """
    forced = os.environ.get(ENV_ROOT)
    if forced:
        root = Path(forced).resolve()
        if not _is_root(root):
            raise WorkspaceError(f"${ENV_ROOT}={forced} has no src/ and install/ folders: "
                                 "point it at the workspace root or unset it")
        return root
    starts = [Path(start)] if start is not None else []
    starts += [Path(__file__).resolve().parent, Path.cwd()]
    for begin in starts:
        begin = begin.resolve()
        for folder in (begin, *begin.parents):
            if _is_root(folder):
                return folder
    raise WorkspaceError("no workspace found (a folder with src/ and install/) above "
                         + ", ".join(str(s) for s in starts)
                         + ": run `make setup` in the repository first, or set $" + ENV_ROOT)


def venv_prefix(root: Path) -> Path:
    """The Python environment the nodes run in: <root>/.venv if it exists, else this interpreter's."""
    venv = root / ".venv"
    return venv if (venv / "bin" / "python").exists() else Path(sys.prefix)


def installed_packages(root: Path) -> list[str]:
    """Names of the packages in <root>/install, dependencies before their dependents.

    The order comes from colcon's `share/colcon-core/packages/<pkg>` files (run dependencies,
    `:` separated), as install/setup.bash uses it; ties are broken by name.
    """
    install = root / "install"
    deps: dict[str, set[str]] = {}
    for prefix in sorted(p for p in install.iterdir() if p.is_dir()):
        marker = prefix / "share" / "colcon-core" / "packages" / prefix.name
        if marker.is_file():
            text = marker.read_text().strip()
            deps[prefix.name] = {d for d in text.split(os.pathsep) if d}
    # colcon's own order (install/_local_setup_util_sh.py order_packages): repeatedly take
    # the alphabetically first package whose dependencies are all taken
    remaining = {name: {d for d in ds if d in deps} for name, ds in deps.items()}
    ordered: list[str] = []
    while remaining:
        ready = sorted(name for name, ds in remaining.items() if not ds)
        if not ready:
            raise WorkspaceError("dependency cycle in install/ between: "
                                 + ", ".join(sorted(remaining)))
        ordered.append(ready[0])
        del remaining[ready[0]]
        for ds in remaining.values():
            ds.discard(ordered[-1])
    return ordered


def _split(value: str | None) -> list[str]:
    return [p for p in (value or "").split(os.pathsep) if p]


def _apply_dsv(env: dict[str, str], prefix: Path, dsv: Path, seen: set[Path]) -> None:
    """Apply one colcon .dsv file (`type;NAME;value[;value...]` lines) to `env`.

    Follows colcon's own `_local_setup_util_sh.py`: a `source` line is followed through the
    .dsv twin of the script it names; relative values are relative to `prefix` (empty: the
    prefix itself); `prepend-non-duplicate` skips a value the variable already holds.
    """
    dsv = dsv.resolve()
    if dsv in seen or not dsv.is_file():
        return
    seen.add(dsv)
    for number, line in enumerate(dsv.read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        kind, sep, rest = line.partition(";")
        if not sep:
            raise WorkspaceError(f"{dsv}:{number}: no ';' after the type: rebuild with `make setup`")
        if kind == "source":
            twin = Path(os.path.splitext(rest)[0] + ".dsv")
            _apply_dsv(env, prefix, twin if twin.is_absolute() else prefix / twin, seen)
            continue
        name, _, values = rest.partition(";")
        if kind in ("set", "set-if-unset"):
            value = str(prefix / values) if values else str(prefix)
            value = value if os.path.exists(value) else values
            if kind == "set" or not env.get(name):
                env[name] = value
            continue
        if kind not in ("prepend-non-duplicate", "prepend-non-duplicate-if-exists",
                        "append-non-duplicate"):
            raise WorkspaceError(f"{dsv}:{number}: unknown colcon environment type '{kind}'")
        for value in values.split(";"):
            value = value if os.path.isabs(value) else str(prefix / value) if value else str(prefix)
            current = _split(env.get(name))
            if value in current or (kind.endswith("if-exists") and not os.path.exists(value)):
                continue
            current = current + [value] if kind.startswith("append") else [value] + current
            env[name] = os.pathsep.join(current)


def chained_underlays(root: Path) -> list[Path]:
    """The underlay prefixes ``install/setup.bash`` sources before the workspace (colcon
    chains every prefix of AMENT_PREFIX_PATH that has ``local_setup.*`` files at build time:
    here the venv, made an underlay by ``tools/venv_underlay.py``), in sourcing order."""
    setup = root / "install" / "setup.bash"
    out = []
    if setup.is_file():
        # colcon's prefix_chain.bash: COLCON_CURRENT_PREFIX="/underlay" then its local_setup
        for line in setup.read_text().splitlines():
            line = line.strip()
            if line.startswith('COLCON_CURRENT_PREFIX="/'):
                out.append(Path(line.split('"')[1]))
    return out


def _apply_underlay(env: dict[str, str], prefix: Path, seen: set[Path]) -> None:
    """What sourcing an underlay's ``local_setup.bash`` does: its ``local_setup.dsv`` when it
    has one (the venv), else what every ROS underlay does, prepend it to AMENT_PREFIX_PATH."""
    dsv = prefix / "local_setup.dsv"
    if dsv.is_file():
        _apply_dsv(env, prefix, dsv, seen)
    else:
        _prepend(env, "AMENT_PREFIX_PATH", [str(prefix)])


def _prepend(env: dict[str, str], name: str, items: list[str]) -> None:
    rest = [c for c in _split(env.get(name)) if c not in items]
    env[name] = os.pathsep.join(items + rest)


def workspace_env(root: str | os.PathLike | None = None,
                  base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment for a child process that runs the colcon-built nodes or imports the msgs.

    `base` (default: os.environ) is copied and extended as `source install/setup.bash` would
    extend it, plus the venv's bin/ on PATH and the ROS wheels' library folders on
    LD_LIBRARY_PATH with the bootstrap marked done. Raises WorkspaceError if install/ is empty.
    """
    root = find_workspace_root() if root is None else Path(root).resolve()
    env = dict(os.environ if base is None else base)
    packages = installed_packages(root)
    if not packages:
        raise WorkspaceError(f"{root / 'install'} holds no colcon-built package: run `make setup`")
    seen: set[Path] = set()
    for underlay in chained_underlays(root):
        _apply_underlay(env, underlay, seen)
    for name in packages:
        prefix = root / "install" / name
        _apply_dsv(env, prefix, prefix / "share" / name / "package.dsv", seen)
    env["COLCON_PREFIX_PATH"] = os.pathsep.join(
        [str(root / "install")] + [p for p in _split(env.get("COLCON_PREFIX_PATH"))
                                   if p != str(root / "install")])
    venv = venv_prefix(root)
    _prepend(env, "PATH", [str(venv / "bin")])
    ver = f"python{sys.version_info.major}.{sys.version_info.minor}"
    site = venv / "lib" / ver / "site-packages"
    wheel_libs = [str(p.resolve()) for p in sorted(site.glob("ros_*.libs")) if p.is_dir()]
    ld = _split(env.get("LD_LIBRARY_PATH"))
    extra = [str(venv / "lib")] + wheel_libs
    env["LD_LIBRARY_PATH"] = os.pathsep.join(ld + [p for p in extra if p not in ld])
    env[BOOTSTRAP_FLAG] = "1"
    env["VIRTUAL_ENV"] = str(venv)
    env[ENV_MARK] = str(root)
    return env


def ros_executable(pkg: str, exe: str, root: str | os.PathLike | None = None,
                   env: dict[str, str] | None = None) -> Path:
    """Path of `exe` of `pkg` as `ros2 run pkg exe` would find it: <prefix>/lib/<pkg>/<exe>.

    The prefix is the first entry of AMENT_PREFIX_PATH (from `env`, default workspace_env(root))
    whose ament index lists `pkg`. Raises WorkspaceError naming the package or executable.
    """
    env = workspace_env(root) if env is None else env
    prefixes = _split(env.get("AMENT_PREFIX_PATH"))
    for prefix in prefixes:
        if (Path(prefix) / INDEX_PACKAGES / pkg).is_file():
            path = Path(prefix) / "lib" / pkg / exe
            if path.is_file() and os.access(path, os.X_OK):
                return path
            found = sorted(p.name for p in (Path(prefix) / "lib" / pkg).glob("*")
                           if p.is_file() and os.access(p, os.X_OK))
            raise WorkspaceError(f"package '{pkg}' has no executable '{exe}' in {path.parent} "
                                 f"(it has: {', '.join(found) or 'none'}): check its setup.py "
                                 "console_scripts, then run `make setup`")
    raise WorkspaceError(f"package '{pkg}' is not in the ament index of AMENT_PREFIX_PATH="
                         f"{env.get('AMENT_PREFIX_PATH', '')!r}: run `make setup`")


BRINGUP = "uav_coverage_bringup"   # launch files, params/, scenarios/, maps/ in its share/


def package_share(pkg: str, env: dict[str, str] | None = None,
                  root: str | os.PathLike | None = None) -> Path | None:
    """<prefix>/share/<pkg> of the first AMENT_PREFIX_PATH entry whose ament index lists
    `pkg` (as ``ament_index_python.get_package_share_directory``), or None when none does."""
    env = workspace_env(root) if env is None else env
    for prefix in _split(env.get("AMENT_PREFIX_PATH")):
        if (Path(prefix) / INDEX_PACKAGES / pkg).is_file():
            return Path(prefix) / "share" / pkg
    return None


def params_file(node: str, env: dict[str, str] | None = None) -> Path | None:
    """The parameter file ``uav_coverage_bringup`` installs for ``node`` (``sim``, ``policy``,
    ``recorder``, ``teacher``, ``bridge``): share/uav_coverage_bringup/params/<node>.yaml, or
    None when the bringup package is not installed or has none."""
    share = package_share(BRINGUP, env)
    path = share / "params" / f"{node}.yaml" if share else None
    return path if path is not None and path.is_file() else None


def in_workspace_env(root: Path | None = None) -> bool:
    """True when this process already runs with workspace_env() (or a sourced install/setup.bash)."""
    root = find_workspace_root() if root is None else root
    lib = str(root / "install")
    return os.environ.get(BOOTSTRAP_FLAG) == "1" and any(
        p.startswith(lib) for p in _split(os.environ.get("LD_LIBRARY_PATH")))


def reexec_in_workspace_env(root: Path | None = None) -> None:
    """Re-execute this process once with workspace_env() unless it already has it.

    The dynamic loader reads LD_LIBRARY_PATH only at start-up, so a process that wants to import
    uav_coverage_msgs itself (rather than start nodes) calls this first. Does nothing when the
    environment is already right or when this process was already re-executed by it.
    """
    root = find_workspace_root() if root is None else root
    if in_workspace_env(root) or os.environ.get(ENV_MARK) == str(root):
        return
    env = workspace_env(root)
    os.execve(sys.executable, list(sys.orig_argv), env)


def checkout_root() -> Path:
    """The source checkout holding this package (``.../src/uav_coverage_core/...``)."""
    return Path(__file__).resolve().parents[3]


def shown_path(path, root=None) -> str:
    """A folder or file as reports and model metadata name it: relative to the repository
    when inside it, else by its name alone (the machine's folders are nobody else's)."""
    p = Path(str(path))
    if not p.is_absolute():
        return str(p)
    try:
        return str(p.resolve().relative_to(Path(root or checkout_root()).resolve()))
    except ValueError:
        return p.name
