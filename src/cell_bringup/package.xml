<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cell_bringup</name>
  <version>0.1.0</version>
  <description>Brings up the disassembly cell (each node its own process, as with ros2 run), the stage sequencer that runs a stage's operations and marks trials, cell-ctl, the launch file for real Jazzy installs, and the end-to-end demo.</description>
  <maintainer email="cell@example.com">Disassembly cell team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>cell_common</exec_depend>
  <exec_depend>cell_description</exec_depend>
  <exec_depend>fixture_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>fixture_planner_node</exec_depend>
  <exec_depend>balloon_hand_io</exec_depend>
  <exec_depend>iiwa_bridge</exec_depend>
  <exec_depend>ft_sensor_node</exec_depend>
  <exec_depend>cell_recorder</exec_depend>
  <exec_depend>cell_analysis</exec_depend>
  <exec_depend>cell_twin</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
