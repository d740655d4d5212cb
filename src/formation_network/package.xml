<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>formation_network</name>
  <version>0.1.0</version>
  <description>What stands between the robots of a trial: the range-filtering radio relay, and the lockstep clock of simulated trials.</description>
  <maintainer email="formation@example.org">Formation control project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>formation_loops</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>formation_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
