<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wla3_msgs</name>
  <version>0.1.0</version>
  <description>The message types of wla3's robot-facing DDS topics (rt/wla3/*): observations, action chunks, episode results, the policy service's status and chunk timing. Generated from wla3's idl/ros2 IDL by idl/ros2/msgs.py.</description>
  <maintainer email="wla3@localhost">wla3</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
