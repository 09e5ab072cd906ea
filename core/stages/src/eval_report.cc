#include "eval_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "eval_runner.h"
#include "wla3/stages/metrics_log.h"

namespace wla3::stages {

using json = nlohmann::json;

namespace {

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

// report.md's table of the selection's candidates.
std::string SelectionMarkdown(const json& selection) {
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

// A summary's counts as report.json holds them, for the unseen seeds and for the fit.
json CountsJson(const EvalSummary& s) {
  return {{"episodes", s.episodes},
          {"successes", s.successes},
          {"grasped", s.grasped},
          {"failed_after_grasp", s.failed_after_grasp},
          {"never_held_median_reach_m", s.never_held_median_reach_m},
          {"macro", s.macro}};
}

json ReportJson(const EvalOptions& o, const std::string& checkpoint, const EvalSummary& s,
                const GatheredEpisodes& g) {
  json report = {{"policy", o.policy},
                 {"checkpoint", checkpoint},
                 {"flow_steps", o.flow_steps},
                 {"noise_scale", o.noise_scale},
                 {"rtc", o.rtc},
                 {"seeds", {o.seed, o.seed + static_cast<uint64_t>(o.episodes) - 1}},
                 {"episodes_per_cell", o.episodes}};
  report.update(CountsJson(s));
  // null when a service did not say.
  report["chunks_rejected"] = g.chunks_rejected >= 0 ? json(g.chunks_rejected) : json(nullptr);
  json per_task = json::object(), per_setting = json::object(), cells = json::object();
  for (size_t t = 0; t < s.tasks.size(); ++t) {
    per_task[s.tasks[t]] = s.task_rate[t];
    for (size_t k = 0; k < s.settings.size(); ++k)
      if (s.cell_rate[t][k] >= 0) cells[s.tasks[t] + "/" + s.settings[k]] = s.cell_rate[t][k];
  }
  for (size_t k = 0; k < s.settings.size(); ++k) per_setting[s.settings[k]] = s.setting_rate[k];
  report["per_task"] = per_task;
  report["per_setting"] = per_setting;
  report["cells"] = cells;
  return report;
}

json FitJson(const EvalOptions& o, const EvalSummary& f) {
  json fit_task = json::object();
  for (size_t t = 0; t < f.tasks.size(); ++t) fit_task[f.tasks[t]] = f.task_rate[t];
  json fit = {{"setting", "standard"},
              {"seeds", {o.fit_seed, o.fit_seed + static_cast<uint64_t>(o.fit_episodes) - 1}},
              {"episodes_per_cell", o.fit_episodes}};
  fit.update(CountsJson(f));
  fit["per_task"] = fit_task;
  return fit;
}

std::string FitMarkdown(const EvalOptions& o, const EvalSummary& f) {
  std::ostringstream fm;
  fm << "\nFit: success rate (%) on the training seeds " << SeedRange(o.fit_seed, o.fit_episodes)
     << " (" << o.fit_episodes << " per task, standard setting), beside the unseen seeds above:\n\n"
     << EvalMarkdown(f);
  return fm.str();
}

// The stage's result row: counts and rates in % rounded to one decimal.
json ResultRow(const EvalSummary& s, const json& report, const std::string& dir) {
  auto pct = [](double r) { return std::round(1000 * r) / 10; };
  json row = {{"rank", 0},
              {"episodes", s.episodes},
              {"successes", s.successes},
              {"macro_pct", pct(s.macro)}};
  for (size_t t = 0; t < s.tasks.size(); ++t) row[s.tasks[t] + "_pct"] = pct(s.task_rate[t]);
  for (size_t k = 0; k < s.settings.size(); ++k)
    row[s.settings[k] + "_pct"] = pct(s.setting_rate[k]);
  if (report.contains("fit")) row["fit_macro_pct"] = pct(report["fit"]["macro"].get<double>());
  if (report.contains("selection")) row["selected_step"] = report["selection"]["selected_step"];
  row["report"] = dir + "/report.md";
  return row;
}

}  // namespace

Expected<json> WriteEvalReport(StageContext& ctx, const EvalOptions& o,
                               const std::string& checkpoint, const GatheredEpisodes& g,
                               json selection) {
  const std::string dir = ctx.attempt.artifact_dir;
  std::vector<EvalEpisode> unseen, fit;
  for (const EvalEpisode& e : g.all) (e.fit ? fit : unseen).push_back(e);
  const EvalSummary s = SummariseEval(unseen);
  json report = ReportJson(o, checkpoint, s, g);
  if (!selection.is_null()) {
    selection.erase("attempt");
    report["selection"] = selection;
  }
  std::string fit_md;
  if (!fit.empty()) {
    const EvalSummary f = SummariseEval(fit);
    report["fit"] = FitJson(o, f);
    fit_md = FitMarkdown(o, f);
  }
  if (!o.takeover_steps.empty()) {
    int n = 0, ok = 0;
    for (const EvalEpisode& e : fit) n += e.takeovers, ok += e.takeover_successes;
    report["takeover"] = {
        {"dir", "takeover"}, {"steps", o.takeover_steps}, {"recordings", n}, {"successful", ok}};
    ctx.reporter->Log("eval: " + std::to_string(n) + " expert takeovers recorded in " + dir +
                      "/takeover (" + std::to_string(ok) + " reached the goal)");
  }
  report["episode_list"] = EpisodesJson(g.all);
  report["videos"] = VideoList(unseen, dir);
  const std::string md = EvalMarkdown(s);
  std::ostringstream legend;
  legend << "\nSuccess rate (%) of `" << o.policy << "` over " << o.episodes
         << " seeded episodes per cell (seeds " << SeedRange(o.seed, o.episodes)
         << "); macro = mean over tasks. report.png draws the table: a labelled bar per "
            "setting for each task and for the macro-average.\n";
  if (!selection.is_null()) legend << SelectionMarkdown(selection);
  WLA3_RETURN_IF_ERROR(WriteFileAtomic(dir + "/report.json", report.dump(1)));
  WLA3_RETURN_IF_ERROR(WriteFileAtomic(
      dir + "/report.md", md + legend.str() + fit_md + VideosMarkdown(report["videos"], s)));
  // The stage's metric history: one row per episode, the unseen seeds then the fit.
  if (Status h = WriteEpisodeHistory(dir + "/metrics.jsonl", unseen, fit); !h.ok())
    ctx.reporter->Log("eval: " + h.ToString() + "; no metric history is written");
  if (Status chart = WriteEvalChart(s, dir + "/report.png"); !chart.ok())
    ctx.reporter->Log("eval: report.png not drawn: " + chart.message());
  std::istringstream lines(md);
  for (std::string line; std::getline(lines, line);) ctx.reporter->Log(line);
  if (!fit_md.empty()) ctx.reporter->Log(fit_md);
  return ResultRow(s, report, dir);
}

}  // namespace wla3::stages
