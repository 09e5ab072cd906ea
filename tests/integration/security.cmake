# The secure profile end to end: a PKI from deploy/security/make-pki, real coordinator,
# worker and CLI processes on it, and probes outside the cluster or outside their role.
wla3_unit_test(wla3_security_integration_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/security/secure_cluster_test.cc
  LIBS wla3_test_support wla3_dds wla3_idl_control wla3_idl_robot wla3_control_topics
    wla3_robot_topics nlohmann_json::nlohmann_json
  LABELS integration
  TIMEOUT 180)
add_dependencies(wla3_security_integration_test wla3 wla3-coordinator wla3-worker)
