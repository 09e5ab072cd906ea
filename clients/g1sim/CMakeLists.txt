# wla3_g1sim: the simulated AgiBot G1 (MuJoCo), its scenes and tasks, headless
# rendering, the Ceres-IK scripted expert, episode recording, and the DDS robot client.
# wla3-g1sim: the command line (record, render, inspect, run, expert-serve, replay).
find_package(mujoco REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video)

# wla3_g1sim_loop: the robot side of the action-chunk protocol without DDS or MuJoCo
# (chunk checks, the blended action queue, the chunk gate).
wla3_library(wla3_g1sim_loop
  SOURCES src/action_queue.cc
  PUBLIC_LIBS wla3_common)

wla3_library(wla3_g1sim
  SOURCES
    src/task.cc src/scene.cc src/sim.cc src/renderer.cc src/contact_sheet.cc src/ik.cc
    src/expert.cc src/recorder.cc src/video.cc src/rollout_video.cc
  PUBLIC_LIBS wla3_common wla3_data wla3_catalogue
  PRIVATE_LIBS mujoco::mujoco PkgConfig::OSMESA Ceres::ceres ${OpenCV_LIBS})

# wla3_g1sim_robot: the simulator as a DDS robot and the expert as a DDS policy.
wla3_library(wla3_g1sim_robot
  SOURCES src/robot_client.cc src/robot_client_values.cc src/expert_server.cc src/robot_topics.cc
  PUBLIC_LIBS wla3_g1sim wla3_g1sim_loop wla3_common wla3_robot_topics
  PRIVATE_LIBS wla3_dds wla3_robot_qos wla3_idl_robot wla3_idl_policy)

# wla3_g1sim_replay: recorded episodes through the robot loop's chunk path, in process.
wla3_library(wla3_g1sim_replay
  SOURCES src/replay.cc
  PUBLIC_LIBS wla3_g1sim wla3_g1sim_loop wla3_data wla3_common wla3_robot_topics)

wla3_executable(wla3-g1sim SOURCES src/main.cc
  LIBS wla3_g1sim_robot wla3_g1sim_replay wla3_dds CLI11::CLI11)
