<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mcss_control</name>
  <version>0.1.0</version>
  <description>Force-position coordination, supervisor and mission orchestration of the MCSS; nodes coordinator, supervisor, mission; the mcss command line; launch and config of the whole graph.</description>
  <maintainer email="mcss@example.com">MCSS team</maintainer>
  <license>Apache-2.0</license>
  <depend>mcss_core</depend>
  <depend>mcss_ros</depend>
  <depend>mcss_planning</depend>
  <depend>mcss_msgs</depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>mcss_drivers</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
