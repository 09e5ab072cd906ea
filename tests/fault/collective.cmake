# Faults of the collective training loop across real processes (tests/fault/collective).
wla3_unit_test(collective_fault_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/collective/fault_test.cc
  LIBS wla3_common
  LABELS fault
  TIMEOUT 180)
add_dependencies(collective_fault_test wla3_train_node)

# The collective link between hosts damaged: loss, delay and reordering, a partition of
# one host (network namespaces; skipped where they cannot be made).
wla3_unit_test(collective_network_fault_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/collective/network_test.cc
  LIBS wla3_common
  LABELS fault
  TIMEOUT 300)
add_dependencies(collective_network_fault_test wla3_train_node)
