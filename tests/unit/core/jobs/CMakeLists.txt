wla3_unit_test(wla3_jobs_test
  SOURCES job_spec_test.cc spec_overrides_test.cc stage_schema_test.cc in_process_transport_test.cc
          artifact_transfer_test.cc path_rules_test.cc
  LIBS wla3_jobs wla3_test_support)
