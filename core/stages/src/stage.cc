#include "wla3/stages/stage.h"

#include <filesystem>
#include <sstream>

namespace wla3::stages {

Expected<std::string> StageContext::CheckpointPath(int64_t step) const {
  std::filesystem::path p = std::filesystem::path(attempt.artifact_dir) / "checkpoints" /
                            ("step-" + std::to_string(step));
  std::error_code ec;
  std::filesystem::create_directories(p, ec);
  if (ec) return Status::IoError("checkpoint folder " + p.string() + ": " + ec.message());
  return p.string();
}

Expected<std::string> StageContext::RankDir() const {
  std::filesystem::path p =
      std::filesystem::path(attempt.artifact_dir) / ("rank-" + std::to_string(attempt.rank));
  std::error_code ec;
  std::filesystem::create_directories(p, ec);
  if (ec) return Status::IoError("rank folder " + p.string() + ": " + ec.message());
  return p.string();
}

bool StageContext::CheckpointDue(int64_t step, int64_t fallback) const {
  int64_t every = attempt.checkpoint_interval > 0 ? attempt.checkpoint_interval : fallback;
  return every > 0 && step > 0 && step % every == 0;
}

Expected<std::unique_ptr<collective::Transport>> StageContext::OpenTransport(
    int64_t lease_ms) const {
  if (open_transport) return open_transport(attempt.attempt_id, attempt.rank, lease_ms);
  return collective::CreateAttemptTransport(nullptr, attempt.attempt_id, attempt.rank, lease_ms);
}

std::string ResolvePath(const std::string& base, const std::string& path) {
  if (path.empty() || path[0] == '/' || base.empty()) return path;
  return (std::filesystem::path(base) / path).lexically_normal().string();
}

std::vector<std::string> ResolvePaths(const std::string& base, const std::string& paths) {
  std::vector<std::string> out;
  std::stringstream in(paths);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(ResolvePath(base, item));
  return out;
}

}  // namespace wla3::stages
