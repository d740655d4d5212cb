<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>formation_lab</name>
  <version>0.1.0</version>
  <description>The ROS-free laboratory the runner, the studies and the benchmarks share: the scenario schema and the shipped scenarios, the centralized simulation, the trace, metrics and samples.</description>
  <maintainer email="formation@example.org">Formation control project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>formation_common</exec_depend>
  <exec_depend>formation_loops</exec_depend>
  <exec_depend>formation_robot</exec_depend>
  <exec_depend>formation_controller</exec_depend>
  <exec_depend>formation_network</exec_depend>
  <exec_depend>robot_sim_node</exec_depend>
  <exec_depend>reference_generator</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- The fast study engine (formation_lab.fast_engine, formation_lab.jit) compiles the
       kernels with numba, which brings llvmlite: pip install numba==0.68.1 (the version of
       requirements.txt). No node imports either. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
