"""Packaging of llm_teacher_node (ament_python; built by colcon, scripts in lib/llm_teacher_node for `ros2 run`)."""

from setuptools import find_packages, setup

PACKAGE = "llm_teacher_node"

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
    description="The LLM teacher node: asks a language model (Gemini or an OpenAI-compatible server) to value each UAV's candidate moves.",
    license="Apache-2.0",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "teacher_node = llm_teacher_node.entry:teacher_node",
        ],
    },
)
