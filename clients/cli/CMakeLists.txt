# wla3_cli_lib: the CLI's commands over any ClientTransport; `wla3` wires them to DDS.
wla3_library(wla3_cli_lib
  SOURCES src/cli.cc src/output.cc src/job_views.cc src/watch_command.cc src/metrics_command.cc src/plot_command.cc src/artifacts_command.cc
    src/security_command.cc src/topic_command.cc
  PUBLIC_LIBS wla3_jobs wla3_dds
  PRIVATE_LIBS wla3_control_topics wla3_robot_topics wla3_robot_qos wla3_idl_robot wla3_idl_policy
    nlohmann_json::nlohmann_json)

if(TARGET wla3_jobs_dds)
  wla3_executable(wla3
    SOURCES src/main.cc
    LIBS wla3_cli_lib wla3_jobs_dds CLI11::CLI11)
endif()
