# wla3_idl(TARGET name IDL file.idl [ROS2])
#
# Runs fastddsgen on one IDL file at build time into ${CMAKE_BINARY_DIR}/idl_gen/wla3_idl
# and wraps the generated type and PubSubType sources in a static library `name`.
# Code includes the result as "wla3_idl/<stem>.h" and "wla3_idl/<stem>PubSubTypes.h".
# ROS2 registers the types under ROS 2 names (ns::dds_::Name_), for robot-facing topics.
find_program(FASTDDSGEN fastddsgen REQUIRED)

function(wla3_idl)
  cmake_parse_arguments(ARG "ROS2" "TARGET;IDL" "" ${ARGN})
  get_filename_component(stem ${ARG_IDL} NAME_WE)
  set(out_dir ${CMAKE_BINARY_DIR}/idl_gen/wla3_idl)
  set(outputs ${out_dir}/${stem}.h ${out_dir}/${stem}.cxx
              ${out_dir}/${stem}PubSubTypes.h ${out_dir}/${stem}PubSubTypes.cxx)
  set(flags -replace -d ${out_dir})
  if(ARG_ROS2)
    list(APPEND flags -typeros2)
  endif()
  # fastddsgen writes nothing (and reports no error) when the output folder is missing.
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${out_dir}
    COMMAND ${FASTDDSGEN} ${flags} ${ARG_IDL}
    COMMAND ${CMAKE_COMMAND} -E touch ${outputs}
    DEPENDS ${ARG_IDL}
    COMMENT "fastddsgen ${stem}.idl"
    VERBATIM)
  add_library(${ARG_TARGET} STATIC ${out_dir}/${stem}.cxx ${out_dir}/${stem}PubSubTypes.cxx)
  target_include_directories(${ARG_TARGET} SYSTEM PUBLIC ${CMAKE_BINARY_DIR}/idl_gen)
  target_link_libraries(${ARG_TARGET} PUBLIC fastrtps fastcdr)
  # Generated code is not ours to fix: no -Werror here.
  target_compile_options(${ARG_TARGET} PRIVATE -w)
endfunction()
