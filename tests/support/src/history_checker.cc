#include "wla3/testing/history_checker.h"

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>

#include "wla3/common/clock.h"

namespace wla3::testing {
namespace {

using coordinator::AttemptRecord;
using coordinator::kJobSucceeded;

std::string StageName(const JobHistory& h, int index) {
  for (const auto& s : h.stages)
    if (s.index == index) return h.job.id + " stage " + std::to_string(index) + " (" + s.name + ")";
  return h.job.id + " stage " + std::to_string(index);
}

void CheckCommits(const JobHistory& h, std::vector<std::string>* out) {
  std::map<int, std::vector<std::string>> succeeded;  // stage -> succeeded attempt ids
  for (const AttemptRecord& a : h.attempts)
    if (a.state == kJobSucceeded) succeeded[a.stage_index].push_back(a.id);
  for (const auto& [stage, ids] : succeeded) {
    if (ids.size() > 1) {
      std::string list;
      for (const auto& id : ids) list += (list.empty() ? "" : ", ") + id;
      out->push_back(StageName(h, stage) + " committed " + std::to_string(ids.size()) +
                     " times: " + list);
    }
  }
  for (const auto& s : h.stages) {
    if (s.state == kJobSucceeded && !succeeded.count(s.index))
      out->push_back(StageName(h, s.index) + " is succeeded without a succeeded attempt");
    if (h.job.state == kJobSucceeded && s.state != kJobSucceeded)
      out->push_back(h.job.id + " is succeeded but " + StageName(h, s.index) + " is " + s.state);
  }
}

void CheckGenerations(const JobHistory& h, int64_t now, std::vector<std::string>* out) {
  std::map<int, std::vector<const AttemptRecord*>> by_stage;
  for (const AttemptRecord& a : h.attempts) by_stage[a.stage_index].push_back(&a);
  for (auto& [stage, list] : by_stage) {
    std::map<uint32_t, std::string> generation;
    for (const AttemptRecord* a : list) {
      auto [it, fresh] = generation.emplace(a->generation, a->id);
      if (!fresh) {
        out->push_back(StageName(h, stage) + ": attempts " + it->second + " and " + a->id +
                       " share generation " + std::to_string(a->generation));
      }
    }
    std::sort(list.begin(), list.end(), [](const AttemptRecord* x, const AttemptRecord* y) {
      return x->started_ms < y->started_ms;
    });
    for (size_t i = 1; i < list.size(); ++i) {
      const AttemptRecord* prev = list[i - 1];
      const int64_t prev_end = prev->ended_ms > 0 ? prev->ended_ms : now;
      if (list[i]->started_ms < prev_end) {
        out->push_back(StageName(h, stage) + ": attempt " + list[i]->id + " started at " +
                       std::to_string(list[i]->started_ms) + " while " + prev->id +
                       " was live (until " +
                       (prev->ended_ms > 0 ? std::to_string(prev->ended_ms) : "now") + ")");
      }
    }
  }
}

void CheckReplicas(const JobHistory& h, std::vector<std::string>* out) {
  for (const AttemptRecord& a : h.attempts) {
    if (a.state != kJobSucceeded || a.ranks.size() < 2) continue;
    std::string first;
    int first_rank = -1;
    for (const auto& rk : a.ranks) {
      nlohmann::json r = nlohmann::json::parse(rk.result_json, nullptr, false);
      if (!r.is_object() || !r.contains("param_hash") || !r["param_hash"].is_string()) continue;
      const std::string hash = r["param_hash"];
      if (first_rank < 0) {
        first = hash;
        first_rank = rk.rank;
      } else if (hash != first) {
        out->push_back("attempt " + a.id + ": rank " + std::to_string(rk.rank) + " ended with " +
                       "param_hash " + hash + ", rank " + std::to_string(first_rank) + " with " +
                       first);
      }
    }
  }
}

}  // namespace

Expected<History> ReadHistory(coordinator::JobStore& store) {
  WLA3_ASSIGN_OR_RETURN(auto jobs, store.ListJobs(0, /*active_only=*/false));
  std::sort(jobs.begin(), jobs.end(), [](const auto& a, const auto& b) { return a.seq < b.seq; });
  History h;
  for (auto& job : jobs) {
    JobHistory j;
    WLA3_ASSIGN_OR_RETURN(j.stages, store.GetStages(job.id));
    WLA3_ASSIGN_OR_RETURN(j.attempts, store.AttemptsOf(job.id));
    WLA3_ASSIGN_OR_RETURN(j.events, store.EventsOf(job.id, 0, 0));
    j.job = std::move(job);
    h.jobs.push_back(std::move(j));
  }
  return h;
}

Expected<History> ReadHistory(const std::string& db_path) {
  WLA3_ASSIGN_OR_RETURN(auto store, coordinator::JobStore::Open(db_path));
  return ReadHistory(*store);
}

std::vector<std::string> CheckHistory(const History& history, const HistoryRules& rules) {
  std::vector<std::string> out;
  std::set<std::string> present;
  for (const auto& j : history.jobs) present.insert(j.job.id);
  for (const auto& id : rules.accepted_jobs)
    if (!present.count(id)) out.push_back(id + " was accepted but is not in the store");
  const int64_t now = WallMillis();
  for (const auto& j : history.jobs) {
    if (rules.require_terminal && !coordinator::IsTerminalJobState(j.job.state))
      out.push_back(j.job.id + " has not ended: " + j.job.state + " (" + j.job.message + ")");
    if (rules.job_bound_ms > 0) {
      const int64_t end = j.job.ended_ms > 0 ? j.job.ended_ms : now;
      if (end - j.job.created_ms > rules.job_bound_ms)
        out.push_back(j.job.id + " took " + std::to_string(end - j.job.created_ms) +
                      " ms, more than its bound of " + std::to_string(rules.job_bound_ms));
    }
    CheckCommits(j, &out);
    CheckGenerations(j, now, &out);
    CheckReplicas(j, &out);
  }
  return out;
}

}  // namespace wla3::testing
