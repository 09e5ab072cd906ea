# cmake -DIN=idl/ros2/<stem>.idl -DOUT=<dir>/<stem>.idl -P Wla3RosDdsIdl.cmake
#
# Writes the IDL a ROS 2 middleware compiles for the same types: every struct of module
# wla3_msgs::msg moves into wla3_msgs::msg::dds_ and gains a trailing underscore
# (Observation -> wla3_msgs::msg::dds_::Observation_), the names fastddsgen -typeros2
# registers. Another vendor's code generator (Cyclone DDS's idlc) then reads the project's
# own definitions under the names the wla3 programs use, so a drift in either fails the
# interop test instead of being copied by hand.
file(READ ${IN} text)
string(REGEX MATCHALL "struct [A-Za-z_][A-Za-z0-9_]*" decls "${text}")
foreach(decl IN LISTS decls)
  string(REPLACE "struct " "" name "${decl}")
  # Whole-word occurrences only: declarations, member types and sequence<...> arguments.
  string(REGEX REPLACE "([^A-Za-z0-9_])${name}([^A-Za-z0-9_])" "\\1${name}_\\2" text "${text}")
endforeach()
string(REPLACE "module msg {" "module msg {\nmodule dds_ {" text "${text}")
string(REPLACE "};  // module msg" "};  // module dds_\n};  // module msg" text "${text}")
if(NOT text MATCHES "module dds_ {" OR NOT text MATCHES "// module dds_")
  message(FATAL_ERROR "${IN}: expected 'module msg {' ... '};  // module msg'")
endif()
file(WRITE ${OUT} "// Generated from ${IN} by cmake/Wla3RosDdsIdl.cmake; do not edit.\n${text}")
