"""Packaging of uav_policy_node (ament_python; built by colcon, scripts in lib/uav_policy_node for `ros2 run`)."""
import os

from setuptools import find_packages, setup

PACKAGE = "uav_policy_node"

# The shipped student (the repository's models/student.onnx) goes to share/<pkg>/models, where
# the onnx backend finds it through the ament index from any working directory.
MODEL = os.path.join("..", "..", "models", "student.onnx")

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/models", [MODEL] if os.path.isfile(MODEL) else []),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="UAV coverage maintainers",
    maintainer_email="maintainers@uav-coverage.dev",
    description="Per-UAV decision node: chooses a move from the values of its candidate actions (greedy, random or the ONNX student policy).",
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "policy_node = uav_policy_node.entry:policy_node",
        ],
    },
)
