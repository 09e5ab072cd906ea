// What the spine fault tests ask a ProcessCluster: a job's status as JSON, and a wait for
// its first stage to reach a step.
#pragma once

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "wla3/testing/process_cluster.h"

namespace wla3::testing {

// `text` parsed; an empty object when it is not JSON.
inline nlohmann::json ParseJsonOrEmpty(const std::string& text) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  return j.is_discarded() ? nlohmann::json::object() : j;
}

// `wla3 --json status ID`; an empty object when the coordinator did not answer.
inline nlohmann::json JobStatus(ProcessCluster& c, const std::string& id) {
  int rc = 0;
  return ParseJsonOrEmpty(c.CliJson({"status", id}, &rc));
}

// Until job `id`'s first stage reports `step` or more (polled every 100 ms).
inline bool WaitForStep(ProcessCluster& c, const std::string& id, int step, Deadline d) {
  while (!d.Expired()) {
    nlohmann::json st = JobStatus(c, id);
    if (st.contains("stages") && st["stages"][0].value("step", 0) >= step) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

}  // namespace wla3::testing
