<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cell_recorder</name>
  <version>0.1.0</version>
  <description>Records the cell's topics to rosbag2-compatible MCAP, recovers truncated bags, replays them (cell-bag).</description>
  <maintainer email="cell@example.com">Disassembly cell team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>cell_common</exec_depend>
  <exec_depend>cell_bag</exec_depend>
  <exec_depend>cell_description</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>fixture_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>ft_sensor_node</test_depend>
  <!-- pip: rosbags (the second reader the tests check bags with) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
