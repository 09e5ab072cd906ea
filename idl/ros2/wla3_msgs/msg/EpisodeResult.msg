# Generated from idl/ros2/robot.idl by idl/ros2/msgs.py; do not edit.
# Robot -> CLI/eval, once per episode. Reliable.
uint32 version  # 1
string robot_id
uint64 episode_id
string task
string setting
uint64 seed
bool success
uint32 steps
string reason  # "success", "timeout", ...
builtin_interfaces/Time stamp
