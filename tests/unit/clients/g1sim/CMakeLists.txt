wla3_unit_test(g1sim_test
  SOURCES task_test.cc sim_test.cc
  LIBS wla3_g1sim
  TIMEOUT 300)
