// The control-plane messages as plain C++ structs, mirroring idl/control.idl one to one
// (the DDS transport converts; the in-process transport passes them as they are), so
// that coordinator, worker and CLI logic does not depend on DDS-generated code.
// Field meanings are documented in idl/control.idl and docs/topics.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace wla3::jobs {

// Worker states in WorkerStatusMsg::state.
inline constexpr const char* kWorkerIdle = "idle";
inline constexpr const char* kWorkerBusy = "busy";
inline constexpr const char* kWorkerDraining = "draining";

// Attempt report states (AttemptReportMsg::state).
inline constexpr const char* kReportRunning = "running";
inline constexpr const char* kReportSucceeded = "succeeded";
inline constexpr const char* kReportFailed = "failed";
inline constexpr const char* kReportCancelled = "cancelled";
// The worker gave the attempt back (drained on SIGTERM); not the stage's fault.
inline constexpr const char* kReportHandedBack = "handed_back";

// Request ops (ControlRequestMsg::op).
inline constexpr const char* kOpSubmit = "submit";
inline constexpr const char* kOpCancel = "cancel";
inline constexpr const char* kOpStatus = "status";
inline constexpr const char* kOpList = "list";
inline constexpr const char* kOpLogs = "logs";
inline constexpr const char* kOpWorkers = "workers";
inline constexpr const char* kOpMetrics = "metrics";  // a job's metric history per stage

// Must equal wla3::control::kControlVersion in idl/control.idl.
inline constexpr uint32_t kControlVersion = 1;

struct WorkerStatusMsg {
  std::string worker_id;
  uint32_t version = kControlVersion;
  std::string host;
  uint32_t cores = 0;
  int32_t pid = 0;
  std::string state = kWorkerIdle;
  std::string job_id;
  std::string attempt_id;
  uint32_t stage_index = 0;
  int32_t rank = -1;
  int64_t started_ms = 0;
  int64_t updated_ms = 0;
};

struct AssignmentMsg {
  std::string worker_id;
  uint32_t version = kControlVersion;
  std::string action = "run";  // run | cancel
  std::string attempt_id;
  std::string job_id;
  uint32_t stage_index = 0;
  std::string stage_name;
  std::string stage_kind;
  std::string options_json;
  int32_t rank = 0;
  int32_t world = 1;
  uint32_t generation = 0;
  std::vector<std::string> peers;
  uint64_t seed = 0;
  std::string artifact_dir;
  std::string resume_path;
  int64_t resume_step = 0;
  int64_t issued_ms = 0;
};

struct AttemptReportMsg {
  std::string attempt_id;
  int32_t rank = 0;
  uint32_t version = kControlVersion;
  std::string worker_id;
  std::string job_id;
  uint32_t stage_index = 0;
  std::string state = kReportRunning;
  int64_t step = 0;
  int64_t total = 0;
  std::string unit;
  std::string metrics_json = "{}";
  std::string result_json;
  std::string message;
  std::string checkpoint_path;
  int64_t checkpoint_step = 0;
  int64_t updated_ms = 0;
};

struct JobStateMsg {
  std::string job_id;
  uint32_t version = kControlVersion;
  std::string name;
  std::string state;
  uint32_t stage_index = 0;
  uint32_t stage_count = 0;
  std::string stage_name;
  std::string stage_state;
  int64_t step = 0;
  int64_t total = 0;
  std::string unit;
  double rate = 0;
  std::string metrics_json = "{}";
  std::string message;
  std::string result_json;
  uint64_t seq = 0;
  int64_t updated_ms = 0;
};

struct ControlRequestMsg {
  std::string request_id;
  std::string client_id;
  uint32_t version = kControlVersion;
  std::string op;
  std::string job_id;
  std::string spec_name;
  std::string spec_text;
  std::string args_json;
};

struct ControlReplyMsg {
  std::string request_id;
  std::string client_id;
  uint32_t version = kControlVersion;
  std::string code = "ok";
  std::string message;
  std::string body_json;
};

struct EchoRequestMsg {
  std::string request_id;
  std::string client_id;
  uint32_t version = kControlVersion;
  bool echo_payload = true;
  std::vector<uint8_t> payload;
};

struct EchoReplyMsg {
  std::string request_id;
  std::string client_id;
  uint32_t version = kControlVersion;
  uint32_t received_bytes = 0;
  std::vector<uint8_t> payload;
};

}  // namespace wla3::jobs
