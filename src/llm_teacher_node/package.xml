<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>llm_teacher_node</name>
  <version>0.1.0</version>
  <description>The LLM teacher node: asks a language model (Gemini or an OpenAI-compatible server) or the built-in expert to value each UAV's candidate moves, in the policy nodes' place in the intent chain, and records the mission into a bag.</description>
  <maintainer email="maintainers@uav-coverage.dev">UAV coverage maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>uav_coverage_msgs</exec_depend>
  <exec_depend>uav_coverage_core</exec_depend>
  <exec_depend>uav_coverage_ros</exec_depend>

  <!-- the onboard library's corners this package uses (uav_coverage_core setup.py extras) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-google-genai-pip</exec_depend>
  <exec_depend>python3-openai-pip</exec_depend>
  <exec_depend>python3-httpx</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
