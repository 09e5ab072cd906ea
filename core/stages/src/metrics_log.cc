#include "wla3/stages/metrics_log.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>

#include "wla3/common/clock.h"

namespace wla3::stages {

Expected<MetricsLog> MetricsLog::Open(const std::string& path, int64_t resume_step, int64_t every) {
  if (every < 1) return Status::InvalidArgument("metrics log " + path + ": every must be >= 1");
  MetricsLog log;
  log.path_ = path;
  log.every_ = every;
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
  std::vector<std::string> kept;
  size_t lines = 0;
  if (std::filesystem::exists(path, ec)) {
    std::ifstream in(path);
    if (!in)
      return Status::IoError("metrics log " + path + ": cannot read: " + std::strerror(errno));
    std::string line;
    while (std::getline(in, line)) {
      ++lines;
      nlohmann::json row = nlohmann::json::parse(line, nullptr, false);
      if (!row.is_object() || !row.contains("step") || !row["step"].is_number_integer()) continue;
      if (row["step"].get<int64_t>() <= resume_step) kept.push_back(line);
    }
  }
  if (kept.size() < lines) {  // rows past the resume step, or a torn line: rewrite
    const std::string tmp = path + ".tmp";
    {
      std::ofstream out(tmp, std::ios::trunc);
      for (const auto& line : kept) out << line << '\n';
      out.flush();
      if (!out)
        return Status::IoError("metrics log " + tmp + ": cannot write: " + std::strerror(errno));
    }
    std::filesystem::rename(tmp, path, ec);
    if (ec)
      return Status::IoError("metrics log " + path + ": cannot rename " + tmp + ": " +
                             ec.message());
  }
  log.rows_kept_ = static_cast<int64_t>(kept.size());
  log.out_ = std::make_unique<std::ofstream>(path, std::ios::app);
  if (!*log.out_)
    return Status::IoError("metrics log " + path + ": cannot open: " + std::strerror(errno));
  return log;
}

Status MetricsLog::Append(int64_t step, const nlohmann::ordered_json& row, bool last) {
  if (!Due(step, last)) return Status::Ok();
  nlohmann::ordered_json line = {{"step", step}};
  for (auto it = row.begin(); it != row.end(); ++it) {
    if (it.key() != "step") line[it.key()] = it.value();
  }
  *out_ << line.dump() << '\n';
  out_->flush();
  if (!*out_)
    return Status::IoError("metrics log " + path_ + ": cannot write: " + std::strerror(errno));
  return Status::Ok();
}

ProgressHistoryReporter::ProgressHistoryReporter(Reporter* inner, MetricsLog log)
    : inner_(inner), log_(std::move(log)) {}

void ProgressHistoryReporter::Progress(int64_t step, int64_t total, const Metrics& metrics) {
  inner_->Progress(step, total, metrics);
  if (!log_ || step <= last_step_) return;
  last_step_ = step;
  nlohmann::ordered_json row = {{"time_ms", WallMillis()}, {"total", total}};
  for (const auto& [name, value] : metrics) row[name] = value;  // NaN is written as null
  if (Status s = log_->Append(step, row, step == total); !s.ok()) {
    inner_->Log(s.ToString() + "; the metric history stops here");
    log_.reset();
  }
}

}  // namespace wla3::stages
