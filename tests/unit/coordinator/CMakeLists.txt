wla3_unit_test(wla3_coordinator_test
  SOURCES job_store_test.cc scheduler_test.cc http_api_test.cc artifact_files_test.cc
  LIBS wla3_coordinator_lib wla3_test_cluster nlohmann_json::nlohmann_json PkgConfig::CPPHTTPLIB)
