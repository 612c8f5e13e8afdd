cmake_minimum_required(VERSION 3.8)
project(swarm_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# Environments of ROS 2 from wheels need a fix of the imported targets (see the file); a
# package copied into another workspace without it builds as it would anywhere.
include("${CMAKE_CURRENT_LIST_DIR}/../../cmake/drop_missing_include_dirs.cmake" OPTIONAL)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Beacon.msg"
  "msg/BeaconArray.msg"
  "msg/SignalReadings.msg"
  "msg/FusionState.msg"
  "msg/SearchStatus.msg"
  "msg/ControllerState.msg"
  "msg/GroundTruth.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
