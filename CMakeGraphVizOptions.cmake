# What `cmake --graphviz` draws for docs/images/libraries.svg (docs/architecture.md):
# wla3's own libraries and programs and the links between them; no third-party
# libraries, tests, benchmarks or test tools.
set(GRAPHVIZ_EXTERNAL_LIBS FALSE)
set(GRAPHVIZ_GENERATE_PER_TARGET FALSE)
set(GRAPHVIZ_GENERATE_DEPENDERS FALSE)
set(GRAPHVIZ_IGNORE_TARGETS
  ".*_test" ".*_tests" ".*_fuzz.*" "gtest.*" "gmock.*" ".*bench.*" ".*_node" "g1sim_bad_policy"
  "wla3_make_.*" "wla3_wlam_run" "wla3_gpm_run" "wla3_testing.*" "wla3_test_.*"
  "wla3_control_flooder" "wla3_cyclone_types" "wla3_soak")
