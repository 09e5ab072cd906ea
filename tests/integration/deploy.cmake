# Deployment recipes run for real: deploy/slurm/wla3.sbatch on a single-node Slurm that
# the test starts itself (munged, slurmctld, slurmd; skipped where they cannot run).
if(TARGET wla3-coordinator AND TARGET wla3-worker AND TARGET wla3)
  add_test(NAME slurm_sbatch COMMAND ${CMAKE_CURRENT_LIST_DIR}/deploy/slurm_test.sh)
  set_tests_properties(slurm_sbatch PROPERTIES LABELS "integration;deploy" TIMEOUT 300
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_REPO_DIR=${WLA3_REPO_DIR}"
    SKIP_REGULAR_EXPRESSION "SKIP: ")
endif()
# cmake --install into a temporary prefix: the installed programs, profiles and units on
# their own (systemd-analyze verify), and a doctor run by the moved prefix's programs.
if(TARGET wla3-coordinator AND TARGET wla3-worker AND TARGET wla3 AND TARGET wla3-policy
   AND TARGET wla3-g1sim)
  add_test(NAME install_prefix COMMAND ${CMAKE_CURRENT_LIST_DIR}/deploy/install_test.sh)
  set_tests_properties(install_prefix PROPERTIES LABELS "integration;deploy" TIMEOUT 300
    ENVIRONMENT "WLA3_BUILD_DIR=${CMAKE_BINARY_DIR};WLA3_REPO_DIR=${WLA3_REPO_DIR}")
endif()
# The OCI image of deploy/container/build-image running a cluster across containers on a
# podman network (skipped, saying so, until that image is built: building takes minutes).
add_test(NAME container_cluster COMMAND ${CMAKE_CURRENT_LIST_DIR}/deploy/container_test.sh)
set_tests_properties(container_cluster PROPERTIES LABELS "integration;deploy" TIMEOUT 300
  ENVIRONMENT "WLA3_REPO_DIR=${WLA3_REPO_DIR}" SKIP_REGULAR_EXPRESSION "SKIP: ")
