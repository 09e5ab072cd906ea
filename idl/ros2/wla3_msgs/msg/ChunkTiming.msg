# Generated from idl/ros2/policy.idl by idl/ros2/msgs.py; do not edit.
# Where the time of one chunk went. Best effort, keep-last 8.
uint32 version  # 1
string service_id
string robot_id
uint64 episode_id
uint64 chunk_seq  # ActionChunk::seq (0 when rejected)
uint64 obs_seq
float64 queue_ms  # observation received -> inference started
float64 infer_ms  # policy compute (input checks, flow integration, RTC)
float64 check_ms  # output checks
float64 write_ms  # DataWriter::write
float64 service_ms  # observation received -> chunk written
float64 obs_age_ms  # observation stamp -> chunk written (wall clocks of both hosts)
uint16 flow_steps
bool rtc_applied
uint16 rtc_delay_steps  # estimated inference delay used by RTC, steps
bool rejected
string reject_reason
int64 stamp_ns
