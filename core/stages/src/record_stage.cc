#include "wla3/stages/record_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "child_process.h"
#include "family_values.h"
#include "g1_catalogue.h"

namespace wla3::stages {
namespace {

using json = nlohmann::json;

Status CheckNames(const std::vector<std::string>& got, const std::vector<std::string>& known,
                  const std::string& what) {
  if (got.empty()) return Status::InvalidArgument("record: the " + what + " list is empty");
  for (const auto& g : got)
    if (std::find(known.begin(), known.end(), g) == known.end()) {
      std::string all;
      for (const auto& k : known) all += (all.empty() ? "" : ", ") + k;
      return Status::InvalidArgument("record: unknown " + what + " '" + g + "' (known: " + all +
                                     ")");
    }
  return Status::Ok();
}

// Lines "episode PATH task T ... success B steps N" (one per recorded episode) and
// "episode PATH error ..." in a wla3-g1sim record log.
struct LogCounts {
  int episodes = 0, expert_failures = 0, errors = 0;
};
LogCounts CountEpisodes(const std::string& log) {
  LogCounts c;
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("episode ", 0) != 0) continue;
    if (line.find(" error ") != std::string::npos) {
      ++c.errors;
      continue;
    }
    ++c.episodes;
    if (line.find(" success 0") != std::string::npos &&
        line.find(" partial 1") == std::string::npos)
      ++c.expert_failures;
  }
  return c;
}

// One wla3-g1sim record run: a unit's whole episodes, or its partial ones.
struct Batch {
  RecordUnit unit;
  std::string name;  // the unit's name, "-partial" for partial recordings; names its marker
  int episodes = 0;
  int64_t first_seed = 0;
  int64_t partial_steps = 0;  // 0: whole episodes
};

class RecordStage final : public Stage {
 public:
  Expected<std::string> Run(StageContext& ctx) override {
    const jobs::StageOptions& so = ctx.options;
    const std::string dir = ctx.attempt.artifact_dir;
    WLA3_ASSIGN_OR_RETURN(
        const std::vector<RecordUnit> units,
        RecordUnitsForRank(so.GetString("families"), so.GetString("tasks"),
                           so.GetString("settings"), ctx.attempt.rank, ctx.attempt.world));
    WLA3_ASSIGN_OR_RETURN(const FamilyValues whole_counts,
                          ParseFamilyValues(so.GetString("family_episodes"), "family_episodes"));
    WLA3_ASSIGN_OR_RETURN(const FamilyValues partial_counts,
                          ParseFamilyValues(so.GetString("partial_episodes"), "partial_episodes"));
    auto family_count = [](const FamilyValues& counts, const RecordUnit& unit,
                           int64_t unnamed) -> int {
      const size_t f = static_cast<size_t>(
          std::find(kAllFamilies.begin(), kAllFamilies.end(), unit.family) - kAllFamilies.begin());
      const std::optional<double>& n = counts[f];
      return n ? static_cast<int>(std::lround(*n)) : static_cast<int>(unnamed);
    };
    // A unit's whole episodes take seeds seed .. seed + whole - 1 and its partial ones the
    // seeds after them, so that no scene is recorded twice.
    std::vector<Batch> batches;
    for (const RecordUnit& unit : units) {
      const int whole = family_count(whole_counts, unit, so.GetInt("episodes"));
      const int prefixes = family_count(partial_counts, unit, 0);
      if (whole > 0) batches.push_back({unit, unit.Name(), whole, so.GetInt("seed"), 0});
      if (prefixes > 0)
        batches.push_back({unit, unit.Name() + "-partial", prefixes, so.GetInt("seed") + whole,
                           so.GetInt("partial_steps")});
    }
    const bool any_partial = std::any_of(batches.begin(), batches.end(),
                                         [](const Batch& b) { return b.partial_steps > 0; });
    if (any_partial && so.GetInt("partial_steps") > so.GetInt("max_steps"))
      return Status::InvalidArgument(
          "record: partial_steps (" + std::to_string(so.GetInt("partial_steps")) +
          ") exceeds max_steps (" + std::to_string(so.GetInt("max_steps")) + ")");
    int64_t total = 0;
    for (const Batch& b : batches) total += b.episodes;
    const std::string bin = BinDir();
    WLA3_ASSIGN_OR_RETURN(const std::string rank_dir, ctx.RankDir());
    const std::string done_dir = dir + "/.recorded";
    std::error_code ec;
    std::filesystem::create_directories(done_dir, ec);
    if (ec) return Status::IoError("record: cannot create " + done_dir + ": " + ec.message());

    const auto started = std::chrono::steady_clock::now();
    auto seconds = [&] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    };
    int64_t finished = 0;  // episodes of this rank done, skipped batches included
    int recorded = 0, partial = 0, expert_failures = 0, skipped_batches = 0;
    for (const Batch& b : batches) {
      const RecordUnit& unit = b.unit;
      const int episodes = b.episodes;
      const std::string marker = done_dir + "/" + b.name + ".done";
      if (std::filesystem::exists(marker)) {
        finished += episodes;
        ++skipped_batches;
        ctx.reporter->Progress(finished, total, {});
        continue;
      }
      const std::string log = rank_dir + "/record-" + b.name + ".log";
      std::filesystem::remove(log, ec);
      WLA3_ASSIGN_OR_RETURN(auto child, Child::Spawn(bin + "/wla3-g1sim",
                                                     {"record",
                                                      "--family",
                                                      unit.family,
                                                      "--task",
                                                      unit.task,
                                                      "--setting",
                                                      unit.setting,
                                                      "--episodes",
                                                      std::to_string(episodes),
                                                      "--seed",
                                                      std::to_string(b.first_seed),
                                                      "--size",
                                                      std::to_string(so.GetInt("image_size")),
                                                      "--max-steps",
                                                      std::to_string(so.GetInt("max_steps")),
                                                      "--partial-steps",
                                                      std::to_string(b.partial_steps),
                                                      "--jobs",
                                                      "1",
                                                      "--out",
                                                      dir},
                                                     log));
      const auto bound_ms = static_cast<int64_t>(so.GetFloat("episode_timeout_s") * 1000.0) *
                            static_cast<int64_t>(episodes);
      const Deadline deadline = Deadline::InMillis(bound_ms);
      LogCounts counts;
      while (!child->Poll()) {
        if (deadline.Expired())
          return Status::Timeout("record: " + b.name + " did not finish within " +
                                 std::to_string(bound_ms / 1000) + " s (episode_timeout_s x " +
                                 std::to_string(episodes) + " episodes); log " + log + ":\n" +
                                 child->Tail());
        if (!ctx.cancel->SleepFor(std::chrono::milliseconds(200)))
          return Status::Cancelled("record: cancelled while recording " + b.name);
        counts = CountEpisodes(child->Output());
        ctx.reporter->Progress(finished + counts.episodes, total,
                               {{"episodes_per_s", (recorded + counts.episodes) / seconds()}});
      }
      counts = CountEpisodes(child->Output());
      if (*child->Poll() != 0 || counts.errors > 0 || counts.episodes != episodes)
        return Status::Internal(
            "record: wla3-g1sim record for " + b.name + " exited with " +
            std::to_string(*child->Poll()) + " after " + std::to_string(counts.episodes) + " of " +
            std::to_string(episodes) + " episodes; log " + log + ":\n" + child->Tail());
      WLA3_RETURN_IF_ERROR(WriteFileAtomic(marker, std::to_string(counts.episodes) + "\n"));
      finished += episodes;
      recorded += counts.episodes;
      if (b.partial_steps > 0) partial += counts.episodes;
      expert_failures += counts.expert_failures;
      ctx.reporter->Progress(finished, total, {{"episodes_per_s", recorded / seconds()}});
    }
    ctx.reporter->Log("record rank " + std::to_string(ctx.attempt.rank) + ": " +
                      std::to_string(recorded) + " episodes in " + std::to_string(batches.size()) +
                      " batches (" + std::to_string(skipped_batches) +
                      " already recorded by an earlier attempt) into " + dir);
    json row = {{"episodes", recorded},
                {"partial_episodes", partial},
                {"units", static_cast<int>(units.size())},
                {"expert_failures", expert_failures},
                {"seconds", std::round(seconds() * 10) / 10}};
    return row.dump();
  }
};

}  // namespace

Expected<std::vector<RecordUnit>> RecordUnitsForRank(const std::string& families,
                                                     const std::string& tasks,
                                                     const std::string& settings, int rank,
                                                     int world) {
  const auto f = SplitList(families, kAllFamilies);
  const auto t = SplitList(tasks, kAllTasks);
  const auto s = SplitList(settings, kAllSettings);
  WLA3_RETURN_IF_ERROR(CheckNames(f, kAllFamilies, "family"));
  WLA3_RETURN_IF_ERROR(CheckNames(t, kAllTasks, "task"));
  WLA3_RETURN_IF_ERROR(CheckNames(s, kAllSettings, "setting"));
  if (world < 1 || rank < 0 || rank >= world)
    return Status::InvalidArgument("record: rank " + std::to_string(rank) + " of world " +
                                   std::to_string(world));
  std::vector<RecordUnit> mine;
  size_t i = 0;
  for (const auto& family : f)
    for (const auto& task : t)
      for (const auto& setting : s)
        if (static_cast<int>(i++ % static_cast<size_t>(world)) == rank)
          mine.push_back({family, task, setting});
  return mine;
}

std::unique_ptr<Stage> MakeRecordStage() { return std::make_unique<RecordStage>(); }

}  // namespace wla3::stages
