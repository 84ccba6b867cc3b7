<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fixture_planner_node</name>
  <version>0.1.0</version>
  <description>Shared fixture-layout planner: products, stage surface model, cross-stage physics evaluator, DDPM + mixed-kernel BO search, CLI and the planner node.</description>
  <maintainer email="cell@example.com">Disassembly cell team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>cell_common</exec_depend>
  <exec_depend>cell_description</exec_depend>
  <exec_depend>fixture_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-trimesh</exec_depend>
  <exec_depend>python3-torch</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
