<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.4</version>
  <description>A stand-in for tf2_msgs (ros2/geometry2, branch jazzy, version 0.36.4) where the PyPI wheels of ROS 2 lack it: only msg/TFMessage.msg, with the upstream text byte for byte, so tf2_msgs/msg/TFMessage has the upstream type hash and interoperates with real /tf and /tf_static publishers and subscribers. The upstream package's msg/TF2Error.msg, srv/FrameGraph.srv and action/LookupTransform.action are not included. The project's scripts/setup builds it only where no tf2_msgs is importable; a full ROS 2 install uses its own, and colcon never discovers this one by crawling (standins/COLCON_IGNORE).</description>
  <maintainer email="formation-control@example.org">formation-control</maintainer>
  <!-- The message definition is upstream's (BSD-3-Clause, as tf2_msgs). -->
  <license>BSD-3-Clause</license>
  <url type="repository">https://github.com/ros2/geometry2</url>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
