# dbw_msgs: ROS 2 interface package of dbw's operator interface (see package.xml).
cmake_minimum_required(VERSION 3.8)
project(dbw_msgs)

find_package(ament_cmake REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Command.msg"
  "msg/CommandAck.msg"
  "msg/Event.msg"
  "msg/Path.msg"
  "msg/RunLog.msg"
  "msg/RunSample.msg"
  "msg/TaskStat.msg"
  "msg/TaskStats.msg"
  "msg/Telemetry.msg"
  "msg/Tuning.msg"
  "msg/Waypoint.msg"
  DEPENDENCIES builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
