<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>formation_tools</name>
  <version>0.1.0</version>
  <description>The project's own stand-ins for the ros2 command line where the PyPI wheels have none: the ros2 shim, topic listing and echo, parameter and lifecycle clients, the bag writer and reader, replay, baginfo.</description>
  <maintainer email="formation@example.org">Formation control project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>formation_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- The message packages of the project's topics: replay and the topic tools load a
       topic's message class by its type name, an import no parse of the code sees. -->
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <!-- /tf in bags (tf_bag): replayed and recorded live where tf2_msgs is installed;
       the venv has no tf2_msgs wheel, and rosbags supplies its definition there. -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>formation_interfaces</exec_depend>
  <!-- rosbags (bag writing and reading) and mcap (recovering a killed bag) have no rosdep
       key: pip install rosbags==0.11.9 mcap==1.6.0 (the versions of requirements.txt). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
