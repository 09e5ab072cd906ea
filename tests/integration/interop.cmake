# Interoperability with a second DDS vendor: Cyclone DDS (Debian's cyclonedds-dev and
# cyclonedds-tools, installed by deploy/install-deps.sh) compiles the robot and policy
# types of the ROS 2 package wla3_msgs under their ROS 2 names and plays a robot against
# wla3-policy.
find_package(CycloneDDS CONFIG QUIET)
if(NOT CycloneDDS_FOUND)
  message(WARNING "Cyclone DDS not found (deploy/install-deps.sh installs cyclonedds-dev and "
                  "cyclonedds-tools): the interop test wla3_cyclone_interop_test is not built")
elseif(TARGET wla3-policy)
  # The types a ROS 2 node builds from wla3_msgs: the IDL of its .msg files (ROS 2's DDS
  # names), read from the .msg files alone. A .msg that does not match the wire of the
  # IDL wla3 compiles breaks the match or the decoding here.
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(wla3_msgs_dir ${CMAKE_SOURCE_DIR}/idl/ros2/wla3_msgs/msg)
  file(GLOB wla3_msgs_files CONFIGURE_DEPENDS ${wla3_msgs_dir}/*.msg)
  set(wla3_cyclone_idl ${CMAKE_BINARY_DIR}/idl_gen/cyclone/wla3_msgs.idl)
  add_custom_command(
    OUTPUT ${wla3_cyclone_idl}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/idl_gen/cyclone
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/idl/ros2/msgs.py idl ${wla3_msgs_dir}
            ${wla3_cyclone_idl}
    DEPENDS ${wla3_msgs_files} ${CMAKE_SOURCE_DIR}/idl/ros2/msgs.py
    COMMENT "wla3_msgs .msg -> IDL under ROS 2 names (Cyclone)"
    VERBATIM)
  idlc_generate(TARGET wla3_cyclone_types FILES ${wla3_cyclone_idl}
                DEFAULT_EXTENSIBILITY final WARNINGS no-implicit-extensibility)
  wla3_unit_test(wla3_cyclone_interop_test
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/interop/cyclone_interop_test.cc
    LIBS wla3_cyclone_types CycloneDDS::ddsc wla3_robot_topics wla3_test_support
    LABELS integration TIMEOUT 120)
  add_dependencies(wla3_cyclone_interop_test wla3-policy)
endif()
