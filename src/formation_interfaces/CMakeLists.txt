cmake_minimum_required(VERSION 3.16)
project(formation_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ReferenceSample.msg"
  "msg/RobotState.msg"
  "msg/NeighbourStates.msg"
  "msg/Broadcast.msg"
  "msg/NeighbourBroadcasts.msg"
  "msg/LoopCommand.msg"
  "msg/ControllerInternals.msg"
  "msg/LoopInternals.msg"
  "msg/RobotStop.msg"
  "msg/MonitorState.msg"
  "srv/ManageTrial.srv"
  DEPENDENCIES builtin_interfaces geometry_msgs std_msgs
)

# The PyPI wheels of ROS 2 export their *__rosidl_generator_py targets with the
# include directories of the machine that built them (/opt/python/...): where those
# do not exist, point them at this interpreter's Python and NumPy headers. A full ROS
# install exports directories that exist, and this changes nothing there.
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
