<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cell_analysis</name>
  <version>0.1.0</version>
  <description>Empirical stability-margin analysis: recorded bags or typed-in peaks to the paper's tables and figures (cell-margins).</description>
  <maintainer email="cell@example.com">Disassembly cell team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>cell_bag</exec_depend>
  <exec_depend>cell_description</exec_depend>
  <exec_depend>ft_sensor_node</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
