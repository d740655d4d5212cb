<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>formation_interfaces</name>
  <version>0.1.0</version>
  <description>The formation's messages and services: the reference, a robot's broadcast, the relayed neighbour states and broadcasts, the set point of the torque loop at the robot, the controller's and the loop's internals, the collision monitor's state, and the lifecycle manager's service.</description>
  <maintainer email="formation-control@example.org">formation-control</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
