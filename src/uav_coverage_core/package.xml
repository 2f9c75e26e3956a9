<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_coverage_core</name>
  <version>0.1.0</version>
  <description>The onboard library of the UAV coverage swarm, ROS-free: world rules and the simulator's round, scenarios, feature encoding, planners and the ONNX student, the teacher's prompt and parsing, bags and topic names. A drone installs it with numpy, onnxruntime and PyYAML only.</description>
  <maintainer email="maintainers@uav-coverage.dev">UAV coverage maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- What every module imports at load time. Three corners import more, and only when used:
       bags/ (rosbags, mcap), the map readers scenario/maps/{rosmap,geojson}.py (pillow,
       shapely) and the LLM backends teacher/backends/ (google-genai, openai, httpx). The
       packages that use those corners name those keys (setup.py: extras bags, maps, llm). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-onnxruntime-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
