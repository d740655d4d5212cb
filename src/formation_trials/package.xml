<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>formation_trials</name>
  <version>0.1.0</version>
  <description>Runs, records, analyses and compares formation-control trials: the trial runner, the lifecycle manager node, the node container, the trial recorder, plots and live markers.</description>
  <maintainer email="formation@example.org">Formation control project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>formation_tools</exec_depend>
  <exec_depend>formation_network</exec_depend>
  <exec_depend>formation_lab</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>formation_common</exec_depend>
  <exec_depend>formation_safety</exec_depend>
  <exec_depend>reference_generator</exec_depend>
  <exec_depend>robot_sim_node</exec_depend>
  <exec_depend>formation_controller</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>formation_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- /tf in bags (tf_bag): replayed and recorded live where tf2_msgs is installed;
       the venv has no tf2_msgs wheel, and rosbags supplies its definition there. -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <!-- rosbags (bag writing and reading) and mcap (recovering a killed bag) have no rosdep
       key: pip install rosbags==0.11.9 mcap==1.6.0 (the versions of requirements.txt). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
