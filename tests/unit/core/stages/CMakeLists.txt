# Tests of core/stages; each area appends its own wla3_unit_test call.
wla3_unit_test(wlam_stage_test
  SOURCES wlam_test.cc
  LIBS wla3_stages)
