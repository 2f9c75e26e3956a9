"""Packaging of uav_coverage_bringup: launch files, parameter files, scenarios and maps.

Everything goes to share/uav_coverage_bringup/{launch,params,scenarios,maps}, so that
``ros2 launch uav_coverage_bringup swarm.launch.py scenario:=demo.yaml`` works from any folder.
"""
import os
from glob import glob

from setuptools import setup

PACKAGE = "uav_coverage_bringup"


def _tree(folder):
    """(share/<pkg>/<dir>, [files]) for every directory under ``folder`` that holds files."""
    out = []
    for here, _dirs, files in sorted(os.walk(folder)):
        keep = sorted(os.path.join(here, f) for f in files if not f.startswith("."))
        if keep:
            out.append((os.path.join("share", PACKAGE, here), keep))
    return out


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/launch", sorted(glob("launch/*.launch.py"))),
        *_tree("params"), *_tree("scenarios"), *_tree("maps"),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="UAV coverage maintainers",
    maintainer_email="maintainers@uav-coverage.dev",
    description="Launch files, parameter files, scenarios and maps of the UAV coverage swarm.",
    license="Apache-2.0",
    python_requires=">=3.11",
)
