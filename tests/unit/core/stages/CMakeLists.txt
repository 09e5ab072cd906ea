# Tests of core/stages; each area appends its own wla3_unit_test call.
wla3_unit_test(wlam_stage_test
  SOURCES wlam_test.cc
  LIBS wla3_stages wla3_test_support nlohmann_json::nlohmann_json)
# The probe's split of episodes by scene seed (probe_split.h).
wla3_unit_test(probe_split_test
  SOURCES probe_split_test.cc
  LIBS wla3_stages)
# The shared data-parallel training loop and the regress stage.
wla3_unit_test(stages_training_test
  SOURCES training_loop_test.cc regress_test.cc
  LIBS wla3_stages wla3_collective wla3_test_support
  TIMEOUT 120)
# The record stage's split of work among ranks (the real recording: tests/integration/record).
wla3_unit_test(record_stage_test
  SOURCES record_stage_test.cc
  LIBS wla3_stages)
# The GPM trainer's batch composition (family weights).
wla3_unit_test(gpm_dataset_test
  SOURCES gpm_dataset_test.cc
  LIBS wla3_stages)
# The metric history of the training stages (metrics.jsonl).
wla3_unit_test(metrics_log_test
  SOURCES metrics_log_test.cc
  LIBS wla3_stages wla3_test_support nlohmann_json::nlohmann_json)
