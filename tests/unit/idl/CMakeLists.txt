# Unit tests of the helpers beside the IDL types (idl/ros2/stamp: robot.idl's Time).
wla3_unit_test(wla3_idl_robot_time_test
  SOURCES robot_time_test.cc
  LIBS wla3_idl_robot)

# The ROS 2 package's .msg files are what idl/ros2/msgs.py writes from the IDL.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME wla3_msgs_match_idl
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/idl/ros2/msgs.py check
          ${CMAKE_SOURCE_DIR}/idl/ros2/robot.idl ${CMAKE_SOURCE_DIR}/idl/ros2/policy.idl
          ${CMAKE_SOURCE_DIR}/idl/ros2/wla3_msgs/msg)
set_tests_properties(wla3_msgs_match_idl PROPERTIES LABELS unit TIMEOUT 30)

wla3_unit_test(wla3_idl_robot_topics_test
  SOURCES robot_topics_test.cc
  LIBS wla3_robot_topics)
