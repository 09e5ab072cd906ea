// A stages::Reporter for tests that run a stage in-process: it keeps the last progress
// report (step, total, metrics) and every log line, thread-safely (stages report from their own
// threads). Header-only: only tests that already link wla3_stages include it.
#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "wla3/stages/stage.h"

namespace wla3::testing {

class RecordingReporter final : public stages::Reporter {
 public:
  void Progress(int64_t step, int64_t total, const stages::Metrics& metrics) override {
    std::lock_guard<std::mutex> l(mu);
    last_step = step;
    last_total = total;
    last_metrics = metrics;
  }
  void Log(const std::string& line) override {
    std::lock_guard<std::mutex> l(mu);
    lines.push_back(line);
  }
  void Checkpoint(int64_t, const std::string&) override {}

  std::mutex mu;
  std::vector<std::string> lines;
  int64_t last_step = 0, last_total = 0;
  stages::Metrics last_metrics;
};

}  // namespace wla3::testing
