# Tests of core/stages. Each area adds its own test binary below.
wla3_unit_test(stages_training_test
  SOURCES training_loop_test.cc regress_test.cc
  LIBS wla3_stages wla3_collective
  TIMEOUT 120)
