# wla3_dds: participant factory over the deploy/dds XML profiles, typed writers and
# readers, request/reply, DDS Security bundles (OpenSSL). Knows nothing of jobs, models or collectives.
wla3_library(wla3_dds
  SOURCES src/participant.cc src/endpoint.cc src/shm_janitor.cc src/security.cc
  PUBLIC_LIBS wla3_common fastrtps fastcdr
  PRIVATE_LIBS OpenSSL::Crypto tinyxml2::tinyxml2)
# The installed profiles' folder relative to the installed binaries (cmake/Wla3Install.cmake).
file(RELATIVE_PATH wla3_dds_installed_relative ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_FULL_DATADIR}/wla3/dds)
target_compile_definitions(wla3_dds PRIVATE
  WLA3_DDS_PROFILES_DIR="${CMAKE_SOURCE_DIR}/deploy/dds"
  WLA3_DDS_INSTALLED_RELATIVE_DIR="${wla3_dds_installed_relative}")
