wla3_unit_test(wla3_cli_test
  SOURCES cli_test.cc
  LIBS wla3_cli_lib wla3_test_cluster nlohmann_json::nlohmann_json)
