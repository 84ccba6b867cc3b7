<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cell_description</name>
  <version>0.1.0</version>
  <description>The cell's one description: product format and built-in products, the balloon-hand catalogue, the cell geometry, the iiwa 14 URDF, and the shared vocabulary (operation kinds, the 11 directional tests, topic names, QoS profiles).</description>
  <maintainer email="cell@example.com">Disassembly cell team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>   <!-- cell_description.qos only; everything else is ROS-free -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-trimesh</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
