<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>formation_studies</name>
  <version>0.1.0</version>
  <description>Seeded studies of formation controllers on the centralized simulation: a study file of factors and seeds, runs in parallel worker processes, success rates with Wilson intervals, figures and a report. Imports neither rclpy nor message types.</description>
  <maintainer email="formation@example.org">Formation control project</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>formation_lab</exec_depend>
  <exec_depend>formation_common</exec_depend>
  <exec_depend>formation_controller</exec_depend>
  <!-- Run, not imported: the distributed and live trials of a study are its trial program. -->
  <exec_depend>formation_trials</exec_depend>
  <exec_depend>reference_generator</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-pyarrow</exec_depend>
  <exec_depend>python3-joblib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- Optional cluster backends of joblib, imported only when the study's backend option names them:
       ray (pip install ray) and dask (pip install "dask[distributed]"). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
