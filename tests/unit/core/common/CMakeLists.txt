wla3_unit_test(common_test
  SOURCES status_test.cc hash_test.cc log_test.cc child_process_test.cc histogram_test.cc
          domain_lock_test.cc
  LIBS wla3_common wla3_test_support)
