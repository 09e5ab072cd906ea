# What `cmake --install BUILD [--prefix P]` installs: the five programs wla3 ships into
# P/bin (no test or benchmark program), and beside them the DDS profiles they read
# (P/share/wla3/dds, found relative to the programs: dds::DefaultProfilesDir), the
# example job specs, the deployment recipes (Slurm, the PKI maker), the systemd units
# with the prefix's paths written in, and the documentation. docs/deploy.md.
install(TARGETS wla3 wla3-coordinator wla3-worker wla3-policy wla3-g1sim
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/deploy/dds/ DESTINATION ${CMAKE_INSTALL_DATADIR}/wla3/dds
        FILES_MATCHING PATTERN "*.xml")
install(DIRECTORY ${CMAKE_SOURCE_DIR}/deploy/jobs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/wla3/jobs)
install(PROGRAMS ${CMAKE_SOURCE_DIR}/deploy/slurm/wla3.sbatch
        DESTINATION ${CMAKE_INSTALL_DATADIR}/wla3/slurm)
install(PROGRAMS ${CMAKE_SOURCE_DIR}/deploy/security/make-pki
        DESTINATION ${CMAKE_INSTALL_DATADIR}/wla3/security)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
# The units name the programs by absolute path, so they are written at install time,
# for the prefix given then (`cmake --install --prefix P`), not the configured one.
foreach(unit wla3-discovery.service wla3-coordinator.service wla3-worker@.service)
  install(CODE "
    file(READ \"${CMAKE_SOURCE_DIR}/deploy/systemd/${unit}.in\" text)
    string(REPLACE \"@WLA3_BINDIR@\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}\" text \"\${text}\")
    set(dest \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/lib/systemd/system/${unit}\")
    message(STATUS \"Installing: \${dest}\")
    file(WRITE \"\${dest}\" \"\${text}\")")
endforeach()
install(FILES ${CMAKE_SOURCE_DIR}/deploy/systemd/wla3.env
        DESTINATION ${CMAKE_INSTALL_DATADIR}/wla3/systemd)
