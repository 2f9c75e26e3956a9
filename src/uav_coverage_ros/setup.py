"""Packaging of uav_coverage_ros (ament_python; built by colcon): the ROS-side library every
node package depends on. No executables."""
from setuptools import find_packages, setup

PACKAGE = "uav_coverage_ros"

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
    description="The ROS-side code every UAV coverage node shares: declared parameters, the "
                "nodes' main(), QoS profiles, message codecs and names.",
    license="Apache-2.0",
    python_requires=">=3.11",
)
