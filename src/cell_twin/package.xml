<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cell_twin</name>
  <version>0.1.0</version>
  <description>MuJoCo physics twin of the fixture cell: product stage body on three compliant suction balloon hands, F/T sensor under the fixture, kinematic tool; plain Python library (no rclpy), the simulated cell hosting the device emulators, and the cell_twin node.</description>
  <maintainer email="cell@example.com">Disassembly cell team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-trimesh</exec_depend>
  <exec_depend>python3-mujoco</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>cell_common</exec_depend>
  <exec_depend>cell_bag</exec_depend>
  <exec_depend>cell_description</exec_depend>   <!-- products, hand catalogue, geometry, vocabulary -->
  <exec_depend>fixture_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <!-- the simulated cell hosts these packages' device emulators and reads their configs;
       iiwa_bridge also for its kinematics library (the tool poses from the joint states) -->
  <exec_depend>balloon_hand_io</exec_depend>
  <exec_depend>ft_sensor_node</exec_depend>
  <exec_depend>iiwa_bridge</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
