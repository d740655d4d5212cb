cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

# A stand-in for tf2_msgs where the PyPI wheels lack it (see package.xml): only
# TFMessage, generated from the upstream text, so its type hash is upstream's.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

# The PyPI wheels of ROS 2 export their *__rosidl_generator_py targets with the
# include directories of the machine that built them (/opt/python/...): where those
# do not exist, point them at this interpreter's Python and NumPy headers (as
# formation_interfaces does; design/interfaces_from_wheels.md).
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
get_property(imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(target IN LISTS imported)
  if(target MATCHES "__rosidl_generator_py$" AND Python3_NumPy_FOUND)
    get_target_property(directories ${target} INTERFACE_INCLUDE_DIRECTORIES)
    set(missing FALSE)
    foreach(directory IN LISTS directories)
      if(directory AND NOT EXISTS "${directory}")
        set(missing TRUE)
      endif()
    endforeach()
    if(missing)
      set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
        "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
