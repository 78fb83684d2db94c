<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mcss_drivers</name>
  <version>0.1.0</version>
  <description>Motion-card and tension-sensor drivers (wire-protocol codec + transport + node), object and obstacle trackers, and the fake rig hardware emulator.</description>
  <maintainer email="mcss@example.com">MCSS team</maintainer>
  <license>Apache-2.0</license>
  <depend>mcss_core</depend>
  <depend>mcss_ros</depend>
  <depend>mcss_msgs</depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-mujoco</exec_depend>  <!-- the fake rig's physics plant; pip: mujoco-core (no apt package) -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
