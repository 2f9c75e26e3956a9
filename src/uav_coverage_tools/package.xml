<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_coverage_tools</name>
  <version>0.1.0</version>
  <description>The ground-side tools of the UAV coverage swarm: the uav-coverage command line, the headless and ROS runners, the network-namespace hosts, the benchmarks, and training and ONNX export (torch). Never installed on a drone.</description>
  <maintainer email="maintainers@uav-coverage.dev">UAV coverage maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>uav_coverage_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-onnxruntime-pip</exec_depend>
  <exec_depend>python3-onnx-pip</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <!-- the core's extras it uses: bags, maps, llm -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <exec_depend>python3-google-genai-pip</exec_depend>
  <exec_depend>python3-openai-pip</exec_depend>
  <exec_depend>python3-httpx</exec_depend>
  <!-- the runners start these packages' nodes (install/lib/<pkg>/<exe>) -->
  <exec_depend>uav_coverage_sim</exec_depend>
  <exec_depend>uav_policy_node</exec_depend>
  <exec_depend>llm_teacher_node</exec_depend>
  <exec_depend>uav_mavlink_bridge</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
