"""Fix the ROS 2 Jazzy wheels' cmake export files for this interpreter (idempotent).

The wheels were built in a manylinux image whose Python lived in /opt/python/cp311-cp311, and
their cmake files under <venv>/share name its include dir and site-packages. CMake refuses them
("Imported target ... includes non-existent path"), so `colcon build` of an interface package
fails. This rewrites both prefixes to this venv's interpreter include dir and site-packages.

Usage: <venv>/bin/python tools/patch_ros_wheels.py <venv>
"""
import os
import sys
import sysconfig

OLD_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
OLD_SITE = "/opt/python/cp311-cp311/lib/python3.11/site-packages"
OLD_PREFIX = "/opt/python/cp311-cp311"
TEXT_SUFFIXES = (".cmake", ".cmake.in", ".txt", ".dsv", ".sh", ".bash", ".zsh", ".ps1", ".pc")


def patch(venv):
    """Rewrite the stale paths in <venv>/share; return (files rewritten, files still naming /opt/python)."""
    share = os.path.join(venv, "share")
    include = sysconfig.get_paths()["include"]
    site = sysconfig.get_paths(vars={"base": venv, "platbase": venv})["purelib"]
    if not os.path.isdir(share):
        raise SystemExit(f"{share} does not exist: install requirements/ros.txt into {venv} first")
    if not os.path.isfile(os.path.join(include, "Python.h")):
        raise SystemExit(f"Python.h not found in {include}: this interpreter has no headers "
                         "(install the python3.11 development files)")
    rewritten, leftover = 0, []
    for base, _dirs, files in os.walk(share):
        for name in files:
            if not name.endswith(TEXT_SUFFIXES):
                continue
            path = os.path.join(base, name)
            with open(path, "rb") as handle:
                data = handle.read()
            if OLD_PREFIX.encode() not in data:
                continue
            text = data.decode("utf-8")
            new = text.replace(OLD_INCLUDE, include).replace(OLD_SITE, site)
            if new != text:
                with open(path, "w", encoding="utf-8") as handle:
                    handle.write(new)
                rewritten += 1
            if OLD_PREFIX in new:
                leftover.append(path)
    return rewritten, leftover


def main():
    if len(sys.argv) != 2:
        raise SystemExit("usage: patch_ros_wheels.py <venv>")
    rewritten, leftover = patch(os.path.abspath(sys.argv[1]))
    if rewritten:
        print(f"ros wheels: rewrote /opt/python/cp311-cp311 paths in {rewritten} cmake files")
    else:
        print("ros wheels: cmake paths already fixed")
    for path in leftover:
        print(f"ros wheels: note: {path} still names /opt/python/cp311-cp311 (not a known path)")


if __name__ == "__main__":
    main()
