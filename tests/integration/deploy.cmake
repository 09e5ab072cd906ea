# Deployment recipes run for real: deploy/slurm/wla3.sbatch on a single-node Slurm that
# the test starts itself (munged, slurmctld, slurmd; skipped where they cannot run).
if(TARGET wla3-coordinator AND TARGET wla3-worker AND TARGET wla3)
  add_test(NAME slurm_sbatch COMMAND ${CMAKE_CURRENT_LIST_DIR}/deploy/slurm_test.sh)
  set_tests_properties(slurm_sbatch PROPERTIES LABELS "integration;deploy" TIMEOUT 300
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_REPO_DIR=${WLA3_REPO_DIR}"
    SKIP_REGULAR_EXPRESSION "SKIP: ")
endif()
