#include "wla3/stages/eval_stage.h"

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "eval_options.h"
#include "eval_report.h"
#include "eval_runner.h"

namespace wla3::stages {

using json = nlohmann::json;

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

// The cells of this rank among `all` (cell i belongs to rank i % world).
template <typename T>
std::vector<T> MyShare(const StageContext& ctx, const std::vector<T>& all) {
  std::vector<T> mine;
  for (size_t n = 0; n < all.size(); ++n)
    if (static_cast<int>(n % static_cast<size_t>(ctx.attempt.world)) == ctx.attempt.rank)
      mine.push_back(all[n]);
  return mine;
}

// What this rank runs: the unseen-seed cells, then (fit_episodes > 0) one standard-setting
// cell per task on the training seeds (fit and generalisation measured by the same loop);
// and the selection cells (candidate, task) on the validation seeds. Both are shared
// round-robin among the ranks.
struct EvalPlan {
  std::vector<Candidate> candidates;
  std::vector<EvalCell> cells;
  std::vector<std::pair<size_t, EvalCell>> select_cells;
  EvalProgress progress;  // total: every episode of this rank
};

Expected<EvalPlan> PlanCells(const StageContext& ctx, const EvalOptions& o) {
  EvalPlan p;
  if (!o.select_from.empty()) {
    WLA3_ASSIGN_OR_RETURN(p.candidates, ListCandidates(o.select_from, o.checkpoint));
  }
  std::vector<EvalCell> all_cells;
  for (const std::string& task : o.tasks)
    for (const std::string& setting : o.settings)
      all_cells.push_back({task, setting, o.seed, o.episodes, false});
  if (o.fit_episodes > 0)
    for (const std::string& task : o.tasks)
      all_cells.push_back({task, "standard", o.fit_seed, o.fit_episodes, true});
  p.cells = MyShare(ctx, all_cells);
  std::vector<std::pair<size_t, EvalCell>> select_cells;
  for (size_t c = 0; c < p.candidates.size(); ++c)
    for (const std::string& task : o.tasks)
      select_cells.push_back({c, {task, "standard", o.select_seed, o.select_episodes, false}});
  p.select_cells = MyShare(ctx, select_cells);
  for (const EvalCell& c : p.cells) p.progress.total += c.episodes;
  for (const auto& [c, cell] : p.select_cells) p.progress.total += cell.episodes;
  return p;
}

// Rank 0: every rank's rank-<r>/episodes.json of this attempt (bounded waits).
Expected<GatheredEpisodes> GatherEpisodes(StageContext& ctx, const EvalOptions& o) {
  GatheredEpisodes g;
  int64_t rejected_total = 0;
  bool rejected_known = true;
  for (int r = 0; r < ctx.attempt.world; ++r) {
    const std::string f =
        ctx.attempt.artifact_dir + "/rank-" + std::to_string(r) + "/episodes.json";
    WLA3_ASSIGN_OR_RETURN(json j, WaitForAttemptFile(ctx, o, f));
    if (!j.contains("episodes") || !j["episodes"].is_array())
      return Status::Corruption("eval: " + f + " is not an episodes file");
    const int64_t rejected = j.value("chunks_rejected", int64_t{-1});
    if (rejected >= 0) {
      rejected_total += rejected;
    } else if (!j["episodes"].empty()) {
      rejected_known = false;
    }
    for (const EvalEpisode& e : EpisodesFromJson(j["episodes"])) g.all.push_back(e);
  }
  g.chunks_rejected = rejected_known ? rejected_total : -1;
  return g;
}

class EvalStage final : public Stage {
 public:
  // Options, then the plan, then this rank's share (selection first, then the
  // evaluation); rank 0 gathers every rank's episodes and writes the report.
  Expected<std::string> Run(StageContext& ctx) override {
    WLA3_ASSIGN_OR_RETURN(const EvalOptions o,
                          EvalOptions::FromStage(ctx.options, ctx.attempt.artifact_dir));
    WLA3_ASSIGN_OR_RETURN(const std::string rank_dir, ctx.RankDir());
    WLA3_ASSIGN_OR_RETURN(EvalPlan plan, PlanCells(ctx, o));
    EvalPolicy served{o.policy, o.checkpoint};
    json selection;
    if (!plan.candidates.empty()) {
      WLA3_ASSIGN_OR_RETURN(selection,
                            Select(ctx, o, plan.candidates, plan.select_cells, &plan.progress));
      served.checkpoint = selection["selected"].get<std::string>();
    }
    WLA3_ASSIGN_OR_RETURN(EvalRun run,
                          RunEvalCells(ctx, o, served, plan.cells, "", &plan.progress));
    WLA3_RETURN_IF_ERROR(WriteAttemptFile(
        ctx, rank_dir + "/episodes.json",
        {{"episodes", EpisodesJson(run.episodes)}, {"chunks_rejected", run.chunks_rejected}}));
    if (ctx.attempt.rank != 0) {
      const int ok =
          static_cast<int>(std::count_if(run.episodes.begin(), run.episodes.end(),
                                         [](const EvalEpisode& e) { return e.success; }));
      json r = {{"rank", ctx.attempt.rank}, {"episodes", run.episodes.size()}, {"successes", ok}};
      return r.dump();
    }
    WLA3_ASSIGN_OR_RETURN(const GatheredEpisodes gathered, GatherEpisodes(ctx, o));
    WLA3_ASSIGN_OR_RETURN(const json row,
                          WriteEvalReport(ctx, o, served.checkpoint, gathered, selection));
    return row.dump();
  }

 private:
  // Runs this rank's selection cells (one policy service per candidate), gathers every
  // rank's on rank 0, which picks the candidate with the highest macro success (the
  // later one on a tie: more training for the same result) and writes select.json; the
  // other ranks wait for that file. Returns its content.
  static Expected<json> Select(StageContext& ctx, const EvalOptions& o,
                               const std::vector<Candidate>& candidates,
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
                            RunEvalCells(ctx, o, {"gpm", candidates[c].checkpoint}, cells,
                                         "select-" + std::to_string(c) + "-", progress));
      mine.push_back({{"candidate", c}, {"episodes", EpisodesJson(run.episodes)}});
    }
    WLA3_RETURN_IF_ERROR(WriteAttemptFile(ctx, rank_dir + "/select.json", {{"runs", mine}}));
    const std::string chosen = dir + "/select.json";
    if (ctx.attempt.rank != 0) return WaitForAttemptFile(ctx, o, chosen);

    std::vector<std::vector<EvalEpisode>> per_candidate(candidates.size());
    for (int r = 0; r < ctx.attempt.world; ++r) {
      const std::string f = dir + "/rank-" + std::to_string(r) + "/select.json";
      WLA3_ASSIGN_OR_RETURN(json j, WaitForAttemptFile(ctx, o, f));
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
    const int n = o.select_episodes;
    const uint64_t first = o.select_seed;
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
};

}  // namespace

std::unique_ptr<Stage> MakeEvalStage() { return std::make_unique<EvalStage>(); }

}  // namespace wla3::stages
