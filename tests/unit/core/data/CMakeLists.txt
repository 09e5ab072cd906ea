# HDF5 directly too: a test edits a file's attributes to stand for one written by an
# older version.
find_package(HDF5 REQUIRED COMPONENTS C)
wla3_unit_test(data_episode_test SOURCES episode_test.cc LIBS wla3_data HDF5::HDF5)
wla3_unit_test(data_annotation_test SOURCES annotation_test.cc LIBS wla3_data wla3_test_support)
