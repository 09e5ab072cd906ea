# wla3_data: episode files (HDF5, DESIGN.md §7; keys in docs/data-format.md) and the
# annotation files the annotate stage writes beside them.
# No MuJoCo, no DDS: training code reads episodes through this library alone.
find_package(HDF5 REQUIRED COMPONENTS C)
wla3_library(wla3_data
  SOURCES src/episode_file.cc src/validate.cc src/annotation.cc
  PUBLIC_LIBS wla3_common
  PRIVATE_LIBS HDF5::HDF5 nlohmann_json::nlohmann_json)
