#include "wla3/stages/eval_summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <map>
#include <sstream>

#include "bar_chart.h"
#include "g1_catalogue.h"
#include "wla3/common/check.h"

namespace wla3::stages {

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

size_t BestCandidate(const std::vector<double>& macro) {
  WLA3_CHECK(!macro.empty()) << "BestCandidate of no candidates";
  size_t best = 0;
  for (size_t c = 1; c < macro.size(); ++c)
    if (macro[c] >= macro[best]) best = c;
  return best;
}

std::string Pct(double r) {
  if (r < 0) return "–";
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << 100.0 * r;
  return s.str();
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

}  // namespace wla3::stages
