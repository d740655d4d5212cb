<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>formation_loops</name>
  <version>0.1.0</version>
  <description>The loops beside a robot's motors and the math both sides of a robot share: the torque law (38) and its stopping torques, the RobotLoop interface with its loader by name, and the formation torque loop. Plain Python, no ROS.</description>
  <maintainer email="formation@example.org">Formation control project</maintainer>
  <license>Apache-2.0</license>


  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
