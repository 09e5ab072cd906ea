#include "wla3/jobs/job_spec.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "wla3/testing/support.h"

namespace wla3::jobs {
namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(JobSpec, ParsesDoctorExampleWithDefaultsFilledIn) {
  std::string path = testing::RepoDir() + "/deploy/jobs/doctor.yaml";
  auto spec = LoadJobSpecFile(path);
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  EXPECT_EQ(spec->name, "doctor");
  EXPECT_EQ(spec->preset, "tiny");
  ASSERT_EQ(spec->pipeline.size(), 1u);
  const StageSpec& st = spec->pipeline[0];
  EXPECT_EQ(st.kind, "doctor");
  EXPECT_EQ(st.name, "doctor");
  EXPECT_EQ(st.world.min, 1);
  EXPECT_EQ(st.world.max, 2);
  EXPECT_EQ(st.options.GetInt("rounds"), 5);
  // Not in the file: the schema's default.
  EXPECT_EQ(st.options.GetInt("timeout_ms"), 5000);
  EXPECT_DOUBLE_EQ(st.options.GetFloat("min_gflops"), 0.0);
  // Every option of the schema is present.
  EXPECT_EQ(st.options.values().size(), FindStageSchema("doctor")->options.size());
}

TEST(JobSpec, PresetChoosesDefaults) {
  const char* kSpec = "version: 1\nname: p\npreset: paper\npipeline:\n  - stage: doctor\n";
  auto spec = ParseJobSpec(kSpec, "p.yaml");
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  EXPECT_EQ(spec->pipeline[0].options.GetInt("gemm_n"), 1024);
  auto tiny = ParseJobSpec("version: 1\nname: p\npipeline:\n  - stage: doctor\n", "p.yaml");
  ASSERT_TRUE(tiny.ok());
  EXPECT_EQ(tiny->pipeline[0].options.GetInt("gemm_n"), 256);
}

TEST(JobSpec, JobLevelDefaultsFlowIntoStages) {
  const char* kSpec =
      "version: 1\nname: j\nseed: 42\nmax_attempts: 5\ncheckpoint_interval: 7\n"
      "datasets:\n  demo: /data/demo\npipeline:\n  - stage: doctor\n    name: first\n"
      "  - stage: doctor\n    name: second\n    max_attempts: 1\n    world_size: 3\n";
  auto spec = ParseJobSpec(kSpec, "j.yaml");
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  EXPECT_EQ(spec->seed, 42u);
  EXPECT_EQ(spec->datasets.at("demo"), "/data/demo");
  EXPECT_EQ(spec->pipeline[0].max_attempts, 5);
  EXPECT_EQ(spec->pipeline[0].checkpoint_interval, 7);
  EXPECT_EQ(spec->pipeline[1].max_attempts, 1);
  EXPECT_EQ(spec->pipeline[1].world.min, 3);
  EXPECT_EQ(spec->pipeline[1].world.max, 3);
}

TEST(JobSpec, OversizedTextIsRefusedBeforeParsing) {
  std::string big(kMaxJobSpecBytes + 1, '#');
  auto spec = ParseJobSpec(big, "big.yaml");
  ASSERT_FALSE(spec.ok());
  EXPECT_EQ(spec.status().code(), Code::kOutOfRange);
  EXPECT_NE(spec.status().message().find("big.yaml"), std::string::npos);
}

TEST(JobSpec, MissingFileIsIoError) {
  auto spec = LoadJobSpecFile("/nonexistent/spec.yaml");
  ASSERT_FALSE(spec.ok());
  EXPECT_EQ(spec.status().code(), Code::kIoError);
}

// Every file in bad_specs/ starts with "# expect: <text>"; parsing it must fail with a
// message that names the file and contains <text> (location and rule).
TEST(JobSpec, BadSpecCorpusIsRefusedWithLocationAndRule) {
  std::string dir = testing::RepoDir() + "/tests/unit/core/jobs/bad_specs";
  int seen = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    ++seen;
    std::string text = Slurp(entry.path().string());
    std::string first = text.substr(0, text.find('\n'));
    const std::string kTag = "# expect: ";
    ASSERT_EQ(first.rfind(kTag, 0), 0u) << entry.path() << " lacks an '# expect:' line";
    std::string expect = first.substr(kTag.size());
    std::string name = entry.path().filename().string();
    auto spec = ParseJobSpec(text, name);
    ASSERT_FALSE(spec.ok()) << name << " was accepted";
    const std::string& msg = spec.status().message();
    EXPECT_EQ(msg.rfind(name, 0), 0u) << name << ": message does not start with the file: " << msg;
    EXPECT_NE(msg.find(expect), std::string::npos)
        << name << ":\n  expected: " << expect << "\n  got:      " << msg;
  }
  EXPECT_GE(seen, 20);
}

}  // namespace
}  // namespace wla3::jobs
