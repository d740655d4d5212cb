<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>formation_robot</name>
  <version>0.1.0</version>
  <description>What runs beside a robot's motors: the robot-side runtime (command freshness and holding, braking, the stop gate, the sanity bounds, the hosted RobotLoop) and the robot_side node that writes it to a ros2_control forward command controller.</description>
  <maintainer email="formation@example.org">Formation control project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>formation_common</exec_depend>
  <exec_depend>formation_loops</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
