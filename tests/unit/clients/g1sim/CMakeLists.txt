wla3_unit_test(g1sim_test
  SOURCES task_test.cc sim_test.cc
  LIBS wla3_g1sim
  TIMEOUT 300)
wla3_unit_test(g1sim_action_queue_test
  SOURCES action_queue_test.cc
  LIBS wla3_g1sim_loop)
wla3_unit_test(g1sim_robot_client_test
  SOURCES robot_client_test.cc robot_topics_test.cc expert_server_test.cc
  LIBS wla3_g1sim_robot)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
wla3_unit_test(g1sim_video_test
  SOURCES video_test.cc
  LIBS wla3_g1sim ${OpenCV_LIBS})
target_include_directories(g1sim_video_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
