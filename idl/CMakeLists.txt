# Every idl/<stem>.idl becomes the library wla3_idl_<stem>; every idl/ros2/<stem>.idl
# becomes wla3_idl_<stem> with ROS 2 type names (robot-facing topics, DESIGN.md §3).
file(GLOB wla3_idl_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.idl)
foreach(idl IN LISTS wla3_idl_files)
  get_filename_component(stem ${idl} NAME_WE)
  wla3_idl(TARGET wla3_idl_${stem} IDL ${idl})
endforeach()
file(GLOB wla3_ros2_idl_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ros2/*.idl)
foreach(idl IN LISTS wla3_ros2_idl_files)
  get_filename_component(stem ${idl} NAME_WE)
  wla3_idl(TARGET wla3_idl_${stem} IDL ${idl} ROS2)
endforeach()
# robot.idl's Time to and from int64 nanoseconds (wla3/idl/robot_time.h), for every user
# of the robot types.
target_include_directories(wla3_idl_robot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/ros2/stamp)

# wla3_robot_topics: the robot-facing topic names (header only, no Fast DDS types).
add_library(wla3_robot_topics INTERFACE)
target_include_directories(wla3_robot_topics INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/ros2/include)

# wla3_control_topics: the control-plane and collective topic names (header only).
add_library(wla3_control_topics INTERFACE)
target_include_directories(wla3_control_topics INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# wla3_robot_qos: each robot topic's QoS and sample bound (header only, over core/dds's
# TopicQos), for every writer and reader of the robot topics.
add_library(wla3_robot_qos INTERFACE)
target_include_directories(wla3_robot_qos INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/ros2/qos)
target_link_libraries(wla3_robot_qos INTERFACE wla3_robot_topics wla3_dds)
