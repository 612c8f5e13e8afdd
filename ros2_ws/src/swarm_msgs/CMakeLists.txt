cmake_minimum_required(VERSION 3.8)
project(swarm_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# The message wheels from the package registry export CMake targets whose
# INTERFACE_INCLUDE_DIRECTORIES name the Python include directory of the machine
# that built them (/opt/python/...). CMake's generate step rejects targets that
# name directories which do not exist, so drop those paths from every imported
# target before rosidl creates targets that link against them.
get_directory_property(_swarm_imported_targets IMPORTED_TARGETS)
foreach(_target IN LISTS _swarm_imported_targets)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_kept "")
    foreach(_dir IN LISTS _dirs)
      if(EXISTS "${_dir}" OR _dir MATCHES "^\\$<")
        list(APPEND _kept "${_dir}")
      endif()
    endforeach()
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()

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
