// What the scheduler's two halves share: the attempt state machine (scheduler.cc) and
// the request front with its JSON views of jobs, stages and attempts
// (control_service.cc). Internal to the coordinator library.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "wla3/common/status.h"
#include "wla3/coordinator/job_store.h"
#include "wla3/jobs/artifact_transfer.h"
#include "wla3/jobs/control_messages.h"

namespace wla3::coordinator::views {

// Every op HandleRequest answers (its request counts name the others "other").
inline constexpr const char* kOps[] = {jobs::kOpSubmit,  jobs::kOpCancel, jobs::kOpStatus,
                                       jobs::kOpList,    jobs::kOpLogs,   jobs::kOpWorkers,
                                       jobs::kOpMetrics, jobs::kOpFiles,  jobs::kOpFetch};

// ordered_json: replies keep the field order they are built in (result-table columns).
using json = nlohmann::ordered_json;
inline constexpr const char* kLog = "coordinator";

// A running attempt's progress: rank 0's, or, where the ranks share the stage's units,
// the sum over ranks. The total is 0 (unknown) until every rank has reported its share
// or finished (a rank may have no units), so a bar never shows one rank's share as the
// whole (3/27, then 6/54).
std::pair<int64_t, int64_t> LiveProgress(const std::vector<RankRecord>& ranks, bool shared);

// The reply to `r` with `s`'s code and message and `body` as its JSON.
jobs::ControlReplyMsg Reply(const jobs::ControlRequestMsg& r, const Status& s,
                            const json& body = json::object());

// `text` parsed, or `fallback` when it is empty or not JSON.
json ParseOr(const std::string& text, json fallback);

// The JSON views of the status and list replies (and the HTTP API).
json JobJson(const JobRecord& j);
json StageJson(const StageRecord& s);
json AttemptJson(const AttemptRecord& a);

// A worker or job id: 1..max characters of [A-Za-z0-9._-].
bool ValidId(const std::string& s, size_t max);

}  // namespace wla3::coordinator::views
