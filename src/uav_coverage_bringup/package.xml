<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_coverage_bringup</name>
  <version>0.1.0</version>
  <description>Launch files (the swarm on one host, one drone, the ground side), the parameter files of every node, and the scenarios and maps, installed to share/.</description>
  <maintainer email="maintainers@uav-coverage.dev">UAV coverage maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>uav_coverage_core</exec_depend>
  <exec_depend>uav_coverage_sim</exec_depend>
  <exec_depend>uav_policy_node</exec_depend>
  <exec_depend>llm_teacher_node</exec_depend>
  <exec_depend>uav_mavlink_bridge</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
