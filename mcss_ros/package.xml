<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mcss_ros</name>
  <version>0.1.0</version>
  <description>ROS glue shared by every MCSS node: the node framework (parameters declared from their one definition, the Jazzy main(), callback guards, receive and tick threads) and the message conversions (one codec per message).</description>
  <maintainer email="mcss@example.com">MCSS team</maintainer>
  <license>Apache-2.0</license>
  <depend>mcss_core</depend>
  <depend>mcss_msgs</depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
