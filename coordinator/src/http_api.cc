#include "wla3/coordinator/http_api.h"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "wla3/http/prometheus.h"
#include "wla3/jobs/artifact_transfer.h"

namespace wla3::coordinator {
namespace {

using json = nlohmann::json;

int HttpStatusFor(const std::string& code) {
  if (code == "ok") return 200;
  if (code == "invalid_argument" || code == "out_of_range") return 400;
  if (code == "not_found") return 404;
  if (code == "unavailable" || code == "timeout") return 503;
  return 500;
}

http::Response Error(int status, const std::string& code, const std::string& message) {
  return http::Json(json{{"error", code}, {"message", message}}.dump(), status);
}

// A query value that must be a whole number within [lo, hi]; absent: nullopt.
Expected<std::optional<int64_t>> IntParam(const http::Request& r, const std::string& key,
                                          int64_t lo, int64_t hi) {
  auto it = r.query.find(key);
  if (it == r.query.end()) return std::optional<int64_t>();
  int64_t v = 0;
  const std::string& s = it->second;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size() || v < lo || v > hi)
    return Status::InvalidArgument("query '" + key + "=" + s.substr(0, 64) +
                                   "' is not a whole number within " + std::to_string(lo) + ".." +
                                   std::to_string(hi));
  return std::optional<int64_t>(v);
}

// Answers through the scheduler as the CLI's request would be answered.
http::Response Ask(Scheduler& scheduler, const char* op, const std::string& job_id,
                   const json& args) {
  jobs::ControlRequestMsg req;
  req.request_id = "http";
  req.client_id = "http";
  req.op = op;
  req.job_id = job_id;
  req.args_json = args.dump();
  const jobs::ControlReplyMsg reply = scheduler.HandleRequest(req);
  if (reply.code != "ok") return Error(HttpStatusFor(reply.code), reply.code, reply.message);
  return http::Json(reply.body_json.empty() ? "{}" : reply.body_json);
}

// Parses the optional integer queries named in `keys` into `args`, or answers 400.
struct IntQuery {
  const char* key;
  int64_t lo, hi;
};
std::optional<http::Response> ReadQuery(const http::Request& r,
                                        std::initializer_list<IntQuery> keys, json& args) {
  for (const IntQuery& q : keys) {
    auto v = IntParam(r, q.key, q.lo, q.hi);
    if (!v.ok()) return Error(400, "invalid_argument", v.status().message());
    if (v->has_value()) args[q.key] = **v;
  }
  return std::nullopt;
}

// A whole artifact file as the body, typed by its extension so that a browser shows
// it (a video plays, a chart is drawn). Larger files are for `wla3 artifacts --get`.
constexpr int64_t kMaxFileBodyBytes = 64 << 20;
http::Response FileResponse(const std::string& path) {
  static const std::map<std::string, std::string> kTypes = {{".mp4", "video/mp4"},
                                                            {".png", "image/png"},
                                                            {".json", "application/json"},
                                                            {".jsonl", "application/x-ndjson"},
                                                            {".md", "text/markdown; charset=utf-8"},
                                                            {".txt", "text/plain; charset=utf-8"},
                                                            {".log", "text/plain; charset=utf-8"},
                                                            {".csv", "text/csv; charset=utf-8"}};
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Error(404, "not_found", "cannot read " + path);
  if (static_cast<int64_t>(size) > kMaxFileBodyBytes)
    return Error(413, "out_of_range",
                 std::to_string(size) + " bytes is over the " +
                     std::to_string(kMaxFileBodyBytes >> 20) +
                     " MiB this route serves; fetch it with wla3 artifacts JOB --get PATH");
  std::ifstream in(path, std::ios::binary);
  std::string body(size, '\0');
  if (!in.read(body.data(), static_cast<std::streamsize>(size)))
    return Error(500, "io_error", "short read of " + path);
  const auto type = kTypes.find(std::filesystem::path(path).extension().string());
  return http::Response{200, type == kTypes.end() ? "application/octet-stream" : type->second,
                        std::move(body)};
}

}  // namespace

void AddHttpRoutes(http::Server& server, Scheduler& scheduler) {
  server.Get("/", [](const http::Request&) { return http::Html(DashboardPage()); });
  server.Get("/api/jobs", [&scheduler](const http::Request& r) {
    json args = json::object();
    if (auto bad = ReadQuery(r, {{"limit", 0, 10000}, {"active", 0, 1}}, args)) return *bad;
    if (args.contains("active")) args["active"] = args["active"].get<int64_t>() == 1;
    return Ask(scheduler, jobs::kOpList, "", args);
  });
  server.Get(R"(/api/jobs/([^/]+))", [&scheduler](const http::Request& r) {
    return Ask(scheduler, jobs::kOpStatus, r.captures.at(0), json::object());
  });
  server.Get(R"(/api/jobs/([^/]+)/metrics)", [&scheduler](const http::Request& r) {
    json args = json::object();
    if (auto bad = ReadQuery(r, {{"stage", 0, 1 << 20}, {"limit", 2, 100000}}, args)) return *bad;
    return Ask(scheduler, jobs::kOpMetrics, r.captures.at(0), args);
  });
  server.Get(R"(/api/jobs/([^/]+)/logs)", [&scheduler](const http::Request& r) {
    json args = json::object();
    if (auto bad = ReadQuery(r, {{"after", 0, INT64_MAX}}, args)) return *bad;
    return Ask(scheduler, jobs::kOpLogs, r.captures.at(0), args);
  });
  server.Get(R"(/api/jobs/([^/]+)/files)", [&scheduler](const http::Request& r) {
    json args = json::object();
    if (auto it = r.query.find("under"); it != r.query.end()) args["under"] = it->second;
    return Ask(scheduler, jobs::kOpFiles, r.captures.at(0), args);
  });
  server.Get(R"(/api/jobs/([^/]+)/files/(.+))", [&scheduler](const http::Request& r) {
    auto path = scheduler.ArtifactFilePath(r.captures.at(0), r.captures.at(1));
    if (!path.ok())
      return Error(HttpStatusFor(std::string(CodeName(path.status().code()))),
                   std::string(CodeName(path.status().code())), path.status().message());
    return FileResponse(*path);
  });
  server.Get("/api/workers", [&scheduler](const http::Request&) {
    return Ask(scheduler, jobs::kOpWorkers, "", json::object());
  });
  server.Get("/metrics", [&scheduler](const http::Request&) {
    auto m = scheduler.MetricsSnapshot();
    if (!m.ok())
      return http::Text("# the job store did not answer: " + m.status().ToString() + "\n", 503);
    http::Response out = http::Text(RenderPrometheus(*m));
    out.content_type = http::kPrometheusContentType;
    return out;
  });
}

std::string RenderPrometheus(const SchedulerMetrics& m) {
  http::PrometheusText out;
  out.Family("wla3_jobs", "gauge", "Jobs in the coordinator's store, by state.");
  for (const auto& [state, n] : m.jobs_by_state) out.Sample({{"state", state}}, double(n));
  out.Family("wla3_workers", "gauge",
             "Workers the coordinator has seen, by state (lost: its liveliness lease ran out).");
  for (const auto& [state, n] : m.workers_by_state) out.Sample({{"state", state}}, double(n));

  const auto labels = [](const SchedulerMetrics::Stage& s) {
    return http::Labels{{"job", s.job_id},
                        {"job_name", s.job_name},
                        {"stage", s.stage_name},
                        {"stage_index", std::to_string(s.stage_index)}};
  };
  out.Family("wla3_stage_world_size", "gauge", "Ranks of each running stage attempt.");
  for (const auto& s : m.running) out.Sample(labels(s), s.world);
  const auto with = [&labels](const SchedulerMetrics::Stage& s, const char* key,
                              const std::string& value) {
    http::Labels l = labels(s);
    l.emplace_back(key, value);
    return l;
  };
  out.Family("wla3_stage_progress", "gauge",
             "Units done by each running stage (steps, episodes; see the unit label).");
  for (const auto& s : m.running) out.Sample(with(s, "unit", s.unit), double(s.step));
  out.Family("wla3_stage_total", "gauge", "Units each running stage will do in all.");
  for (const auto& s : m.running) out.Sample(with(s, "unit", s.unit), double(s.total));
  out.Family("wla3_stage_rate_per_second", "gauge",
             "Units per second of each running stage, over its recent progress.");
  for (const auto& s : m.running) out.Sample(with(s, "unit", s.unit), s.rate);
  // Rank 0's latest step: its compute and gradient-exchange times, and each loss branch.
  std::vector<std::pair<const SchedulerMetrics::Stage*, json>> live;
  for (const auto& s : m.running) {
    json j = json::parse(s.metrics_json, nullptr, false);
    if (j.is_object()) live.emplace_back(&s, std::move(j));
  }
  out.Family("wla3_stage_step_ms", "gauge",
             "Rank 0's latest training step of each running stage, by part (compute: forward, "
             "backward and optimiser; comm: the gradient exchange).");
  for (const auto& [s, j] : live)
    for (const char* part : {"compute", "comm"}) {
      const std::string key = std::string(part) + "_ms";
      if (j.contains(key) && j[key].is_number())
        out.Sample(with(*s, "part", part), j[key].get<double>());
    }
  out.Family("wla3_stage_loss", "gauge",
             "Rank 0's latest loss of each running training stage, by branch.");
  for (const auto& [s, j] : live)
    for (const auto& [key, value] : j.items()) {
      if (key.rfind("loss_", 0) == 0 && value.is_number())
        out.Sample(with(*s, "branch", key.substr(5)), value.get<double>());
    }
  out.Family("wla3_control_requests_total", "counter",
             "Control requests the coordinator answered since it started, by op and reply code "
             "(the CLI's over DDS and this endpoint's).");
  for (const auto& [key, n] : m.requests)
    out.Sample({{"op", key.first}, {"code", key.second}}, double(n));
  return out.Take();
}

}  // namespace wla3::coordinator
