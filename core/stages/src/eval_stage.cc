#include "wla3/stages/eval_stage.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bar_chart.h"
#include "eval_runner.h"
#include "g1_catalogue.h"
#include "wla3/common/check.h"
#include "wla3/stages/metrics_log.h"

namespace wla3::stages {
namespace {

using json = nlohmann::json;

// Relative paths are relative to the stage's artifact folder (as for every stage).
std::string Resolve(const std::string& base, const std::string& path) {
  if (path.empty() || path[0] == '/' || base.empty()) return path;
  return (std::filesystem::path(base) / path).lexically_normal().string();
}

std::string Pct(double r) {
  if (r < 0) return "–";
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << 100.0 * r;
  return s.str();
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
    e->grasp_step = kv.count("grasp_step") ? std::stoi(kv["grasp_step"]) : -1;
    e->reach_m = kv.count("reach_m") ? std::stod(kv["reach_m"]) : -1;
    e->video = kv.count("video") ? kv["video"] : "";
    e->takeovers = kv.count("takeovers") ? std::stoi(kv["takeovers"]) : 0;
    e->takeover_successes =
        kv.count("takeover_successes") ? std::stoi(kv["takeover_successes"]) : 0;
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
    s.grasped += e.grasp_step >= 0;
    s.failed_after_grasp += e.grasp_step >= 0 && !e.success;
  }
  std::vector<double> misses;
  for (const auto& e : episodes)
    if (!e.success && e.grasp_step < 0 && e.reach_m >= 0) misses.push_back(e.reach_m);
  if (!misses.empty()) {
    std::sort(misses.begin(), misses.end());
    const size_t h = misses.size() / 2;
    s.never_held_median_reach_m = misses.size() % 2 ? misses[h] : 0.5 * (misses[h - 1] + misses[h]);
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
  const int failures = s.episodes - s.successes;
  m << "\nA hand held the object in " << s.grasped << " of " << s.episodes << " episodes; of the "
    << failures << " failures, " << failures - s.failed_after_grasp << " never held it and "
    << s.failed_after_grasp << " held it and still failed.";
  if (s.never_held_median_reach_m >= 0) {
    char cm[32];
    std::snprintf(cm, sizeof cm, "%.1f", 100 * s.never_held_median_reach_m);
    m << " Those that never held it came within a median " << cm << " cm of the object's centre.";
  }
  m << "\n";
  return m.str();
}

Status WriteEvalChart(const EvalSummary& s, const std::string& path) {
  BarChart c;
  char macro[32];
  std::snprintf(macro, sizeof macro, "%.1f", 100 * s.macro);
  c.title = "Closed-loop success per task and setting, " + std::to_string(s.episodes) +
            " episodes; macro over tasks " + macro + " %";
  c.ylabel = "success (%)";
  c.series = s.settings;
  // One group per task and one for the macro-average over tasks.
  for (size_t t = 0; t <= s.tasks.size(); ++t) {
    const bool macro_row = t == s.tasks.size();
    c.groups.push_back(macro_row ? std::string("macro") : s.tasks[t]);
    std::vector<double> row;
    for (size_t k = 0; k < s.settings.size(); ++k) {
      const double r = macro_row ? s.setting_rate[k] : s.cell_rate[t][k];
      row.push_back(r < 0 ? NAN : 100 * r);
    }
    c.values.push_back(std::move(row));
  }
  return WriteBarChart(c, path);
}

size_t BestCandidate(const std::vector<double>& macro) {
  WLA3_CHECK(!macro.empty()) << "BestCandidate of no candidates";
  size_t best = 0;
  for (size_t c = 1; c < macro.size(); ++c)
    if (macro[c] >= macro[best]) best = c;
  return best;
}

namespace {

// Candidates of checkpoint selection: every <select_from>/step-<N>/<name of checkpoint>,
// in step order, then `checkpoint` itself (the final one) unless it is one of them.
struct Candidate {
  std::string checkpoint;
  int64_t step = -1;  // -1: the final checkpoint
};
Expected<std::vector<Candidate>> ListCandidates(const std::string& folder,
                                                const std::string& final_checkpoint) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    return Status::NotFound("eval: select_from " + folder + " is not a folder");
  const std::string name = fs::path(final_checkpoint).filename().string();
  std::vector<Candidate> out;
  for (const fs::directory_entry& d : fs::directory_iterator(folder, ec)) {
    const std::string dir = d.path().filename().string();
    if (dir.rfind("step-", 0) != 0) continue;
    int64_t step = -1;
    try {
      step = std::stoll(dir.substr(5));
    } catch (...) {
      continue;
    }
    const fs::path file = d.path() / name;
    if (fs::is_regular_file(file, ec)) out.push_back({file.string(), step});
  }
  std::sort(out.begin(), out.end(),
            [](const Candidate& a, const Candidate& b) { return a.step < b.step; });
  const bool listed = std::any_of(out.begin(), out.end(), [&](const Candidate& c) {
    return fs::equivalent(c.checkpoint, final_checkpoint, ec);
  });
  if (!listed) out.push_back({final_checkpoint, -1});
  return out;
}

// The rollout videos of `unseen` whose files are in <dir>/videos (a rank that stopped
// early leaves none), in episode order: {task, setting, seed, success, file}, file
// relative to dir.
json VideoList(const std::vector<EvalEpisode>& unseen, const std::string& dir) {
  json out = json::array();
  std::error_code ec;
  for (const EvalEpisode& e : unseen)
    if (!e.video.empty() && std::filesystem::is_regular_file(dir + "/videos/" + e.video, ec))
      out.push_back({{"task", e.task},
                     {"setting", e.setting},
                     {"seed", e.seed},
                     {"success", e.success},
                     {"file", "videos/" + e.video}});
  return out;
}

// report.md's links to the videos: a row per task, a column per setting.
std::string VideosMarkdown(const json& videos, const EvalSummary& s) {
  if (videos.empty()) return "";
  std::ostringstream m;
  m << "\nRollout videos (H.264 MP4: a third-person view beside the policy's head camera, "
       "one frame per control step):\n\n| task |";
  for (const auto& st : s.settings) m << " " << st << " |";
  m << "\n| --- |";
  for (size_t k = 0; k < s.settings.size(); ++k) m << " --- |";
  m << "\n";
  for (const auto& task : s.tasks) {
    m << "| " << task << " |";
    for (const auto& st : s.settings) {
      std::string cell;
      for (const json& v : videos) {
        if (v["task"] != task || v["setting"] != st) continue;
        cell += (cell.empty() ? " " : ", ") + std::string("[seed ") + v["seed"].dump() + ", " +
                (v["success"].get<bool>() ? "success" : "failure") + "](" +
                v["file"].get<std::string>() + ")";
      }
      m << (cell.empty() ? " –" : cell) << " |";
    }
    m << "\n";
  }
  return m.str();
}

// metrics.jsonl of the eval: {step, task, setting, seed, fit, success, steps, reason,
// grasp_step, reach_m} per episode, `unseen` first.
Status WriteEpisodeHistory(const std::string& path, const std::vector<EvalEpisode>& unseen,
                           const std::vector<EvalEpisode>& fit) {
  WLA3_ASSIGN_OR_RETURN(MetricsLog log, MetricsLog::Open(path, 0, 1));
  int64_t step = 0;
  for (const std::vector<EvalEpisode>* part : {&unseen, &fit}) {
    for (const EvalEpisode& e : *part) {
      nlohmann::ordered_json row = {
          {"task", e.task},     {"setting", e.setting},       {"seed", e.seed},
          {"fit", e.fit},       {"success", e.success},       {"steps", e.steps},
          {"reason", e.reason}, {"grasp_step", e.grasp_step}, {"reach_m", e.reach_m}};
      ++step;
      WLA3_RETURN_IF_ERROR(log.Append(step, row, false));
    }
  }
  return Status::Ok();
}

// The option takeover_steps: "" (none) or ascending control steps "30,60,90".
Expected<std::vector<int>> ParseTakeoverSteps(const std::string& text) {
  std::vector<int> steps;
  if (text == "all") return Status::InvalidArgument("eval: takeover_steps: name the steps");
  for (const std::string& item : SplitList(text, {})) {
    char* end = nullptr;
    const long v = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || v < 1 || v > 100000)
      return Status::InvalidArgument("eval: takeover_steps: '" + item +
                                     "' is not a control step within 1..100000");
    if (!steps.empty() && v <= steps.back())
      return Status::InvalidArgument("eval: takeover_steps must ascend ('" + text + "')");
    steps.push_back(static_cast<int>(v));
  }
  return steps;
}

// Seeds [first, first + n) as "a–b".
std::string SeedRange(uint64_t first, int n) {
  return std::to_string(first) + "–" + std::to_string(first + static_cast<uint64_t>(n) - 1);
}
bool Overlap(uint64_t a, int na, uint64_t b, int nb) {
  return na > 0 && nb > 0 && a < b + static_cast<uint64_t>(nb) && b < a + static_cast<uint64_t>(na);
}

// The cells of this rank among `all` (cell i belongs to rank i % world).
template <typename T>
std::vector<T> MyShare(const StageContext& ctx, const std::vector<T>& all) {
  std::vector<T> mine;
  for (size_t n = 0; n < all.size(); ++n)
    if (static_cast<int>(n % static_cast<size_t>(ctx.attempt.world)) == ctx.attempt.rank)
      mine.push_back(all[n]);
  return mine;
}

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
    const int fit_episodes = static_cast<int>(so.GetInt("fit_episodes"));
    const uint64_t fit_seed = static_cast<uint64_t>(so.GetInt("fit_seed"));
    const int select_episodes = static_cast<int>(so.GetInt("select_episodes"));
    const uint64_t select_seed = static_cast<uint64_t>(so.GetInt("select_seed"));
    WLA3_ASSIGN_OR_RETURN(const std::string rank_dir, ctx.RankDir());
    if (so.GetBool("lockstep") && so.GetFloat("rate_hz") > 0)
      return Status::InvalidArgument("eval: lockstep needs rate_hz 0 (the robot waits, unpaced)");
    EvalPolicy served{policy, policy == "gpm" ? Resolve(dir, so.GetString("checkpoint")) : ""};
    WLA3_ASSIGN_OR_RETURN(const std::vector<int> takeover_steps,
                          ParseTakeoverSteps(so.GetString("takeover_steps")));
    if (!takeover_steps.empty() && !so.GetBool("lockstep"))
      return Status::InvalidArgument(
          "eval: takeover_steps need lockstep (a takeover stalls the robot)");
    if (!takeover_steps.empty() && fit_episodes == 0)
      return Status::InvalidArgument(
          "eval: takeover_steps take over the fit cells (training seeds): set fit_episodes");

    // Checkpoint selection on validation seeds: scene seeds of the training distribution
    // (standard setting) that are neither evaluation nor fit seeds.
    std::vector<Candidate> candidates;
    if (!so.GetString("select_from").empty()) {
      if (policy != "gpm") return Status::InvalidArgument("eval: select_from needs policy gpm");
      if (Overlap(select_seed, select_episodes, seed, episodes) ||
          Overlap(select_seed, select_episodes, fit_seed, fit_episodes))
        return Status::InvalidArgument(
            "eval: the validation seeds " + SeedRange(select_seed, select_episodes) +
            " (select_seed, select_episodes) overlap the evaluation seeds " +
            SeedRange(seed, episodes) +
            (fit_episodes > 0 ? " or the fit seeds " + SeedRange(fit_seed, fit_episodes) : ""));
      WLA3_ASSIGN_OR_RETURN(
          candidates, ListCandidates(Resolve(dir, so.GetString("select_from")), served.checkpoint));
    }

    // The unseen-seed cells, then (fit_episodes > 0) one standard-setting cell per task on
    // the training seeds: fit and generalisation measured by the same loop.
    std::vector<EvalCell> all_cells;
    for (const std::string& task : tasks)
      for (const std::string& setting : settings)
        all_cells.push_back({task, setting, seed, episodes, false});
    if (fit_episodes > 0)
      for (const std::string& task : tasks)
        all_cells.push_back({task, "standard", fit_seed, fit_episodes, true});
    const std::vector<EvalCell> cells = MyShare(ctx, all_cells);
    // Selection cells: (candidate, task), shared round-robin like the others.
    std::vector<std::pair<size_t, EvalCell>> select_cells;
    for (size_t c = 0; c < candidates.size(); ++c)
      for (const std::string& task : tasks)
        select_cells.push_back({c, {task, "standard", select_seed, select_episodes, false}});
    select_cells = MyShare(ctx, select_cells);
    EvalProgress progress;
    for (const EvalCell& c : cells) progress.total += c.episodes;
    for (const auto& [c, cell] : select_cells) progress.total += cell.episodes;

    json selection;
    if (!candidates.empty()) {
      WLA3_ASSIGN_OR_RETURN(selection, Select(ctx, candidates, select_cells, &progress));
      served.checkpoint = selection["selected"].get<std::string>();
    }

    WLA3_ASSIGN_OR_RETURN(EvalRun run, RunEvalCells(ctx, served, cells, "", &progress));
    WLA3_RETURN_IF_ERROR(WriteAttemptFile(
        ctx, rank_dir + "/episodes.json",
        {{"episodes", EpisodesJson(run.episodes)}, {"chunks_rejected", run.chunks_rejected}}));
    const int my_ok = static_cast<int>(std::count_if(
        run.episodes.begin(), run.episodes.end(), [](const EvalEpisode& e) { return e.success; }));
    if (ctx.attempt.rank != 0) {
      json r = {
          {"rank", ctx.attempt.rank}, {"episodes", run.episodes.size()}, {"successes", my_ok}};
      return r.dump();
    }

    // Rank 0: every rank's episodes, then the report.
    std::vector<EvalEpisode> all;
    int64_t rejected_total = 0;
    bool rejected_known = true;
    for (int r = 0; r < ctx.attempt.world; ++r) {
      const std::string f = dir + "/rank-" + std::to_string(r) + "/episodes.json";
      WLA3_ASSIGN_OR_RETURN(json j, WaitForAttemptFile(ctx, f));
      if (!j.contains("episodes") || !j["episodes"].is_array())
        return Status::Corruption("eval: " + f + " is not an episodes file");
      const int64_t rejected = j.value("chunks_rejected", int64_t{-1});
      if (rejected >= 0) {
        rejected_total += rejected;
      } else if (!j["episodes"].empty()) {
        rejected_known = false;
      }
      for (const EvalEpisode& e : EpisodesFromJson(j["episodes"])) all.push_back(e);
    }
    std::vector<EvalEpisode> unseen, fit;
    for (const EvalEpisode& e : all) (e.fit ? fit : unseen).push_back(e);
    const EvalSummary s = SummariseEval(unseen);
    json report = {{"policy", policy},
                   {"checkpoint", served.checkpoint},
                   {"flow_steps", so.GetInt("flow_steps")},
                   {"noise_scale", so.GetFloat("noise_scale")},
                   {"rtc", so.GetBool("rtc")},
                   {"seeds", {seed, seed + static_cast<uint64_t>(episodes) - 1}},
                   {"episodes_per_cell", episodes},
                   {"episodes", s.episodes},
                   {"successes", s.successes},
                   {"grasped", s.grasped},
                   {"failed_after_grasp", s.failed_after_grasp},
                   {"never_held_median_reach_m", s.never_held_median_reach_m},
                   {"macro", s.macro},
                   // Chunks the policy service refused to publish (output checks), over
                   // every rank; null when a service did not say.
                   {"chunks_rejected", rejected_known ? json(rejected_total) : json(nullptr)}};
    if (!selection.is_null()) {
      selection.erase("attempt");
      report["selection"] = selection;
    }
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
                       {"grasped", f.grasped},
                       {"failed_after_grasp", f.failed_after_grasp},
                       {"never_held_median_reach_m", f.never_held_median_reach_m},
                       {"macro", f.macro},
                       {"per_task", fit_task}};
      std::ostringstream fm;
      fm << "\nFit: success rate (%) on the training seeds " << SeedRange(fit_seed, fit_episodes)
         << " (" << fit_episodes
         << " per task, standard setting), beside the unseen seeds above:\n\n"
         << EvalMarkdown(f);
      fit_md = fm.str();
    }
    if (!takeover_steps.empty()) {
      int n = 0, ok = 0;
      for (const EvalEpisode& e : fit) n += e.takeovers, ok += e.takeover_successes;
      report["takeover"] = {
          {"dir", "takeover"}, {"steps", takeover_steps}, {"recordings", n}, {"successful", ok}};
      ctx.reporter->Log("eval: " + std::to_string(n) + " expert takeovers recorded in " + dir +
                        "/takeover (" + std::to_string(ok) + " reached the goal)");
    }
    report["episode_list"] = EpisodesJson(all);
    report["videos"] = VideoList(unseen, dir);
    const std::string md = EvalMarkdown(s);
    std::ostringstream legend;
    legend << "\nSuccess rate (%) of `" << policy << "` over " << episodes
           << " seeded episodes per cell (seeds " << SeedRange(seed, episodes)
           << "); macro = mean over tasks. report.png draws the table: a labelled bar per "
              "setting for each task and for the macro-average.\n";
    if (!selection.is_null()) legend << SelectionMarkdown(selection);
    WLA3_RETURN_IF_ERROR(WriteFileAtomic(dir + "/report.json", report.dump(1)));
    WLA3_RETURN_IF_ERROR(WriteFileAtomic(
        dir + "/report.md", md + legend.str() + fit_md + VideosMarkdown(report["videos"], s)));
    // The stage's metric history: one row per episode, the unseen seeds then the fit.
    if (Status h = WriteEpisodeHistory(dir + "/metrics.jsonl", unseen, fit); !h.ok())
      ctx.reporter->Log("eval: " + h.ToString() + "; no metric history is written");
    // The chart is a picture of report.json: without it the evaluation still stands.
    if (Status chart = WriteEvalChart(s, dir + "/report.png"); !chart.ok())
      ctx.reporter->Log("eval: report.png not drawn: " + chart.message());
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
    if (!selection.is_null()) row["selected_step"] = selection["selected_step"];
    row["report"] = dir + "/report.md";
    return row.dump();
  }

 private:
  // Runs this rank's selection cells (one policy service per candidate), gathers every
  // rank's on rank 0, which picks the candidate with the highest macro success (the
  // later one on a tie: more training for the same result) and writes select.json; the
  // other ranks wait for that file. Returns its content.
  static Expected<json> Select(StageContext& ctx, const std::vector<Candidate>& candidates,
                               const std::vector<std::pair<size_t, EvalCell>>& my_cells,
                               EvalProgress* progress) {
    const std::string dir = ctx.attempt.artifact_dir;
    WLA3_ASSIGN_OR_RETURN(const std::string rank_dir, ctx.RankDir());
    json mine = json::array();
    for (size_t c = 0; c < candidates.size(); ++c) {
      std::vector<EvalCell> cells;
      for (const auto& [index, cell] : my_cells)
        if (index == c) cells.push_back(cell);
      if (cells.empty()) continue;
      WLA3_ASSIGN_OR_RETURN(EvalRun run,
                            RunEvalCells(ctx, {"gpm", candidates[c].checkpoint}, cells,
                                         "select-" + std::to_string(c) + "-", progress));
      mine.push_back({{"candidate", c}, {"episodes", EpisodesJson(run.episodes)}});
    }
    WLA3_RETURN_IF_ERROR(WriteAttemptFile(ctx, rank_dir + "/select.json", {{"runs", mine}}));
    const std::string chosen = dir + "/select.json";
    if (ctx.attempt.rank != 0) return WaitForAttemptFile(ctx, chosen);

    std::vector<std::vector<EvalEpisode>> per_candidate(candidates.size());
    for (int r = 0; r < ctx.attempt.world; ++r) {
      const std::string f = dir + "/rank-" + std::to_string(r) + "/select.json";
      WLA3_ASSIGN_OR_RETURN(json j, WaitForAttemptFile(ctx, f));
      for (const json& run : j.value("runs", json::array())) {
        const size_t c = run.value("candidate", candidates.size());
        if (c >= candidates.size()) return Status::Corruption("eval: " + f + ": bad candidate");
        for (const EvalEpisode& e : EpisodesFromJson(run["episodes"]))
          per_candidate[c].push_back(e);
      }
    }
    json table = json::array();
    std::vector<double> macro;
    for (size_t c = 0; c < candidates.size(); ++c) {
      const EvalSummary s = SummariseEval(per_candidate[c]);
      macro.push_back(s.macro);
      table.push_back({{"checkpoint", candidates[c].checkpoint},
                       {"step", candidates[c].step >= 0 ? json(candidates[c].step) : json(nullptr)},
                       {"episodes", s.episodes},
                       {"successes", s.successes},
                       {"macro", s.macro}});
    }
    const size_t best = BestCandidate(macro);
    const double best_macro = macro[best];
    const int n = static_cast<int>(ctx.options.GetInt("select_episodes"));
    const uint64_t first = static_cast<uint64_t>(ctx.options.GetInt("select_seed"));
    json doc = {{"setting", "standard"},
                {"seeds", {first, first + static_cast<uint64_t>(n) - 1}},
                {"episodes_per_task", n},
                {"candidates", table},
                {"selected", candidates[best].checkpoint},
                {"selected_step", table[best]["step"]},
                {"selected_macro", best_macro}};
    ctx.reporter->Log("eval: selected " + candidates[best].checkpoint + " (" + Pct(best_macro) +
                      " % on validation seeds " + SeedRange(first, n) + ")");
    WLA3_RETURN_IF_ERROR(WriteAttemptFile(ctx, chosen, doc));
    doc["attempt"] = ctx.attempt.attempt_id;
    return doc;
  }

  static std::string SelectionMarkdown(const json& selection) {
    std::ostringstream m;
    const auto seeds = selection["seeds"];
    m << "\nCheckpoint selected on validation seeds " << seeds[0].get<uint64_t>() << "–"
      << seeds[1].get<uint64_t>() << " (" << selection["episodes_per_task"].get<int>()
      << " per task, standard setting; neither training nor evaluation seeds):\n\n"
      << "| step | validation success % | |\n| --- | --- | --- |\n";
    for (const json& c : selection["candidates"]) {
      const bool chosen = c["checkpoint"] == selection["selected"];
      m << "| " << (c["step"].is_null() ? std::string("final") : c["step"].dump()) << " | "
        << Pct(c["macro"].get<double>()) << " | " << (chosen ? "**selected**" : "") << " |\n";
    }
    return m.str();
  }
};

}  // namespace

std::unique_ptr<Stage> MakeEvalStage() { return std::make_unique<EvalStage>(); }

}  // namespace wla3::stages
