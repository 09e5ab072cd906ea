# Generated from idl/ros2/robot.idl by idl/ros2/msgs.py; do not edit.
# One camera image. encoding "rgb8" (height*width*3 bytes, top row first) or "16UC1"
# (depth in millimetres, little-endian uint16, 0 = no return).
string camera  # "head", "hand_left", "hand_right"
uint32 height
uint32 width
string encoding
uint8[] data
