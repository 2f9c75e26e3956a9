"""Packaging of uav_coverage_sim (ament_python; built by colcon, scripts in lib/uav_coverage_sim for `ros2 run`)."""

from setuptools import find_packages, setup

PACKAGE = "uav_coverage_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="UAV coverage maintainers",
    maintainer_email="maintainers@uav-coverage.dev",
    description="The swarm simulator node (world steps, intents, rejections, failures and joins) and the mission recorder node.",
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "sim_node = uav_coverage_sim.entry:sim_node",
            "recorder_node = uav_coverage_sim.entry:recorder_node",
        ],
    },
)
