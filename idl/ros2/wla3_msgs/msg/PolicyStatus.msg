# Generated from idl/ros2/policy.idl by idl/ros2/msgs.py; do not edit.
# Metadata and health of one policy service. Reliable, transient-local, keep-last 1:
# published at start-up, on every change of a robot's status, and periodically.
uint32 version  # 1
string service_id  # unique per process ("wla3-policy-<host>-<pid>")
string policy_kind  # "gpm" or "zero-compute" (a transport yardstick, no model)
string embodiment  # "agibot_g1"
uint16 state_dim  # native state coordinates read (G1: 16)
uint16 action_dim  # native action coordinates written (G1: 16)
uint16 horizon  # rows per chunk (<= 30)
float32 fps  # control rate the chunks are meant for, Hz
uint16 flow_steps  # Euler steps per chunk (0 for zero-compute)
bool rtc  # real-time chunking on
string[] cameras  # rgb8 cameras every observation must carry
uint32 image_height
uint32 image_width
string checkpoint_path
string checkpoint_hash  # SHA-256 of the checkpoint file ("" for zero-compute)
# Normalisation statistics of the checkpoint (native units; empty when none).
float32[] state_mean
float32[] state_std
float32[] action_mean
float32[] action_std
# Output checks applied to every chunk before it is published.
float32[] action_low
float32[] action_high
float32 max_jump  # rad: largest allowed |first row - current state| per joint
float32 max_step_jump  # rad: largest allowed change between consecutive rows
float32 clamp_margin  # fraction of a range within which values are clamped to a limit
uint64 observations
uint64 chunks_published
uint64 chunks_rejected
uint64 bad_observations
uint64 robots_refused  # observations dropped: more robots than max_robots
PolicyRobotStatus[] robots
int64 stamp_ns  # wall clock, ns since the Unix epoch
