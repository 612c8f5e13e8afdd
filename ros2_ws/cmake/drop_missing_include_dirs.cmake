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
