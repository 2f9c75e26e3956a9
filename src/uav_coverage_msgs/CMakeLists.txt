# uav_coverage_msgs: the swarm's messages and services (rosidl, ament_cmake).
cmake_minimum_required(VERSION 3.8)
project(uav_coverage_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

set(msg_files
  "msg/ActionValue.msg"
  "msg/AgentState.msg"
  "msg/AgentStates.msg"
  "msg/Intent.msg"
  "msg/MissionStatus.msg"
  "msg/Rejection.msg"
  "msg/SwarmEvent.msg"
  "msg/SwarmSync.msg"
)
set(srv_files
  "srv/AddUav.srv"
  "srv/FailUav.srv"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  ${srv_files}
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
