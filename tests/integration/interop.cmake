# Interoperability with a second DDS vendor: Cyclone DDS (Debian's cyclonedds-dev and
# cyclonedds-tools, installed by deploy/install-deps.sh) compiles the robot and policy
# types from idl/ros2 under their ROS 2 names and plays a robot against wla3-policy.
find_package(CycloneDDS CONFIG QUIET)
if(NOT CycloneDDS_FOUND)
  message(WARNING "Cyclone DDS not found (deploy/install-deps.sh installs cyclonedds-dev and "
                  "cyclonedds-tools): the interop test wla3_cyclone_interop_test is not built")
elseif(TARGET wla3-policy)
  set(wla3_cyclone_idl_dir ${CMAKE_BINARY_DIR}/idl_gen/cyclone)
  set(wla3_cyclone_idl)
  foreach(stem robot policy)
    set(in ${CMAKE_SOURCE_DIR}/idl/ros2/${stem}.idl)
    set(out ${wla3_cyclone_idl_dir}/${stem}.idl)
    add_custom_command(
      OUTPUT ${out}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${wla3_cyclone_idl_dir}
      COMMAND ${CMAKE_COMMAND} -DIN=${in} -DOUT=${out} -P ${CMAKE_SOURCE_DIR}/cmake/Wla3RosDdsIdl.cmake
      DEPENDS ${in} ${CMAKE_SOURCE_DIR}/cmake/Wla3RosDdsIdl.cmake
      COMMENT "ROS 2 DDS names for ${stem}.idl (Cyclone)"
      VERBATIM)
    list(APPEND wla3_cyclone_idl ${out})
  endforeach()
  idlc_generate(TARGET wla3_cyclone_types FILES ${wla3_cyclone_idl}
                DEFAULT_EXTENSIBILITY final WARNINGS no-implicit-extensibility)
  wla3_unit_test(wla3_cyclone_interop_test
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/interop/cyclone_interop_test.cc
    LIBS wla3_cyclone_types CycloneDDS::ddsc wla3_robot_topics wla3_test_support
    LABELS integration TIMEOUT 120)
  add_dependencies(wla3_cyclone_interop_test wla3-policy)
endif()
