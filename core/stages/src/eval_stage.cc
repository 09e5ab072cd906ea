#include "wla3/stages/eval_stage.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "child_process.h"
#include "g1_catalogue.h"
#include "png_encoder.h"
#include "wla3/common/hash.h"

namespace wla3::stages {
namespace {

using json = nlohmann::json;

// Relative paths are relative to the stage's artifact folder (as for every stage).
std::string Resolve(const std::string& base, const std::string& path) {
  if (path.empty() || path[0] == '/' || base.empty()) return path;
  return (std::filesystem::path(base) / path).lexically_normal().string();
}

// A DDS domain no other process on this host holds (the lock files of the test support
// library, so that eval ranks, jobs and tests never share one). Held until destruction.
class DomainLock {
 public:
  ~DomainLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  Status Take(uint64_t salt) {
    const std::string dir = "/tmp/wla3-test-domains";
    ::mkdir(dir.c_str(), 0777);
    ::chmod(dir.c_str(), 0777);
    const int start = static_cast<int>(salt % 130);
    for (int i = 0; i < 130; ++i) {
      const int d = 100 + (start + i) % 130;
      const std::string path = dir + "/" + std::to_string(d) + ".lock";
      const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
      if (fd < 0) continue;
      if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
        fd_ = fd;
        domain_ = d;
        return Status::Ok();
      }
      ::close(fd);
    }
    return Status::Unavailable("eval: no free DDS domain in 100..229 on this host");
  }
  int domain() const { return domain_; }

 private:
  int fd_ = -1;
  int domain_ = -1;
};

std::string Pct(double r) {
  if (r < 0) return "–";
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << 100.0 * r;
  return s.str();
}

// Setting colours of the chart (listed in report.md).
constexpr uint8_t kColours[4][3] = {{66, 133, 244}, {219, 68, 55}, {244, 180, 0}, {15, 157, 88}};
const char* kColourNames[4] = {"blue", "red", "yellow", "green"};

// An episode as rank-<r>/episodes.json and report.json's episode_list hold it.
json EpisodeJson(const EvalEpisode& e) {
  return {{"task", e.task},   {"setting", e.setting}, {"seed", e.seed}, {"success", e.success},
          {"steps", e.steps}, {"reason", e.reason},   {"fit", e.fit}};
}
EvalEpisode EpisodeFromJson(const json& e) {
  return {e.value("task", ""),       e.value("setting", ""), e.value("seed", uint64_t{0}),
          e.value("success", false), e.value("steps", 0),    e.value("reason", ""),
          e.value("fit", false)};
}

}  // namespace

int64_t ParseRejectedChunks(const std::string& output) {
  const std::string stop = "wla3-policy stopped:";
  const size_t at = output.rfind(stop);
  if (at == std::string::npos) return -1;
  std::istringstream in(output.substr(at + stop.size(), output.find('\n', at) - at));
  std::string key;
  int64_t value = 0;
  while (in >> key) {
    if (key == "rejected") return (in >> value) ? value : -1;
  }
  return -1;
}

bool ParseEpisodeLine(const std::string& line, EvalEpisode* e) {
  std::istringstream in(line);
  std::string word, robot;
  if (!(in >> word) || word != "episode") return false;
  std::map<std::string, std::string> kv;
  std::string k, v;
  while (in >> k >> v) kv[k] = v;
  for (const char* need : {"task", "setting", "seed", "success", "steps", "reason"})
    if (!kv.count(need)) return false;
  try {
    e->task = kv["task"];
    e->setting = kv["setting"];
    e->seed = std::stoull(kv["seed"]);
    e->success = kv["success"] == "1";
    e->steps = std::stoi(kv["steps"]);
    e->reason = kv["reason"];
  } catch (...) {
    return false;
  }
  return true;
}

EvalSummary SummariseEval(const std::vector<EvalEpisode>& episodes) {
  EvalSummary s;
  auto index = [](std::vector<std::string>* v, const std::string& x) {
    auto it = std::find(v->begin(), v->end(), x);
    if (it != v->end()) return static_cast<size_t>(it - v->begin());
    v->push_back(x);
    return v->size() - 1;
  };
  // Canonical order first (the paper's), then anything else as seen.
  for (const auto& t : kAllTasks)
    for (const auto& e : episodes)
      if (e.task == t) {
        index(&s.tasks, t);
        break;
      }
  for (const auto& st : kAllSettings)
    for (const auto& e : episodes)
      if (e.setting == st) {
        index(&s.settings, st);
        break;
      }
  for (const auto& e : episodes) {
    index(&s.tasks, e.task);
    index(&s.settings, e.setting);
  }
  std::vector<std::vector<std::pair<int, int>>> cell(
      s.tasks.size(), std::vector<std::pair<int, int>>(s.settings.size(), {0, 0}));
  for (const auto& e : episodes) {
    auto& c = cell[index(&s.tasks, e.task)][index(&s.settings, e.setting)];
    ++c.first;
    c.second += e.success;
    ++s.episodes;
    s.successes += e.success;
  }
  s.cell_rate.assign(s.tasks.size(), std::vector<double>(s.settings.size(), -1));
  s.task_rate.assign(s.tasks.size(), 0);
  s.setting_rate.assign(s.settings.size(), 0);
  std::vector<std::pair<int, int>> per_task(s.tasks.size()), per_setting(s.settings.size());
  for (size_t t = 0; t < s.tasks.size(); ++t)
    for (size_t k = 0; k < s.settings.size(); ++k) {
      const auto& c = cell[t][k];
      if (c.first > 0) s.cell_rate[t][k] = static_cast<double>(c.second) / c.first;
      per_task[t].first += c.first;
      per_task[t].second += c.second;
      per_setting[k].first += c.first;
      per_setting[k].second += c.second;
    }
  double sum = 0;
  for (size_t t = 0; t < s.tasks.size(); ++t) {
    s.task_rate[t] =
        per_task[t].first ? static_cast<double>(per_task[t].second) / per_task[t].first : 0;
    sum += s.task_rate[t];
  }
  for (size_t k = 0; k < s.settings.size(); ++k)
    s.setting_rate[k] = per_setting[k].first
                            ? static_cast<double>(per_setting[k].second) / per_setting[k].first
                            : 0;
  s.macro = s.tasks.empty() ? 0 : sum / static_cast<double>(s.tasks.size());
  return s;
}

std::string EvalMarkdown(const EvalSummary& s) {
  std::ostringstream m;
  m << "| task |";
  for (const auto& st : s.settings) m << " " << st << " |";
  m << " all settings |\n| --- |";
  for (size_t k = 0; k <= s.settings.size(); ++k) m << " --- |";
  m << "\n";
  for (size_t t = 0; t < s.tasks.size(); ++t) {
    m << "| " << s.tasks[t] << " |";
    for (size_t k = 0; k < s.settings.size(); ++k) m << " " << Pct(s.cell_rate[t][k]) << " |";
    m << " " << Pct(s.task_rate[t]) << " |\n";
  }
  m << "| **all tasks** |";
  for (size_t k = 0; k < s.settings.size(); ++k) m << " " << Pct(s.setting_rate[k]) << " |";
  m << " **" << Pct(s.macro) << "** (macro) |\n";
  return m.str();
}

Status WriteEvalChart(const EvalSummary& s, const std::string& path) {
  // Groups: one per task and one for the macro-average; a bar per setting (the macro
  // group shows the per-setting rates). Grid lines every 25%.
  const int groups = static_cast<int>(s.tasks.size()) + 1;
  const int bars = std::max<int>(1, static_cast<int>(s.settings.size()));
  const int bar_w = 14, gap = 18, margin = 30, plot_h = 240;
  const int w = margin * 2 + groups * (bars * bar_w + gap);
  const int h = plot_h + margin * 2;
  std::vector<uint8_t> img(static_cast<size_t>(w) * h * 3, 255);
  auto fill = [&](int x0, int y0, int x1, int y1, const uint8_t* c) {
    for (int y = std::max(0, y0); y < std::min(h, y1); ++y)
      for (int x = std::max(0, x0); x < std::min(w, x1); ++x)
        for (int k = 0; k < 3; ++k) img[(static_cast<size_t>(y) * w + x) * 3 + k] = c[k];
  };
  const uint8_t grid[3] = {220, 220, 220}, axis[3] = {60, 60, 60};
  for (int q = 0; q <= 4; ++q) {
    const int y = margin + plot_h - q * plot_h / 4;
    fill(margin, y, w - margin, y + 1, q == 0 ? axis : grid);
  }
  for (int g = 0; g < groups; ++g) {
    const bool macro = g == groups - 1;
    for (int b = 0; b < static_cast<int>(s.settings.size()); ++b) {
      const double r = macro ? s.setting_rate[b] : s.cell_rate[g][b];
      if (r < 0) continue;
      const int x0 = margin + g * (bars * bar_w + gap) + gap / 2 + b * bar_w;
      const int top = margin + plot_h - static_cast<int>(std::lround(r * plot_h));
      fill(x0, top, x0 + bar_w - 2, margin + plot_h, kColours[b % 4]);
    }
    if (macro) {  // the macro-average as a black line across its group
      const int x0 = margin + g * (bars * bar_w + gap) + gap / 2;
      const int y = margin + plot_h - static_cast<int>(std::lround(s.macro * plot_h));
      fill(x0 - 3, y - 1, x0 + bars * bar_w + 3, y + 2, axis);
    }
  }
  return WriteFileAtomic(path, EncodePng(w, h, img));
}

namespace {

class EvalStage final : public Stage {
 public:
  Expected<std::string> Run(StageContext& ctx) override {
    const jobs::StageOptions& so = ctx.options;
    const std::string dir = ctx.attempt.artifact_dir;
    const std::string policy = so.GetString("policy");
    const std::vector<std::string> tasks = SplitList(so.GetString("tasks"), kAllTasks);
    const std::vector<std::string> settings = SplitList(so.GetString("settings"), kAllSettings);
    const int episodes = static_cast<int>(so.GetInt("episodes"));
    const uint64_t seed = static_cast<uint64_t>(so.GetInt("seed"));
    const double episode_timeout_s = so.GetFloat("episode_timeout_s");
    const std::string bin = BinDir(so.GetString("bin_dir"));
    WLA3_ASSIGN_OR_RETURN(const std::string rank_dir, ctx.RankDir());

    // The unseen-seed cells, then (fit_episodes > 0) one standard-setting cell per task on
    // the training seeds: fit and generalisation measured by the same loop.
    const int fit_episodes = static_cast<int>(so.GetInt("fit_episodes"));
    const uint64_t fit_seed = static_cast<uint64_t>(so.GetInt("fit_seed"));
    struct Cell {
      std::string task, setting;
      uint64_t seed;
      int episodes;
      bool fit;
    };
    std::vector<Cell> all_cells;
    for (const std::string& task : tasks)
      for (const std::string& setting : settings)
        all_cells.push_back({task, setting, seed, episodes, false});
    if (fit_episodes > 0)
      for (const std::string& task : tasks)
        all_cells.push_back({task, "standard", fit_seed, fit_episodes, true});
    std::vector<Cell> cells;
    int64_t total = 0;
    for (size_t n = 0; n < all_cells.size(); ++n) {
      if (static_cast<int>(n % static_cast<size_t>(ctx.attempt.world)) != ctx.attempt.rank)
        continue;
      cells.push_back(all_cells[n]);
      total += all_cells[n].episodes;
    }

    std::vector<EvalEpisode> mine;
    int64_t chunks_rejected = -1;  // by the service's output checks; -1: not known
    if (!cells.empty()) {
      DomainLock domain;
      WLA3_RETURN_IF_ERROR(domain.Take(Hash64(ctx.attempt.attempt_id) ^ ::getpid()));
      const std::string d = std::to_string(domain.domain());
      std::unique_ptr<Child> server;
      std::string ready;
      if (policy == "expert") {
        WLA3_ASSIGN_OR_RETURN(
            server,
            Child::Spawn(bin + "/wla3-g1sim", {"--domain", d, "--profile", "local", "expert-serve"},
                         rank_dir + "/policy.log"));
        ready = "expert-serve ready";
      } else {
        // Rejected chunks are logged at info: the log then says why a robot got nothing
        // to execute.
        std::vector<std::string> args = {"--domain",     d,
                                         "--profile",    "local",
                                         "--flow-steps", std::to_string(so.GetInt("flow_steps")),
                                         "--rtc",        so.GetBool("rtc") ? "on" : "off",
                                         "--seed",       std::to_string(seed),
                                         "--log-level",  "info"};
        if (policy == "zero") {
          args.insert(args.end(), {"--policy", "zero"});
        } else {
          args.insert(args.end(), {"--checkpoint", Resolve(dir, so.GetString("checkpoint"))});
        }
        WLA3_ASSIGN_OR_RETURN(server,
                              Child::Spawn(bin + "/wla3-policy", args, rank_dir + "/policy.log"));
        ready = "wla3-policy ready";
      }
      const Deadline start_by = Deadline::InMillis(so.GetInt("start_timeout_ms"));
      while (server->Output().find(ready) == std::string::npos) {
        if (server->Poll())
          return Status::FailedPrecondition("eval: the policy service exited with " +
                                            std::to_string(*server->Poll()) + ": " +
                                            server->Tail());
        if (start_by.Expired())
          return Status::Timeout("eval: the policy service was not ready within " +
                                 std::to_string(so.GetInt("start_timeout_ms")) + " ms");
        if (!ctx.cancel->SleepFor(std::chrono::milliseconds(50)))
          return Status::Cancelled("eval: cancelled while starting the policy service");
      }
      ctx.reporter->Log("eval rank " + std::to_string(ctx.attempt.rank) + ": " + policy +
                        " policy on DDS domain " + d + ", " + std::to_string(cells.size()) +
                        " cells, " + std::to_string(total) + " episodes");
      int cell_index = 0;
      for (const Cell& c : cells) {
        const std::string& task = c.task;
        const std::string& setting = c.setting;
        const std::string log =
            rank_dir + "/run-" + std::to_string(cell_index++) + "-" + task + "-" + setting + ".log";
        WLA3_ASSIGN_OR_RETURN(auto robot,
                              Child::Spawn(bin + "/wla3-g1sim",
                                           {"--domain",
                                            d,
                                            "--profile",
                                            "local",
                                            "run",
                                            "--task",
                                            task,
                                            "--setting",
                                            setting,
                                            "--episodes",
                                            std::to_string(c.episodes),
                                            "--seed",
                                            std::to_string(c.seed),
                                            "--robot-id",
                                            "eval-" + ctx.attempt.attempt_id + "-r" +
                                                std::to_string(ctx.attempt.rank),
                                            "--rate-hz",
                                            std::to_string(so.GetFloat("rate_hz")),
                                            "--max-steps",
                                            std::to_string(so.GetInt("max_steps")),
                                            "--episode-timeout-s",
                                            std::to_string(episode_timeout_s),
                                            "--size",
                                            std::to_string(so.GetInt("image_size")),
                                            "--policy-timeout-ms",
                                            std::to_string(so.GetInt("policy_timeout_ms"))},
                                           log));
        const Deadline bound = Deadline::InMillis(
            static_cast<int64_t>(c.episodes * (episode_timeout_s + 10) * 1000) + 60000);
        std::vector<EvalEpisode> cell;
        auto harvest = [&] {
          cell.clear();
          std::istringstream out(robot->Output());
          std::string line;
          EvalEpisode e;
          while (std::getline(out, line))
            if (ParseEpisodeLine(line, &e)) {
              e.fit = c.fit;
              cell.push_back(e);
            }
          ctx.reporter->Progress(
              static_cast<int64_t>(mine.size() + cell.size()), total,
              {{"successes",
                static_cast<double>(std::count_if(
                    cell.begin(), cell.end(), [](const EvalEpisode& x) { return x.success; }))}});
        };
        std::optional<int> rc;
        while (!(rc = robot->Poll())) {
          if (bound.Expired())
            return Status::Timeout("eval: " + task + "/" + setting +
                                   " did not finish in time: " + robot->Tail());
          if (server->Poll())
            return Status::Unavailable("eval: the policy service died (exit " +
                                       std::to_string(*server->Poll()) + "): " + server->Tail());
          if (!ctx.cancel->SleepFor(std::chrono::milliseconds(200)))
            return Status::Cancelled("eval: cancelled during " + task + "/" + setting);
          harvest();
        }
        harvest();
        if (*rc != 0 && *rc != 1) {
          // The robot gave up (no usable chunk within policy_timeout_ms): the episodes it
          // did not finish count as failures, the evaluation goes on.
          if (server->Poll() || *rc != 3)
            return Status::Internal("eval: wla3-g1sim run exited with " + std::to_string(*rc) +
                                    " on " + task + "/" + setting + ": " + robot->Tail());
          ctx.reporter->Log("eval: " + task + "/" + setting + ": the robot got no usable chunk; " +
                            std::to_string(c.episodes - static_cast<int>(cell.size())) +
                            " episodes count as failures");
          for (int i = static_cast<int>(cell.size()); i < c.episodes; ++i)
            cell.push_back({task, setting, c.seed + static_cast<uint64_t>(i), false, 0,
                            "no_usable_chunk", c.fit});
        }
        mine.insert(mine.end(), cell.begin(), cell.end());
      }
      server->Terminate();
      for (int i = 0; i < 50 && !server->Poll(); ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (policy != "expert") {
        chunks_rejected = ParseRejectedChunks(server->Output());
        if (chunks_rejected < 0)
          ctx.reporter->Log("eval: the policy service printed no stop line; refusals unknown");
      }
    }

    json rows = json::array();
    for (const auto& e : mine) rows.push_back(EpisodeJson(e));
    // The attempt id guards rank 0 against a file left by an earlier attempt.
    const json mine_j = {{"attempt", ctx.attempt.attempt_id},
                         {"episodes", rows},
                         {"chunks_rejected", chunks_rejected}};
    WLA3_RETURN_IF_ERROR(WriteFileAtomic(rank_dir + "/episodes.json", mine_j.dump(1)));
    const int my_ok = static_cast<int>(
        std::count_if(mine.begin(), mine.end(), [](const EvalEpisode& e) { return e.success; }));
    if (ctx.attempt.rank != 0) {
      json r = {{"rank", ctx.attempt.rank}, {"episodes", mine.size()}, {"successes", my_ok}};
      return r.dump();
    }

    // Rank 0: every rank's episodes, then the report.
    std::vector<EvalEpisode> all;
    int64_t rejected_total = 0;
    bool rejected_known = true;
    const Deadline wait_all = Deadline::InMillis(so.GetInt("gather_timeout_ms"));
    for (int r = 0; r < ctx.attempt.world; ++r) {
      const std::string f = dir + "/rank-" + std::to_string(r) + "/episodes.json";
      json j;
      for (;;) {
        if (std::filesystem::exists(f)) {
          WLA3_ASSIGN_OR_RETURN(std::string text, ReadFile(f));
          j = json::parse(text, nullptr, false);
          if (!j.is_object() || !j.contains("episodes") || !j["episodes"].is_array())
            return Status::Corruption("eval: " + f + " is not an episodes file");
          if (j.value("attempt", "") == ctx.attempt.attempt_id) break;
        }
        if (wait_all.Expired())
          return Status::Timeout("eval: rank " + std::to_string(r) + " wrote no " + f +
                                 " for attempt " + ctx.attempt.attempt_id);
        if (!ctx.cancel->SleepFor(std::chrono::milliseconds(200)))
          return Status::Cancelled("eval: cancelled while gathering the ranks' episodes");
      }
      const int64_t rejected = j.value("chunks_rejected", int64_t{-1});
      if (rejected >= 0) {
        rejected_total += rejected;
      } else if (!j["episodes"].empty()) {
        rejected_known = false;
      }
      for (const auto& e : j["episodes"]) all.push_back(EpisodeFromJson(e));
    }
    std::vector<EvalEpisode> unseen, fit;
    for (const EvalEpisode& e : all) (e.fit ? fit : unseen).push_back(e);
    const EvalSummary s = SummariseEval(unseen);
    json report = {{"policy", policy},
                   {"checkpoint", policy == "gpm" ? Resolve(dir, so.GetString("checkpoint")) : ""},
                   {"flow_steps", so.GetInt("flow_steps")},
                   {"rtc", so.GetBool("rtc")},
                   {"seeds", {seed, seed + static_cast<uint64_t>(episodes) - 1}},
                   {"episodes_per_cell", episodes},
                   {"episodes", s.episodes},
                   {"successes", s.successes},
                   {"macro", s.macro},
                   // Chunks the policy service refused to publish (output checks), over
                   // every rank; null when a service did not say.
                   {"chunks_rejected", rejected_known ? json(rejected_total) : json(nullptr)}};
    json per_task = json::object(), per_setting = json::object(), cells_j = json::object();
    for (size_t t = 0; t < s.tasks.size(); ++t) {
      per_task[s.tasks[t]] = s.task_rate[t];
      for (size_t k = 0; k < s.settings.size(); ++k)
        if (s.cell_rate[t][k] >= 0) cells_j[s.tasks[t] + "/" + s.settings[k]] = s.cell_rate[t][k];
    }
    for (size_t k = 0; k < s.settings.size(); ++k) per_setting[s.settings[k]] = s.setting_rate[k];
    report["per_task"] = per_task;
    report["per_setting"] = per_setting;
    report["cells"] = cells_j;
    std::string fit_md;
    if (!fit.empty()) {
      const EvalSummary f = SummariseEval(fit);
      json fit_task = json::object();
      for (size_t t = 0; t < f.tasks.size(); ++t) fit_task[f.tasks[t]] = f.task_rate[t];
      report["fit"] = {{"setting", "standard"},
                       {"seeds", {fit_seed, fit_seed + static_cast<uint64_t>(fit_episodes) - 1}},
                       {"episodes_per_cell", fit_episodes},
                       {"episodes", f.episodes},
                       {"successes", f.successes},
                       {"macro", f.macro},
                       {"per_task", fit_task}};
      std::ostringstream fm;
      fm << "\nFit: success rate (%) on the training seeds " << fit_seed << "–"
         << fit_seed + fit_episodes - 1 << " (" << fit_episodes
         << " per task, standard setting), beside the unseen seeds above:\n\n"
         << EvalMarkdown(f);
      fit_md = fm.str();
    }
    json eps = json::array();
    for (const auto& e : all) eps.push_back(EpisodeJson(e));
    report["episode_list"] = eps;
    const std::string md = EvalMarkdown(s);
    std::ostringstream legend;
    legend << "\nSuccess rate (%) of `" << policy << "` over " << episodes
           << " seeded episodes per cell (seeds " << seed << "–" << seed + episodes - 1
           << "); macro = mean over tasks. report.png bars per setting:";
    for (size_t k = 0; k < s.settings.size(); ++k)
      legend << " " << s.settings[k] << " = " << kColourNames[k % 4]
             << (k + 1 < s.settings.size() ? "," : ";");
    legend << " black line = macro-average.\n";
    WLA3_RETURN_IF_ERROR(WriteFileAtomic(dir + "/report.json", report.dump(1)));
    WLA3_RETURN_IF_ERROR(WriteFileAtomic(dir + "/report.md", md + legend.str() + fit_md));
    WLA3_RETURN_IF_ERROR(WriteEvalChart(s, dir + "/report.png"));
    std::istringstream lines(md);
    for (std::string line; std::getline(lines, line);) ctx.reporter->Log(line);
    if (!fit_md.empty()) ctx.reporter->Log(fit_md);

    json row = {{"rank", 0},
                {"episodes", s.episodes},
                {"successes", s.successes},
                {"macro_pct", std::round(1000 * s.macro) / 10}};
    for (size_t t = 0; t < s.tasks.size(); ++t)
      row[s.tasks[t] + "_pct"] = std::round(1000 * s.task_rate[t]) / 10;
    for (size_t k = 0; k < s.settings.size(); ++k)
      row[s.settings[k] + "_pct"] = std::round(1000 * s.setting_rate[k]) / 10;
    if (report.contains("fit"))
      row["fit_macro_pct"] = std::round(1000 * report["fit"]["macro"].get<double>()) / 10;
    row["report"] = dir + "/report.md";
    return row.dump();
  }
};

}  // namespace

std::unique_ptr<Stage> MakeEvalStage() { return std::make_unique<EvalStage>(); }

}  // namespace wla3::stages
