# Generated from idl/ros2/robot.idl by idl/ros2/msgs.py; do not edit.
# Policy -> robot. Reliable, keep-last 1, with a deadline.
uint32 version  # 1
string robot_id
uint64 episode_id
uint64 seq
uint64 obs_seq  # the observation this chunk answers
builtin_interfaces/Time obs_stamp
uint32 obs_step
builtin_interfaces/Time stamp
uint16 horizon  # valid steps, <= 30
uint16 action_dim  # native dims used, <= 32 (G1: 16)
uint32 ACTIONS_ROWS=30
uint32 ACTIONS_COLS=32
float32[960] actions  # robot actions, zero-padded (ACTIONS_ROWS x ACTIONS_COLS, row-major)
uint32 VALID_ROWS=30
uint32 VALID_COLS=32
bool[960] valid  # which entries of `actions` are meaningful (VALID_ROWS x VALID_COLS, row-major)
uint32 LATENTS_ROWS=30
uint32 LATENTS_COLS=32
float32[960] latents  # latent actions z (policy-internal; may be zero) (LATENTS_ROWS x LATENTS_COLS, row-major)
bool latents_valid
