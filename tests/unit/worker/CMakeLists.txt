wla3_unit_test(wla3_worker_test
  SOURCES worker_test.cc
  LIBS wla3_worker_lib wla3_test_support nlohmann_json::nlohmann_json)
