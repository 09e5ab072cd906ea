// The record stage for real: its rank runs wla3-g1sim record children (MuJoCo physics and
// rendering), the episodes land in the stage's folder as HDF5 files that the data library
// reads back, a second attempt skips what the first finished, and a missing simulator
// fails the attempt with the child's exit status.
#include "wla3/stages/record_stage.h"
#include "wla3/stages/stage_registry.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>

#include "wla3/data/episode.h"
#include "wla3/jobs/stage_schema.h"
#include "wla3/testing/recording_reporter.h"
#include "wla3/testing/support.h"

namespace wla3::stages {
namespace {

struct RecordRun {
  Expected<std::string> row = Status::Internal("not run");
  testing::RecordingReporter reporter;
};

void RunRecord(const std::string& dir, const std::string& bin_dir, RecordRun* run,
               const std::function<void(jobs::StageOptions*)>& change = {}) {
  const jobs::StageSchema* schema = jobs::FindStageSchema("record");
  ASSERT_NE(schema, nullptr);
  jobs::StageOptions o;
  for (const jobs::OptionSchema& opt : schema->options) o.Set(opt.name, opt.DefaultFor("tiny"));
  o.Set("families", std::string("g1"));
  o.Set("tasks", std::string("eraser,trash"));
  o.Set("episodes", int64_t{1});
  o.Set("image_size", int64_t{16});
  o.Set("max_steps", int64_t{25});
  ::setenv("WLA3_BIN_DIR", bin_dir.c_str(), 1);  // where the worker finds wla3-g1sim
  if (change) change(&o);
  auto stage = StageRegistry::Builtin().Create("record");
  ASSERT_TRUE(stage.ok()) << stage.status().ToString();
  CancellationToken cancel;
  StageContext ctx;
  ctx.attempt.job_id = "job-record";
  ctx.attempt.attempt_id = "job-record.s0.a0";
  ctx.attempt.stage_kind = "record";
  ctx.attempt.artifact_dir = dir;
  ctx.options = o;
  ctx.reporter = &run->reporter;
  ctx.cancel = &cancel;
  run->row = (*stage)->Run(ctx);
}

TEST(RecordStage, RecordsReadableEpisodesAndResumesFinishedUnits) {
  testing::TempDir dir("record-stage");
  RecordRun first;
  RunRecord(dir.path(), testing::BinDir(), &first);
  ASSERT_TRUE(first.row.ok()) << first.row.status().ToString();
  const nlohmann::json r = nlohmann::json::parse(*first.row);
  EXPECT_EQ(r["episodes"], 2);
  EXPECT_EQ(r["units"], 2);
  EXPECT_EQ(first.reporter.last_step, 2);
  EXPECT_EQ(first.reporter.last_total, 2);
  for (const char* name : {"eraser_standard_g1_0.h5", "trash_standard_g1_0.h5"}) {
    auto ep = data::EpisodeReader::Open(dir.File(name));
    ASSERT_TRUE(ep.ok()) << name << ": " << ep.status().ToString();
    EXPECT_EQ(ep->attributes().family, "g1");
    EXPECT_EQ(ep->attributes().setting, "standard");
    EXPECT_EQ(ep->num_steps(), 25);  // max_steps bounds the scripted expert
    auto frame = ep->ReadImageFrame("head", 0);
    ASSERT_TRUE(frame.ok()) << frame.status().ToString();
    EXPECT_EQ(frame->dims, (std::vector<size_t>{16, 16, 3}));
  }
  // A later attempt of the same stage finds both units done and records nothing again.
  const auto written = std::filesystem::last_write_time(dir.File("eraser_standard_g1_0.h5"));
  RecordRun second;
  RunRecord(dir.path(), testing::BinDir(), &second);
  ASSERT_TRUE(second.row.ok()) << second.row.status().ToString();
  EXPECT_EQ(nlohmann::json::parse(*second.row)["episodes"], 0);
  EXPECT_EQ(second.reporter.last_step, 2);
  EXPECT_EQ(std::filesystem::last_write_time(dir.File("eraser_standard_g1_0.h5")), written);
  ASSERT_FALSE(second.reporter.lines.empty());
  EXPECT_NE(second.reporter.lines.back().find("2 already recorded"), std::string::npos)
      << second.reporter.lines.back();
}

// Many robot demonstrations beside few of the other families: family_episodes gives a
// family its own count, and 0 leaves it out.
TEST(RecordStage, FamilyEpisodesGivesEachFamilyItsOwnCount) {
  testing::TempDir dir("record-stage-families");
  RecordRun run;
  RunRecord(dir.path(), testing::BinDir(), &run, [](jobs::StageOptions* o) {
    o->Set("families", std::string("g1,human,umi"));
    o->Set("tasks", std::string("eraser"));
    o->Set("family_episodes", std::string("g1=2,umi=0"));
  });
  ASSERT_TRUE(run.row.ok()) << run.row.status().ToString();
  EXPECT_EQ(nlohmann::json::parse(*run.row)["episodes"], 3);  // g1 2, human `episodes` 1
  EXPECT_EQ(run.reporter.last_total, 3);
  for (const char* name :
       {"eraser_standard_g1_0.h5", "eraser_standard_g1_1.h5", "eraser_standard_human_0.h5"})
    EXPECT_TRUE(data::EpisodeReader::Open(dir.File(name)).ok()) << name;
  EXPECT_FALSE(std::filesystem::exists(dir.File("eraser_standard_umi_0.h5")));
  RecordRun bad;
  RunRecord(dir.path(), testing::BinDir(), &bad,
            [](jobs::StageOptions* o) { o->Set("family_episodes", std::string("robot=2")); });
  ASSERT_FALSE(bad.row.ok());
  EXPECT_NE(bad.row.status().message().find("family_episodes: 'robot=2'"), std::string::npos)
      << bad.row.status().ToString();
}

// Partial recordings come after a unit's whole episodes, on the next seeds, marked
// partial; a later attempt skips them like whole ones, and partial_steps over max_steps
// is refused before anything runs.
TEST(RecordStage, PartialEpisodesTakeTheSeedsAfterTheWholeOnesAndAreMarked) {
  testing::TempDir dir("record-stage-partial");
  auto partial = [](jobs::StageOptions* o) {
    o->Set("tasks", std::string("eraser"));
    o->Set("family_episodes", std::string("g1=1"));
    o->Set("partial_episodes", std::string("g1=2"));
    o->Set("partial_steps", int64_t{10});
  };
  RecordRun run;
  RunRecord(dir.path(), testing::BinDir(), &run, partial);
  ASSERT_TRUE(run.row.ok()) << run.row.status().ToString();
  const nlohmann::json r = nlohmann::json::parse(*run.row);
  EXPECT_EQ(r["episodes"], 3);
  EXPECT_EQ(r["partial_episodes"], 2);
  EXPECT_EQ(r["expert_failures"], 1);  // the whole episode, cut by max_steps 25
  EXPECT_EQ(run.reporter.last_total, 3);
  auto whole = data::EpisodeReader::Open(dir.File("eraser_standard_g1_0.h5"));
  ASSERT_TRUE(whole.ok()) << whole.status().ToString();
  EXPECT_FALSE(whole->attributes().partial);
  EXPECT_EQ(whole->num_steps(), 25);
  for (int seed : {1, 2}) {
    const std::string name = "eraser_standard_g1_" + std::to_string(seed) + ".h5";
    auto ep = data::EpisodeReader::Open(dir.File(name));
    ASSERT_TRUE(ep.ok()) << name << ": " << ep.status().ToString();
    EXPECT_TRUE(ep->attributes().partial) << name;
    EXPECT_EQ(ep->attributes().seed, seed);
    EXPECT_EQ(ep->num_steps(), 10) << name;
  }
  EXPECT_FALSE(std::filesystem::exists(dir.File("eraser_standard_g1_3.h5")));
  RecordRun again;
  RunRecord(dir.path(), testing::BinDir(), &again, partial);
  ASSERT_TRUE(again.row.ok()) << again.row.status().ToString();
  EXPECT_EQ(nlohmann::json::parse(*again.row)["episodes"], 0);
  RecordRun bad;
  RunRecord(dir.path(), testing::BinDir(), &bad, [&](jobs::StageOptions* o) {
    partial(o);
    o->Set("partial_steps", int64_t{26});
  });
  ASSERT_FALSE(bad.row.ok());
  EXPECT_NE(bad.row.status().message().find("partial_steps (26) exceeds max_steps (25)"),
            std::string::npos)
      << bad.row.status().ToString();
}

TEST(RecordStage, AMissingSimulatorFailsTheAttemptWithTheExitStatus) {
  testing::TempDir dir("record-stage-nobin");
  RecordRun run;
  RunRecord(dir.path(), dir.File("no-such-bin"), &run);
  ASSERT_FALSE(run.row.ok());
  EXPECT_NE(run.row.status().message().find("exited with 127"), std::string::npos)
      << run.row.status().ToString();
  EXPECT_NE(run.row.status().message().find("g1-eraser-standard"), std::string::npos);
}

}  // namespace
}  // namespace wla3::stages
