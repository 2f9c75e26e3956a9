"""Make the venv a ROS underlay, as /opt/ros/jazzy is on a full install (run by `make setup`
before `colcon build`).

The ROS 2 wheels install their packages' `share/<pkg>` (ament index, interface definitions)
into the venv, but the venv has no `local_setup.*` files, so colcon does not chain it and
`source install/setup.bash` leaves it off AMENT_PREFIX_PATH: `ros2 interface show` cannot
resolve `std_msgs`, `ros2 pkg prefix rclpy` finds nothing. This writes
`<venv>/local_setup.{sh,bash,zsh}` (prepend the venv to AMENT_PREFIX_PATH) and their `.dsv`
twin; colcon then sources the venv's `local_setup.bash` from `install/setup.bash` first, as
it does for any underlay. Idempotent: files already right are left alone.

    python tools/venv_underlay.py <venv>
"""
from __future__ import annotations

import sys
from pathlib import Path

MARK = "# written by tools/venv_underlay.py (make setup): the venv as a ROS underlay"


def scripts(venv: Path) -> dict[str, str]:
    v = str(venv)
    sh = f"""{MARK}
# prepend the venv (the ROS 2 wheels' share/ and ament index) to AMENT_PREFIX_PATH, once
case ":${{AMENT_PREFIX_PATH:-}}:" in
  *":{v}:"*) ;;
  *) AMENT_PREFIX_PATH="{v}${{AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}}"; export AMENT_PREFIX_PATH ;;
esac
"""
    return {
        "local_setup.sh": sh,
        "local_setup.bash": f'{MARK}\n. "{v}/local_setup.sh"\n',
        "local_setup.zsh": f'{MARK}\n. "{v}/local_setup.sh"\n',
        # read by uav_coverage_core.workspace (colcon's .dsv format), same effect as the .sh
        "local_setup.dsv": "prepend-non-duplicate;AMENT_PREFIX_PATH;\n",
    }


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__.strip().splitlines()[-1].strip(), file=sys.stderr)
        return 2
    venv = Path(argv[0]).resolve()
    if not (venv / "bin" / "python").exists():
        print(f"venv_underlay: {venv} is not a venv (no bin/python)", file=sys.stderr)
        return 2
    changed = []
    for name, text in scripts(venv).items():
        path = venv / name
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
            changed.append(name)
    print("venv underlay: " + (f"wrote {', '.join(changed)}" if changed else "up to date"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
