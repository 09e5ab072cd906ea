#include "wla3/cli/cli.h"
#include "wla3/jobs/spec_overrides.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "wla3/common/clock.h"
#include "wla3/common/hash.h"
#include "wla3/jobs/job_spec.h"

namespace wla3::cli {
namespace {

using json = nlohmann::ordered_json;

json Parse(const std::string& text) {
  json j = json::parse(text, nullptr, false);
  return j.is_discarded() ? json::object() : j;
}

std::string Str(const json& j, const char* key, const std::string& def = "") {
  if (!j.is_object() || !j.contains(key)) return def;
  const json& v = j[key];
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return def;
  return v.dump();
}

int64_t Int(const json& j, const char* key, int64_t def = 0) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return def;
  return j[key].get<int64_t>();
}

// A table cell or a progress metric: strings as they are, numbers by FormatNumber.
std::string Cell(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_integer()) return std::to_string(v.get<int64_t>());
  if (v.is_number()) return FormatNumber(v.get<double>());
  if (v.is_null()) return "-";
  return v.dump();
}

}  // namespace

std::string FormatNumber(double x) {
  if (!std::isfinite(x)) return std::isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf");
  if (x == std::trunc(x) && std::fabs(x) < 1e15) return std::to_string(int64_t(x));
  std::ostringstream s;
  s << std::setprecision(4) << x;
  return s.str();
}

std::string FitToWidth(const std::string& line, int columns) {
  if (columns <= 3 || int(line.size()) <= columns) return line;
  return line.substr(0, size_t(columns - 3)) + "...";
}

namespace {

std::string Duration(double secs) {
  if (!std::isfinite(secs) || secs < 0) return "?";
  int64_t s = int64_t(secs + 0.5);
  std::ostringstream o;
  if (s >= 3600)
    o << s / 3600 << "h" << (s % 3600) / 60 << "m";
  else if (s >= 60)
    o << s / 60 << "m" << s % 60 << "s";
  else
    o << s << "s";
  return o.str();
}

std::string MetricsText(const json& m) {
  std::string out;
  if (!m.is_object()) return out;
  for (auto it = m.begin(); it != m.end(); ++it) {
    out += (out.empty() ? "" : " ") + it.key() + "=" + Cell(it.value());
  }
  return out;
}

// The result of each stage: a table when it has rows per rank.
void PrintResult(std::ostream& out, const json& result) {
  if (!result.is_object() || !result.contains("stages") || !result["stages"].is_array()) return;
  for (const auto& st : result["stages"]) {
    const json& r = st.contains("result") ? st["result"] : json();
    if (!r.is_object() || !r.contains("ranks") || !r["ranks"].is_array() || r["ranks"].empty())
      continue;
    out << "result of stage " << Str(st, "name") << " (" << Str(r, "attempt") << "):\n";
    std::vector<std::string> header;
    for (const auto& row : r["ranks"])
      for (auto it = row.begin(); it != row.end(); ++it)
        if (std::find(header.begin(), header.end(), it.key()) == header.end())
          header.push_back(it.key());
    std::vector<std::vector<std::string>> rows;
    for (const auto& row : r["ranks"]) {
      std::vector<std::string> cells;
      for (const auto& h : header) cells.push_back(row.contains(h) ? Cell(row[h]) : "-");
      rows.push_back(cells);
    }
    out << RenderTable(header, rows);
  }
}

// The exit code for a reply the coordinator refused (ControlReplyMsg::code).
int ExitCodeForReply(const std::string& code) {
  if (code == "unavailable" || code == "timeout") return kExitUnavailable;
  if (code == "internal") return kExitInternal;
  return kExitRefused;
}

int ExitForJobState(const std::string& state) {
  if (state == "succeeded") return kExitOk;
  if (state == "cancelled") return kExitJobCancelled;
  return kExitJobFailed;
}

}  // namespace

int ExitCodeFor(const Status& s) {
  switch (s.code()) {
    case Code::kOk:
      return kExitOk;
    case Code::kUnavailable:
    case Code::kTimeout:
      return kExitUnavailable;
    case Code::kInternal:
      return kExitInternal;
    default:
      return kExitRefused;
  }
}

std::string RenderTable(const std::vector<std::string>& header,
                        const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> w(header.size(), 0);
  for (size_t i = 0; i < header.size(); ++i) w[i] = header[i].size();
  for (const auto& r : rows)
    for (size_t i = 0; i < r.size() && i < w.size(); ++i) w[i] = std::max(w[i], r[i].size());
  std::ostringstream o;
  auto line = [&](const std::vector<std::string>& cells) {
    std::string l;
    for (size_t i = 0; i < w.size(); ++i) {
      std::string c = i < cells.size() ? cells[i] : "";
      l += c;
      if (i + 1 < w.size()) l += std::string(w[i] - c.size() + 2, ' ');
    }
    while (!l.empty() && l.back() == ' ') l.pop_back();
    o << l << "\n";
  };
  std::vector<std::string> upper;
  for (auto h : header) {
    std::transform(h.begin(), h.end(), h.begin(), [](unsigned char c) { return std::toupper(c); });
    upper.push_back(h);
  }
  line(upper);
  for (const auto& r : rows) line(r);
  return o.str();
}

std::string ProgressBar(int64_t done, int64_t total, int width) {
  int filled = total > 0 ? int(std::clamp<double>(double(done) / double(total), 0, 1) * width) : 0;
  return "[" + std::string(size_t(filled), '#') + std::string(size_t(width - filled), '-') + "]";
}

Cli::Cli(jobs::ClientTransport* transport, CliOptions options, std::ostream& out, std::ostream& err)
    : transport_(transport), options_(options), out_(out), err_(err) {
  client_id_ = "wla3-cli-" + std::to_string(::getpid()) + "-" +
               Hex64(Hash64(std::to_string(MonotonicNanos())));
}

bool Cli::Request(jobs::ControlRequestMsg req, jobs::ControlReplyMsg* reply, int* code) {
  req.client_id = client_id_;
  auto r = transport_->Call(req, Deadline::InMillis(options_.request_timeout_ms));
  if (!r.ok()) {
    err_ << "wla3: " << r.status().message() << "\n";
    *code = ExitCodeFor(r.status());
    return false;
  }
  *reply = *r;
  if (reply->code != "ok") {
    err_ << "wla3: " << reply->message << "\n";
    *code = ExitCodeForReply(reply->code);
    return false;
  }
  return true;
}

int Cli::Workers() {
  jobs::ControlRequestMsg req;
  req.op = jobs::kOpWorkers;
  jobs::ControlReplyMsg rep;
  int code = 0;
  if (!Request(req, &rep, &code)) return code;
  json body = Parse(rep.body_json);
  if (options_.json) {
    out_ << body.dump(2) << "\n";
    return kExitOk;
  }
  std::vector<std::vector<std::string>> rows;
  for (const auto& w : body.value("workers", json::array())) {
    rows.push_back({Str(w, "id"), Str(w, "host"), Cell(w.value("cores", json())), Str(w, "state"),
                    Str(w, "attempt_id", "-").empty() ? "-" : Str(w, "attempt_id"),
                    Int(w, "rank", -1) < 0 ? "-" : std::to_string(Int(w, "rank"))});
  }
  if (rows.empty()) {
    out_ << "no workers have announced themselves yet\n";
    return kExitOk;
  }
  out_ << RenderTable({"id", "host", "cores", "state", "attempt", "rank"}, rows);
  return kExitOk;
}

namespace {

// The spec file's text and its parse, or the exit code after the error was printed.
struct ReadSpec {
  std::string text;
  std::optional<jobs::JobSpec> spec;
  int code = kExitOk;
};

ReadSpec ReadAndParseSpec(const std::string& path, const std::vector<std::string>& overrides,
                          std::ostream& err) {
  ReadSpec r;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    err << "wla3: " << path << ": cannot open the job spec\n";
    r.code = kExitRefused;
    return r;
  }
  std::ostringstream text;
  text << in.rdbuf();
  r.text = text.str();
  if (!overrides.empty()) {
    auto applied = jobs::ApplySpecOverrides(r.text, overrides);
    if (!applied.ok()) {
      err << "wla3: " << path << ": " << applied.status().message() << "\n";
      r.code = kExitRefused;
      return r;
    }
    r.text = *applied;
  }
  // Errors after overrides point into the rewritten spec, so say so.
  auto spec = jobs::ParseJobSpec(r.text, overrides.empty() ? path : path + " with --set");
  if (!spec.ok()) {
    err << "wla3: " << spec.status().message() << "\n";
    r.code = ExitCodeFor(spec.status());
    return r;
  }
  r.spec = std::move(*spec);
  return r;
}

}  // namespace

int Validate(const std::string& path, const std::vector<std::string>& overrides, bool as_json,
             std::ostream& out, std::ostream& err) {
  ReadSpec r = ReadAndParseSpec(path, overrides, err);
  if (!r.spec) return r.code;
  const jobs::JobSpec& s = *r.spec;
  if (as_json) {
    json stages = json::array();
    for (const jobs::StageSpec& st : s.pipeline)
      stages.push_back({{"name", st.name},
                        {"kind", st.kind},
                        {"world_size", {{"min", st.world.min}, {"max", st.world.max}}},
                        {"max_attempts", st.max_attempts}});
    out << json{{"valid", true},      {"file", path},   {"name", s.name},
                {"preset", s.preset}, {"seed", s.seed}, {"stages", stages}}
               .dump()
        << "\n";
    return kExitOk;
  }
  out << path << ": valid job '" << s.name << "', preset " << s.preset << ", seed " << s.seed
      << ", " << s.pipeline.size() << (s.pipeline.size() == 1 ? " stage" : " stages") << "\n";
  std::vector<std::vector<std::string>> rows;
  for (size_t i = 0; i < s.pipeline.size(); ++i) {
    const jobs::StageSpec& st = s.pipeline[i];
    rows.push_back({std::to_string(i), st.name, st.kind,
                    std::to_string(st.world.min) + ".." + std::to_string(st.world.max),
                    std::to_string(st.max_attempts)});
  }
  out << RenderTable({"#", "STAGE", "KIND", "WORLD", "ATTEMPTS"}, rows);
  return kExitOk;
}

int Cli::Submit(const std::string& path, const std::vector<std::string>& overrides, bool wait) {
  // Refuse a bad spec here with its location, before any round trip.
  ReadSpec spec = ReadAndParseSpec(path, overrides, err_);
  if (!spec.spec) return spec.code;
  jobs::ControlRequestMsg req;
  req.op = jobs::kOpSubmit;
  req.spec_name = path;
  req.spec_text = spec.text;
  // Unique per submit, the same for its retry (see below).
  req.args_json = json{{"submit_key", client_id_ + "-" + std::to_string(++submits_)}}.dump();
  req.client_id = client_id_;
  auto r = transport_->Call(req, Deadline::InMillis(options_.request_timeout_ms));
  if (!r.ok() && r.status().code() == Code::kTimeout) {
    // The request may have arrived and only the reply been late: the same submit_key
    // makes the retry return the job the first try created instead of a second one.
    r = transport_->Call(req, Deadline::InMillis(options_.request_timeout_ms));
  }
  if (!r.ok()) {
    err_ << "wla3: " << r.status().message() << "\n";
    return ExitCodeFor(r.status());
  }
  const jobs::ControlReplyMsg& rep = *r;
  if (rep.code != "ok") {
    err_ << "wla3: " << rep.message << "\n";
    return rep.code == "internal" ? kExitInternal : kExitRefused;
  }
  json body = Parse(rep.body_json);
  if (options_.json) {
    out_ << body.dump() << "\n";
  } else {
    out_ << Str(body, "job_id") << "\n";
  }
  return wait ? Watch(Str(body, "job_id")) : kExitOk;
}

int Cli::Status(const std::string& job_id, bool active_only, int limit) {
  jobs::ControlRequestMsg req;
  req.op = job_id.empty() ? jobs::kOpList : jobs::kOpStatus;
  req.job_id = job_id;
  if (job_id.empty()) {
    json args = {{"active", active_only}};
    if (limit > 0) args["limit"] = limit;
    req.args_json = args.dump();
  }
  jobs::ControlReplyMsg rep;
  int code = 0;
  if (!Request(req, &rep, &code)) return code;
  json body = Parse(rep.body_json);
  if (options_.json) {
    out_ << body.dump(2) << "\n";
    return kExitOk;
  }
  if (job_id.empty()) {
    std::vector<std::vector<std::string>> rows;
    for (const auto& j : body.value("jobs", json::array())) {
      rows.push_back(
          {Str(j, "id"), Str(j, "name"), Str(j, "state"),
           std::to_string(Int(j, "stages_done")) + "/" + std::to_string(Int(j, "stage_count")),
           Str(j, "current_stage", "-").empty() ? "-" : Str(j, "current_stage"),
           FormatUtc(Int(j, "updated_ms"))});
    }
    if (rows.empty()) {
      out_ << (active_only ? "no queued or running jobs\n" : "no jobs\n");
      return kExitOk;
    }
    out_ << RenderTable({"id", "name", "state", "stages", "current", "updated"}, rows);
    return kExitOk;
  }
  out_ << Str(body, "id") << "  " << Str(body, "name") << "  " << Str(body, "state");
  if (!Str(body, "message").empty()) out_ << "  (" << Str(body, "message") << ")";
  out_ << "\n  submitted " << FormatUtc(Int(body, "created_ms")) << " from "
       << Str(body, "spec_name") << "\n";
  std::vector<std::vector<std::string>> rows;
  for (const auto& s : body.value("stages", json::array())) {
    rows.push_back(
        {std::to_string(Int(s, "index")), Str(s, "name"), Str(s, "kind"), Str(s, "state"),
         std::to_string(Int(s, "step")) + "/" + std::to_string(Int(s, "total")) + " " +
             Str(s, "unit"),
         std::to_string(Int(s, "attempts_used")) + "/" + std::to_string(Int(s, "max_attempts")),
         Str(s, "message")});
  }
  out_ << RenderTable({"#", "stage", "kind", "state", "progress", "attempts", "message"}, rows);
  rows.clear();
  for (const auto& a : body.value("attempts", json::array())) {
    std::string placement;
    for (const auto& r : a.value("ranks", json::array()))
      placement +=
          (placement.empty() ? "" : ", ") + Str(r, "worker") + ":" + std::to_string(Int(r, "rank"));
    rows.push_back({Str(a, "id"), Str(a, "state"), placement, Str(a, "message")});
  }
  if (!rows.empty()) out_ << RenderTable({"attempt", "state", "workers", "message"}, rows);
  PrintResult(out_, body.value("result", json()));
  return kExitOk;
}

int Cli::Cancel(const std::string& job_id) {
  jobs::ControlRequestMsg req;
  req.op = jobs::kOpCancel;
  req.job_id = job_id;
  jobs::ControlReplyMsg rep;
  int code = 0;
  if (!Request(req, &rep, &code)) return code;
  if (options_.json) {
    out_ << rep.body_json << "\n";
  } else {
    out_ << job_id << " cancelled\n";
  }
  return kExitOk;
}

int Cli::Logs(const std::string& job_id, bool follow, int64_t follow_period_ms) {
  int64_t after = 0;
  int64_t last_answer = MonotonicNanos();
  for (;;) {
    jobs::ControlRequestMsg req;
    req.op = jobs::kOpLogs;
    req.job_id = job_id;
    req.args_json = json{{"after", after}}.dump();
    req.client_id = client_id_;
    auto rep = transport_->Call(req, Deadline::InMillis(options_.request_timeout_ms));
    if (!rep.ok()) {
      // Unanswered: a follower waits for the coordinator up to watch_stale_ms.
      if (follow && MonotonicNanos() - last_answer <= options_.watch_stale_ms * 1'000'000) {
        std::this_thread::sleep_for(std::chrono::milliseconds(follow_period_ms));
        continue;
      }
      err_ << "wla3: " << rep.status().message() << "\n";
      return ExitCodeFor(rep.status());
    }
    if (rep->code != "ok") {  // refused (no such job): at once
      err_ << "wla3: " << rep->message << "\n";
      return ExitCodeForReply(rep->code);
    }
    last_answer = MonotonicNanos();
    const json body = Parse(rep->body_json);
    if (options_.json && !follow) {
      out_ << body.dump(2) << "\n";
      return kExitOk;
    }
    for (const auto& e : body.value("events", json::array())) {
      after = std::max(after, Int(e, "seq"));
      if (options_.json) {
        out_ << e.dump() << "\n";
      } else {
        out_ << FormatUtc(Int(e, "time_ms")) << "  " << std::left << std::setw(16) << Str(e, "kind")
             << Str(e, "message") << "\n";
      }
    }
    out_ << std::flush;
    if (!follow) return kExitOk;
    const std::string state = Str(body, "state");
    if (state == "succeeded" || state == "failed" || state == "cancelled")
      return ExitForJobState(state);
    std::this_thread::sleep_for(std::chrono::milliseconds(follow_period_ms));
  }
}

int Cli::Watch(const std::string& job_id) {
  // The subscription outlives this call (a transport has one, which a later Watch
  // replaces, and a delivery may be under way when it returns), so its callback owns
  // everything it touches.
  struct Inbox {
    std::mutex mu;
    std::condition_variable cv;
    std::deque<jobs::JobStateMsg> updates;
    std::string job_id;
  };
  auto inbox = std::make_shared<Inbox>();
  inbox->job_id = job_id;
  std::mutex& mu = inbox->mu;
  std::condition_variable& cv = inbox->cv;
  std::deque<jobs::JobStateMsg>& updates = inbox->updates;
  wla3::Status sub = transport_->SubscribeJobStates([inbox](const jobs::JobStateMsg& s) {
    if (s.job_id != inbox->job_id) return;
    std::lock_guard<std::mutex> lock(inbox->mu);
    inbox->updates.push_back(s);
    inbox->cv.notify_all();
  });
  if (!sub.ok()) {
    err_ << "wla3: " << sub.message() << "\n";
    return ExitCodeFor(sub);
  }
  // A status request first: it tells an unknown job from a slow one, and gives the
  // state even where job-state samples are slow to arrive.
  auto poll = [&](jobs::JobStateMsg* out, int* code) -> bool {
    jobs::ControlRequestMsg req;
    req.op = jobs::kOpStatus;
    req.job_id = job_id;
    req.client_id = client_id_;
    auto r = transport_->Call(req, Deadline::InMillis(options_.request_timeout_ms));
    if (!r.ok()) {
      *code = ExitCodeFor(r.status());
      return false;
    }
    if (r->code != "ok") {
      err_ << "wla3: " << r->message << "\n";
      *code = kExitRefused;
      return false;
    }
    json b = Parse(r->body_json);
    out->job_id = job_id;
    out->name = Str(b, "name");
    out->state = Str(b, "state");
    out->message = Str(b, "message");
    out->result_json = b.contains("result") && !b["result"].is_null() ? b["result"].dump() : "";
    const auto stages = b.value("stages", json::array());
    out->stage_count = uint32_t(stages.size());
    for (const auto& s : stages) {
      out->stage_index = uint32_t(Int(s, "index"));
      out->stage_name = Str(s, "name");
      out->stage_state = Str(s, "state");
      out->step = Int(s, "step");
      out->total = Int(s, "total");
      out->unit = Str(s, "unit");
      out->rate = s.contains("rate") && s["rate"].is_number() ? s["rate"].get<double>() : 0;
      out->metrics_json = s.contains("metrics") ? s["metrics"].dump() : "{}";
      if (Str(s, "state") != "succeeded") break;
    }
    *code = 0;
    return true;
  };

  jobs::JobStateMsg cur;
  int code = 0;
  if (!poll(&cur, &code)) {
    if (code == kExitUnavailable)
      err_ << "wla3: cannot watch " << job_id << ": no coordinator reachable\n";
    return code;
  }
  Deadline overall = options_.watch_timeout_ms > 0 ? Deadline::InMillis(options_.watch_timeout_ms)
                                                   : Deadline::InMillis(int64_t(1) << 40);
  int64_t last_answer = MonotonicNanos();
  int64_t last_poll = MonotonicNanos();
  std::string last_line;
  bool drew_in_place = false;
  auto draw = [&](const jobs::JobStateMsg& s) {
    if (options_.json) {
      json j = {{"job_id", s.job_id},
                {"state", s.state},
                {"stage", s.stage_name},
                {"stage_index", s.stage_index},
                {"stage_count", s.stage_count},
                {"step", s.step},
                {"total", s.total},
                {"unit", s.unit},
                {"rate", s.rate},
                {"metrics", Parse(s.metrics_json)},
                {"message", s.message}};
      std::string line = j.dump();
      if (line != last_line) out_ << line << "\n" << std::flush;
      last_line = line;
      return;
    }
    std::ostringstream l;
    l << s.job_id << " " << s.name << " [" << s.state << "]";
    if (s.stage_count > 0)
      l << " stage " << s.stage_index + 1 << "/" << s.stage_count << " " << s.stage_name;
    if (s.total > 0) {
      l << " " << ProgressBar(s.step, s.total, 20) << " " << s.step << "/" << s.total << " "
        << s.unit;
      if (s.rate > 0) {
        l << "  " << std::fixed << std::setprecision(2) << s.rate << " " << s.unit << "/s";
        l << "  ETA " << Duration(double(s.total - s.step) / s.rate);
      }
    }
    std::string m = MetricsText(Parse(s.metrics_json));
    if (!m.empty()) l << "  " << m;
    if (s.total == 0 && !s.message.empty()) l << "  " << s.message;
    std::string line = l.str();
    if (line == last_line) return;
    last_line = line;
    if (options_.interactive) {
      out_ << "\r\033[K" << FitToWidth(line, options_.columns - 1) << std::flush;
      drew_in_place = true;
    } else {
      out_ << line << "\n" << std::flush;
    }
  };
  draw(cur);
  while (!(cur.state == "succeeded" || cur.state == "failed" || cur.state == "cancelled")) {
    if (overall.Expired()) {
      if (drew_in_place) out_ << "\n";
      err_ << "wla3: watch " << job_id << ": gave up after --timeout (job still " << cur.state
           << ")\n";
      return kExitUnavailable;
    }
    std::optional<jobs::JobStateMsg> next;
    {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait_for(lock, std::chrono::milliseconds(250), [&] { return !updates.empty(); });
      while (!updates.empty()) {
        if (!next || updates.front().seq >= next->seq) next = updates.front();
        updates.pop_front();
      }
    }
    if (next) {
      cur = *next;
      last_answer = MonotonicNanos();
      draw(cur);
      continue;
    }
    // Quiet for a while: ask, so a lost coordinator is noticed and a missed update seen.
    if (MonotonicNanos() - last_poll > 2'000'000'000) {
      last_poll = MonotonicNanos();
      jobs::JobStateMsg polled;
      int pc = 0;
      if (poll(&polled, &pc)) {
        last_answer = MonotonicNanos();
        cur = polled;
        draw(cur);
      } else if (pc == kExitRefused) {
        return pc;
      } else if (MonotonicNanos() - last_answer > options_.watch_stale_ms * 1'000'000) {
        if (drew_in_place) out_ << "\n";
        err_ << "wla3: watch " << job_id << ": the coordinator has not answered for "
             << options_.watch_stale_ms / 1000 << " s; giving up (the job goes on)\n";
        return kExitUnavailable;
      }
    }
  }
  if (drew_in_place) out_ << "\n";
  // The final state with the full result (the job-state sample carries it too).
  jobs::JobStateMsg final_state;
  int pc = 0;
  if (poll(&final_state, &pc)) cur = final_state;
  if (options_.json) {
    json j = {{"job_id", cur.job_id},
              {"state", cur.state},
              {"message", cur.message},
              {"result", cur.result_json.empty() ? json() : Parse(cur.result_json)}};
    out_ << j.dump() << "\n";
  } else {
    out_ << cur.job_id << " " << cur.state << (cur.message.empty() ? "" : ": " + cur.message)
         << "\n";
    if (!cur.result_json.empty()) PrintResult(out_, Parse(cur.result_json));
  }
  return ExitForJobState(cur.state);
}

}  // namespace wla3::cli
