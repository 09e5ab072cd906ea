# wla3_msgs: the ROS 2 interface package of wla3's robot topics (docs/ros2.md). Built by
# colcon in a ROS 2 workspace, not by wla3's own build: wla3 compiles the same types from
# idl/ros2/*.idl with fastddsgen, and msg/*.msg is generated from that IDL
# (idl/ros2/msgs.py write; ctest's wla3_msgs_match_idl fails on a drift).
cmake_minimum_required(VERSION 3.16)
project(wla3_msgs)

find_package(ament_cmake REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(rosidl_default_generators REQUIRED)

file(GLOB wla3_msgs_files RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS msg/*.msg)
rosidl_generate_interfaces(${PROJECT_NAME} ${wla3_msgs_files}
  DEPENDENCIES builtin_interfaces)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
