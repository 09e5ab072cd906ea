// `wla3 watch JOB`: follows a job's state as the coordinator publishes it, with a
// progress bar, until the job ends (docs/cli.md); a coordinator that stops answering
// ends the watch with exit 3.
#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <iomanip>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>

#include "job_views.h"
#include "wla3/cli/cli.h"
#include "wla3/common/clock.h"

namespace wla3::cli {

using views::Cell;
using views::Duration;
using views::ExitCodeForReply;
using views::ExitForJobState;
using views::Int;
using views::json;
using views::MetricsText;
using views::Parse;
using views::PrintResult;
using views::Str;

namespace {

// The job's state by a status request, as a job-state sample would carry it: the
// current stage is the first that has not succeeded. False with the exit code in `code`
// when the coordinator cannot be reached or refuses (the reason printed to `err`).
bool PollJobState(jobs::ClientTransport& transport, const std::string& job_id,
                  const std::string& client_id, int64_t timeout_ms, std::ostream& err,
                  jobs::JobStateMsg* out, int* code) {
  jobs::ControlRequestMsg req;
  req.op = jobs::kOpStatus;
  req.job_id = job_id;
  req.client_id = client_id;
  auto r = transport.Call(req, Deadline::InMillis(timeout_ms));
  if (!r.ok()) {
    *code = ExitCodeFor(r.status());
    return false;
  }
  if (r->code != "ok") {
    err << "wla3: " << r->message << "\n";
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
}

// One progress line of a job: state, stage, bar, rate and ETA, metrics.
std::string WatchLine(const jobs::JobStateMsg& s) {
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
  return l.str();
}

// The same as one JSON object (--json), one per change.
json WatchJson(const jobs::JobStateMsg& s) {
  return {{"job_id", s.job_id},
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
}

// The job's final state and, when it has one, its result table (or both as JSON).
void PrintFinalState(std::ostream& out, const jobs::JobStateMsg& s, bool as_json) {
  if (as_json) {
    json j = {{"job_id", s.job_id},
              {"state", s.state},
              {"message", s.message},
              {"result", s.result_json.empty() ? json() : Parse(s.result_json)}};
    out << j.dump() << "\n";
  } else {
    out << s.job_id << " " << s.state << (s.message.empty() ? "" : ": " + s.message) << "\n";
    if (!s.result_json.empty()) PrintResult(out, Parse(s.result_json));
  }
}

}  // namespace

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
  auto poll = [&](jobs::JobStateMsg* out, int* code) {
    return PollJobState(*transport_, job_id, client_id_, options_.request_timeout_ms, err_, out,
                        code);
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
      std::string line = WatchJson(s).dump();
      if (line != last_line) out_ << line << "\n" << std::flush;
      last_line = line;
      return;
    }
    std::string line = WatchLine(s);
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
  PrintFinalState(out_, cur, options_.json);
  return ExitForJobState(cur.state);
}

}  // namespace wla3::cli
