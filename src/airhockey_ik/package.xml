<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>airhockey_ik</name>
  <version>0.1.0</version>
  <description>Inverse-Jacobian IK, command guard, the guarded arm (one arm's command path) and the IK node.</description>
  <maintainer email="maintainers@airhockey.dev">airhockey maintainers</maintainer>
  <license>MIT</license>
  <exec_depend>airhockey_description</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>airhockey_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
