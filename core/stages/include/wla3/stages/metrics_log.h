// metrics.jsonl: the metric history of a training stage, one JSON object per line in
// the stage's artifact folder, written by rank 0 every `every` steps and at the last
// step (RunStageTraining; docs/job-spec.md `metrics_every`). Each row carries `step`
// (steps completed, 1-based) first; the rest is the caller's (losses, EMA, learning
// rate, gradient norm, timings). Non-finite numbers are written as null.
//
//   WLA3_ASSIGN_OR_RETURN(MetricsLog log, MetricsLog::Open(dir + "/metrics.jsonl", resume, 10));
//   log.Append(step, row, step == total);   // row: nlohmann::ordered_json object
//
// A resumed attempt opens the file with the step it resumes from: the rows after that
// step, which a lost attempt wrote past its last checkpoint, are dropped (and a line torn
// by a kill is dropped too), so the file is the history of the trajectory the
// checkpoint continues and no step appears twice. The rewrite is atomic (a temporary
// file renamed over the old one).
#pragma once

#include <cstdint>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "wla3/common/status.h"
#include "wla3/stages/stage.h"

namespace wla3::stages {

class MetricsLog {
 public:
  // REQUIRES: every >= 1. Errors: IoError naming the path (cannot read, write or rename).
  static Expected<MetricsLog> Open(const std::string& path, int64_t resume_step, int64_t every);

  // Whether `step` gets a row: step % every == 0, or the last step. Callers ask before
  // assembling a row, so steps without one cost nothing.
  bool Due(int64_t step, bool last) const { return last || step % every_ == 0; }
  // Writes the row when Due(step, last); flushed, so a reader (or a kill) sees whole
  // lines. Errors: IoError naming the path.
  Status Append(int64_t step, const nlohmann::ordered_json& row, bool last);

  int64_t rows_kept() const { return rows_kept_; }  // from an earlier attempt

 private:
  MetricsLog() = default;
  std::string path_;
  int64_t every_ = 1;
  int64_t rows_kept_ = 0;
  std::unique_ptr<std::ofstream> out_;
};

// The metric history of a stage that keeps none of its own (record, annotate, probe,
// doctor, regress: StageSchema::writes_metrics_history false): a Reporter that passes
// everything to `inner` and also appends each progress report that advances the step to
// `log`, as {step, time_ms, total, then the report's metrics}. The worker wraps rank 0's
// reporter in one. A row that cannot be written costs the history, not the stage: the
// failure is logged once and the log is dropped.
class ProgressHistoryReporter final : public Reporter {
 public:
  ProgressHistoryReporter(Reporter* inner, MetricsLog log);
  void Progress(int64_t step, int64_t total, const Metrics& metrics) override;
  void Log(const std::string& line) override { inner_->Log(line); }
  void Checkpoint(int64_t step, const std::string& path) override {
    inner_->Checkpoint(step, path);
  }

 private:
  Reporter* inner_;
  std::optional<MetricsLog> log_;
  int64_t last_step_ = -1;
};

}  // namespace wla3::stages
