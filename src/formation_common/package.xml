<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>formation_common</name>
  <version>0.1.0</version>
  <description>Node plumbing every package of the formation-control project shares: declared parameters, QoS profiles, the lifecycle base node, the executor and signal handling, every message codec (the stamped records, odometry, wheel commands, the radio's records, the safety path) and the plain values they carry, and the names of namespaces, nodes and topics.</description>
  <maintainer email="formation@example.org">Formation control project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>formation_loops</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>formation_interfaces</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
