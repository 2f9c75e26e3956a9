"""Packaging of uav_mavlink_bridge (ament_python; built by colcon, scripts in lib/uav_mavlink_bridge for `ros2 run`)."""

from setuptools import find_packages, setup

PACKAGE = "uav_mavlink_bridge"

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
    description="Per-UAV MAVLink bridge: flies the simulator's grid moves on a real autopilot "
                "(ArduPilot GUIDED, PX4 OFFBOARD or an uploaded mission) with pymavlink.",
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "bridge_node = uav_mavlink_bridge.entry:bridge_node",
            "vehicle_sim = uav_mavlink_bridge.entry:vehicle_sim",
        ],
    },
)
