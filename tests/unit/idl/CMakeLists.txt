# Unit tests of the helpers beside the IDL types (idl/ros2/stamp: robot.idl's Time).
wla3_unit_test(wla3_idl_robot_time_test
  SOURCES robot_time_test.cc
  LIBS wla3_idl_robot)
