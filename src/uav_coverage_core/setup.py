"""Packaging of uav_coverage_core, the onboard library (ament_python; built by colcon).

A drone installs this with numpy, onnxruntime and PyYAML only. The extras name what three
corners import when they are used: ``bags`` (bags/), ``maps`` (the ROS map_server and GeoJSON
readers), ``llm`` (the Gemini and OpenAI-compatible teacher backends).
"""
from setuptools import find_packages, setup

PACKAGE = "uav_coverage_core"
DESCRIPTION = ("The onboard library of the UAV coverage swarm, ROS-free: world rules and the "
               "simulator's round, scenarios, features, planners and the ONNX student, the "
               "teacher's prompt and parsing, bags and topic names.")

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["numpy", "PyYAML", "onnxruntime"],
    extras_require={
        "bags": ["rosbags", "mcap"],
        "maps": ["pillow", "shapely"],
        "llm": ["google-genai", "openai", "httpx"],
    },
    zip_safe=True,
    maintainer="UAV coverage maintainers",
    maintainer_email="maintainers@uav-coverage.dev",
    description=DESCRIPTION,
    license="Apache-2.0",
    python_requires=">=3.11",
)
