# Generated from idl/ros2/robot.idl by idl/ros2/msgs.py; do not edit.
# Robot -> policy, at the control rate. Best-effort, keep-last 1.
uint32 version  # 1
string robot_id
uint64 episode_id
uint64 seq  # increases by one per observation of a robot
builtin_interfaces/Time stamp
uint32 step  # control step within the episode
string embodiment  # "agibot_g1"
string instruction
Image[] images
float32[] state  # native state (G1: 14 joints rad + 2 gripper widths m)
float32[] extra_state  # G1: lift m, head yaw rad, head pitch rad
# Simulators only ("task/setting/seed"); empty on real robots. Lets a scripted
# policy rebuild the scene; learned policies must not read it.
string scene_id
