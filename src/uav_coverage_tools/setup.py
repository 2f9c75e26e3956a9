"""Packaging of uav_coverage_tools, the ground side (ament_python; built by colcon).

The ``uav-coverage`` command line, the runners, hosts, benchmarks and learning; torch,
matplotlib and the LLM SDKs are its dependencies, never the drone's.
"""
from setuptools import find_packages, setup

PACKAGE = "uav_coverage_tools"
DESCRIPTION = ("Ground-side tools of the UAV coverage swarm: the uav-coverage command line, the "
               "runners, network-namespace hosts, benchmarks, training and ONNX export.")

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["numpy", "PyYAML", "matplotlib", "tqdm", "onnxruntime", "onnx", "torch",
                      "uav_coverage_core[bags,maps,llm]"],
    zip_safe=True,
    maintainer="UAV coverage maintainers",
    maintainer_email="maintainers@uav-coverage.dev",
    description=DESCRIPTION,
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "uav-coverage = uav_coverage_tools.cli.main:main",
        ],
    },
)
