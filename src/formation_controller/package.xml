<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>formation_controller</name>
  <version>0.1.0</version>
  <description>The formation-tracking control law with bump-function collision potentials, the baselines, the controller runtime and its node: what a robot runs to take part in the formation.</description>
  <maintainer email="formation@example.org">Formation control project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>formation_loops</exec_depend>
  <exec_depend>formation_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- No module of this package (the node included) imports quadprog any more: the
       barrier_qp baseline's QP is formation_controller.qp2. quadprog (no rosdep key)
       stays in requirements.txt as that solver's oracle in the tests:
       pip install quadprog==0.1.14. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
