# Generated from idl/ros2/policy.idl by idl/ros2/msgs.py; do not edit.
# How one robot is being served.
string robot_id
string state  # "ok" or "error"
# Why the last observation or chunk of this robot failed ("" when state is "ok"):
# wrong_image_size, missing_camera, non_finite_state, bad_state_size,
# unknown_embodiment, bad_version, inference_failed, chunk_rejected.
string error_code
string error_detail
uint64 episode_id
uint64 last_obs_seq  # newest observation seen
uint64 observations  # received for this robot
uint64 superseded  # replaced by a newer one before inference
uint64 bad_observations  # refused by the input checks
uint64 chunks_published
uint64 chunks_rejected  # failed the output checks, not published
uint64 values_clamped  # action values saturated at a joint/gripper limit
string last_reject_reason  # non_finite, out_of_limits, jump, malformed
