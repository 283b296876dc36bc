<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>airhockey_description</name>
  <version>0.1.0</version>
  <description>Single source of truth: table geometry, limits table, frames, the per-strategy workspaces, the exchange types and the MJCF robot/table description shared by MuJoCo and the Pinocchio kinematics (pinocchio: pip dependency).</description>
  <maintainer email="maintainers@airhockey.dev">airhockey maintainers</maintainer>
  <license>MIT</license>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
