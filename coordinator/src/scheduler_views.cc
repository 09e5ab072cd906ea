#include "scheduler_views.h"

#include <cctype>

namespace wla3::coordinator::views {

std::pair<int64_t, int64_t> LiveProgress(const std::vector<RankRecord>& ranks, bool shared) {
  if (ranks.empty()) return {0, 0};
  if (!shared) return {ranks.front().step, ranks.front().total};
  int64_t step = 0, total = 0;
  bool all_reported = true;
  for (const RankRecord& k : ranks) {
    step += k.step;
    total += k.total;
    all_reported &= k.total > 0 || k.state != jobs::kReportRunning;
  }
  return {step, all_reported ? total : 0};
}

jobs::ControlReplyMsg Reply(const jobs::ControlRequestMsg& r, const Status& s, const json& body) {
  jobs::ControlReplyMsg out;
  out.request_id = r.request_id;
  out.client_id = r.client_id;
  out.code = std::string(CodeName(s.code()));
  out.message = s.message();
  out.body_json = body.dump(-1, ' ', false, json::error_handler_t::replace);
  return out;
}

json ParseOr(const std::string& text, json fallback) {
  if (text.empty()) return fallback;
  json j = json::parse(text, nullptr, false);
  return j.is_discarded() ? fallback : j;
}

json JobJson(const JobRecord& j) {
  return {{"id", j.id},
          {"name", j.name},
          {"spec_name", j.spec_name},
          {"state", j.state},
          {"message", j.message},
          {"created_ms", j.created_ms},
          {"updated_ms", j.updated_ms},
          {"ended_ms", j.ended_ms},
          {"result", ParseOr(j.result_json, nullptr)}};
}

json StageJson(const StageRecord& s) {
  return {{"index", s.index},
          {"name", s.name},
          {"kind", s.kind},
          {"state", s.state},
          {"world_size", {{"min", s.world_min}, {"max", s.world_max}}},
          {"max_attempts", s.max_attempts},
          {"attempts_used", s.attempts_used},
          {"attempts_started", s.attempts_started},
          {"options", ParseOr(s.options_json, json::object())},
          {"step", s.step},
          {"total", s.total},
          {"unit", s.unit},
          {"metrics", ParseOr(s.metrics_json, json::object())},
          {"result", ParseOr(s.result_json, nullptr)},
          {"message", s.message},
          {"checkpoint", {{"path", s.checkpoint_path}, {"step", s.checkpoint_step}}},
          {"started_ms", s.started_ms},
          {"ended_ms", s.ended_ms}};
}

json AttemptJson(const AttemptRecord& a) {
  json ranks = json::array();
  for (const auto& r : a.ranks) {
    ranks.push_back({{"rank", r.rank},
                     {"worker", r.worker_id},
                     {"state", r.state},
                     {"step", r.step},
                     {"total", r.total},
                     {"message", r.message}});
  }
  return {{"id", a.id},
          {"stage_index", a.stage_index},
          {"number", a.number},
          {"generation", a.generation},
          {"state", a.state},
          {"message", a.message},
          {"started_ms", a.started_ms},
          {"ended_ms", a.ended_ms},
          {"ranks", ranks}};
}

bool ValidId(const std::string& s, size_t max) {
  if (s.empty() || s.size() > max) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'))
      return false;
  return true;
}

}  // namespace wla3::coordinator::views
