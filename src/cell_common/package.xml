<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cell_common</name>
  <version>0.1.0</version>
  <description>Helpers every cell node shares: the multi-threaded executor without rclpy's re-queue spin, the node entry point, waiting on futures, stall-tolerant deadline checks.</description>
  <maintainer email="cell@example.com">Disassembly cell team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>   <!-- executor_check -->
  <test_depend>fixture_msgs</test_depend>   <!-- test_action_client: an action to race on -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
