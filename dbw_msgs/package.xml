<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- dbw_msgs: the operator interface of dbw (src/operator/dbw_msgs.idl) as a
     ROS 2 interface package. Build it in a colcon workspace (symlink or copy
     this folder into src/); tests/test_ros_msgs.sh checks it against the IDL. -->
<package format="3">
  <name>dbw_msgs</name>
  <version>0.1.0</version>
  <description>Operator interface of the dbw drive-by-wire gateway: telemetry, task statistics, commands, paths, tuning, acks, events and run logs (topics rt/dbw/...)</description>
  <maintainer email="dbw@example.invalid">dbw maintainers</maintainer>
  <license>Proprietary</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
