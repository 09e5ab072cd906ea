# wla3_soak: the long fault run of tests/soak/run (soak.cc's header); not part of ctest,
# it takes 20 minutes by default.
add_executable(wla3_soak soak.cc)
target_link_libraries(wla3_soak PRIVATE wla3_test_support wla3_test_history
  nlohmann_json::nlohmann_json)
wla3_apply_flags(wla3_soak)
