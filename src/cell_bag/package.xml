<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cell_bag</name>
  <version>0.1.0</version>
  <description>The cell's bag library, without rclpy: rosbag2-compatible MCAP writer, reader and recovery, full ros2msg definitions from the .msg files, and the one peak extractor of recorded wrench trials.</description>
  <maintainer email="cell@example.com">Disassembly cell team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pip: mcap, mcap-ros2-support (no rosdep keys on every platform) -->
  <exec_depend>python3-mcap</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- optional in the tests: rclpy, fixture_msgs, geometry_msgs (CDR from rclpy's serialiser),
       pip: rosbags (a second, independent reader) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
