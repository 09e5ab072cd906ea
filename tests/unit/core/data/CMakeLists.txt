wla3_unit_test(data_episode_test SOURCES episode_test.cc LIBS wla3_data)
