#include "wla3/jobs/spec_overrides.h"

#include <gtest/gtest.h>

#include "wla3/jobs/job_spec.h"

namespace wla3::jobs {
namespace {

constexpr char kSpec[] =
    "version: 1\n"
    "name: two\n"
    "seed: 1\n"
    "pipeline:\n"
    "  - stage: doctor\n"
    "  - stage: doctor\n"
    "    name: second\n"
    "    options: {rounds: 3}\n";

JobSpec Parsed(const std::vector<std::string>& overrides) {
  Expected<std::string> y = ApplySpecOverrides(kSpec, overrides);
  EXPECT_TRUE(y.ok()) << y.status().ToString();
  Expected<JobSpec> s = ParseJobSpec(y.ok() ? *y : "", "spec.yaml");
  EXPECT_TRUE(s.ok()) << s.status().ToString() << "\n" << (y.ok() ? *y : "");
  return s.ok() ? *s : JobSpec{};
}

TEST(SpecOverrides, SetTopLevelKeysStageKeysAndOptionsWithTheirTypes) {
  const JobSpec s = Parsed({"seed=7", "doctor.rounds=5", "second.rounds=9",
                            "1.world_size={min: 1, max: 2}", "0.max_attempts=1"});
  EXPECT_EQ(s.seed, 7u);
  ASSERT_EQ(s.pipeline.size(), 2u);
  EXPECT_EQ(s.pipeline[0].options.GetInt("rounds"), 5);  // a stage without options gets them
  EXPECT_EQ(s.pipeline[1].options.GetInt("rounds"), 9);
  EXPECT_EQ(s.pipeline[1].world.max, 2);
  EXPECT_EQ(s.pipeline[0].max_attempts, 1);
  // In order: the later override wins.
  EXPECT_EQ(Parsed({"second.rounds=4", "second.rounds=6"}).pipeline[1].options.GetInt("rounds"), 6);
  // None: the text as it was.
  EXPECT_EQ(*ApplySpecOverrides(kSpec, {}), kSpec);
}

TEST(SpecOverrides, RefusesWhatItCannotApplyAndLeavesTheRestToTheSpecChecks) {
  auto error = [](const std::string& o) {
    Expected<std::string> y = ApplySpecOverrides(kSpec, {o});
    return y.ok() ? std::string("ok") : y.status().message();
  };
  EXPECT_NE(error("rounds").find("expected KEY=VALUE or STAGE.KEY=VALUE"), std::string::npos);
  EXPECT_NE(error("=3").find("expected KEY=VALUE"), std::string::npos);
  EXPECT_NE(error("third.rounds=1").find("no stage 'third' (its stages: 0 doctor, 1 second)"),
            std::string::npos)
      << error("third.rounds=1");
  EXPECT_NE(error("5.rounds=1").find("no stage '5'"), std::string::npos);
  EXPECT_NE(error("second.rounds={unclosed").find("the value is not YAML"), std::string::npos);
  // Applied, then refused by the spec's own rules, naming the key.
  Expected<std::string> y = ApplySpecOverrides(kSpec, {"second.no_such_option=1"});
  ASSERT_TRUE(y.ok());
  Expected<JobSpec> s = ParseJobSpec(*y, "spec.yaml");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("no_such_option"), std::string::npos)
      << s.status().message();
}

}  // namespace
}  // namespace wla3::jobs
