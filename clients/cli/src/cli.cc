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

#include "job_views.h"
#include "wla3/common/clock.h"
#include "wla3/common/hash.h"
#include "wla3/jobs/job_spec.h"

namespace wla3::cli {

using views::Cell;
using views::ExitCodeForReply;
using views::ExitForJobState;
using views::Int;
using views::json;
using views::Parse;
using views::PrintResult;
using views::Str;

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

}  // namespace wla3::cli
