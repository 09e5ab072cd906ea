#include "wla3/stages/metrics_log.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <vector>

#include "wla3/testing/recording_reporter.h"
#include "wla3/testing/support.h"

namespace wla3::stages {
namespace {

std::vector<nlohmann::json> Rows(const std::string& path) {
  std::vector<nlohmann::json> rows;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) rows.push_back(nlohmann::json::parse(line));
  return rows;
}

nlohmann::ordered_json Row(double loss) { return {{"loss", loss}, {"lr", 1e-3}}; }

TEST(MetricsLog, WritesEveryNthStepAndTheLastWithStepFirst) {
  testing::TempDir dir;
  const std::string path = dir.File("stage/metrics.jsonl");
  auto log = MetricsLog::Open(path, 0, 2);
  ASSERT_TRUE(log.ok()) << log.status().ToString();
  for (int64_t step = 1; step <= 5; ++step)
    ASSERT_TRUE(log->Append(step, Row(double(step)), step == 5).ok());
  ASSERT_TRUE(log->Append(6, Row(std::nan("")), false).ok());
  auto rows = Rows(path);
  ASSERT_EQ(4u, rows.size());
  EXPECT_EQ(2, rows[0]["step"]);
  EXPECT_EQ(4, rows[1]["step"]);
  EXPECT_EQ(5, rows[2]["step"]);  // the last step, although 5 % 2 != 0
  EXPECT_EQ(5.0, rows[2]["loss"]);
  EXPECT_TRUE(rows[3]["loss"].is_null());  // NaN is written as null
  std::ifstream in(path);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(0u, first.find("{\"step\":2,")) << first;
  EXPECT_FALSE(MetricsLog::Open(path, 0, 0).ok());
}

// A resumed attempt drops what the lost one wrote past the checkpoint it resumes from,
// and a line torn by the kill, so no step appears twice.
TEST(MetricsLog, AResumedAttemptKeepsOnlyTheRowsUpToItsResumeStep) {
  testing::TempDir dir;
  const std::string path = dir.File("metrics.jsonl");
  {
    auto log = MetricsLog::Open(path, 0, 1);
    ASSERT_TRUE(log.ok());
    for (int64_t step = 1; step <= 7; ++step) ASSERT_TRUE(log->Append(step, Row(1), false).ok());
  }
  std::ofstream(path, std::ios::app) << "{\"step\": 8, \"lo";  // killed mid-line
  auto log = MetricsLog::Open(path, 4, 1);
  ASSERT_TRUE(log.ok()) << log.status().ToString();
  EXPECT_EQ(4, log->rows_kept());
  for (int64_t step = 5; step <= 6; ++step) ASSERT_TRUE(log->Append(step, Row(2), step == 6).ok());
  auto rows = Rows(path);
  ASSERT_EQ(6u, rows.size());
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(int64_t(i + 1), rows[i]["step"]);
  EXPECT_EQ(2.0, rows[5]["loss"]);
}

// Passes every call on, and keeps each progress report that advances the step.
TEST(ProgressHistoryReporter, KeepsTheProgressReportsOfAStageWithoutAHistoryOfItsOwn) {
  testing::TempDir dir;
  const std::string path = dir.File("0-record/metrics.jsonl");
  auto log = MetricsLog::Open(path, 0, 1);
  ASSERT_TRUE(log.ok());
  testing::RecordingReporter inner;
  ProgressHistoryReporter history(&inner, std::move(*log));
  history.Progress(0, 3, {});
  history.Progress(1, 3, {{"episodes_per_s", 0.5}});
  history.Progress(1, 3, {{"episodes_per_s", 0.6}});  // the same step again: not kept
  history.Log("recorded eraser_standard_g1_0");
  history.Progress(3, 3, {{"episodes_per_s", std::nan("")}});
  EXPECT_EQ(inner.last_step, 3);
  EXPECT_EQ(inner.last_total, 3);
  ASSERT_EQ(inner.lines.size(), 1u);
  auto rows = Rows(path);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0]["step"], 0);
  EXPECT_EQ(rows[1]["step"], 1);
  EXPECT_EQ(rows[1]["episodes_per_s"], 0.5);
  EXPECT_EQ(rows[1]["total"], 3);
  EXPECT_GT(rows[1]["time_ms"].get<int64_t>(), 1'600'000'000'000);
  EXPECT_TRUE(rows[2]["episodes_per_s"].is_null());
}

TEST(MetricsLog, AnUnwritableFolderIsAnErrorNamingThePath) {
  auto log = MetricsLog::Open("/proc/wla3-no-such/metrics.jsonl", 0, 1);
  ASSERT_FALSE(log.ok());
  EXPECT_NE(log.status().message().find("/proc/wla3-no-such/metrics.jsonl"), std::string::npos)
      << log.status().ToString();
}

}  // namespace
}  // namespace wla3::stages
