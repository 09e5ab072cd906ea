#include "wla3/jobs/stage_schema.h"

#include <gtest/gtest.h>

namespace wla3::jobs {
namespace {

TEST(StageSchema, EveryOptionHasDefaultUnitRuleAndValidDefaults) {
  ASSERT_FALSE(AllStageSchemas().empty());
  for (const auto& s : AllStageSchemas()) {
    EXPECT_FALSE(s.description.empty()) << s.kind;
    EXPECT_FALSE(s.step_unit.empty()) << s.kind;
    EXPECT_LE(s.default_world_min, s.default_world_max) << s.kind;
    for (const auto& o : s.options) {
      EXPECT_FALSE(o.description.empty()) << s.kind << "." << o.name;
      EXPECT_FALSE(o.Rule().empty()) << s.kind << "." << o.name;
      for (const auto& preset : KnownPresets()) {
        Status st = o.Check(o.DefaultFor(preset));
        EXPECT_TRUE(st.ok()) << s.kind << "." << o.name << " default for " << preset << ": "
                             << st.ToString();
      }
      for (const auto& [preset, v] : o.preset_defaults) {
        bool known = false;
        for (const auto& p : KnownPresets()) known = known || p == preset;
        EXPECT_TRUE(known) << s.kind << "." << o.name << " names unknown preset " << preset;
      }
    }
  }
}

TEST(StageSchema, RuleTextAndRangeChecks) {
  const OptionSchema* o = FindStageSchema("doctor")->Find("gemm_n");
  ASSERT_NE(o, nullptr);
  EXPECT_EQ(o->Rule(), "16 <= gemm_n <= 4096");
  EXPECT_TRUE(o->Check(int64_t{16}).ok());
  EXPECT_EQ(o->Check(int64_t{15}).code(), Code::kOutOfRange);
  EXPECT_EQ(o->Check(int64_t{4097}).code(), Code::kOutOfRange);
  EXPECT_EQ(o->Check(std::string("x")).code(), Code::kInvalidArgument);
  EXPECT_EQ(FindStageSchema("nope"), nullptr);
}

TEST(StageOptions, JsonRoundTripChecksAgainstTheSchema) {
  const StageSchema& s = *FindStageSchema("doctor");
  StageOptions opts;
  for (const auto& o : s.options) opts.Set(o.name, o.DefaultFor("tiny"));
  auto back = StageOptions::FromJson(opts.ToJson(), s);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(*back, opts);
  // A value a peer sends must pass the rule again.
  std::string bad = opts.ToJson();
  bad.replace(bad.find("\"gemm_n\":256"), 12, "\"gemm_n\":99999");
  EXPECT_EQ(StageOptions::FromJson(bad, s).status().code(), Code::kOutOfRange);
  EXPECT_FALSE(StageOptions::FromJson("[1,2]", s).ok());
}

TEST(StageOptions, AnOptionTheStoredJobLacksTakesItsDefault) {
  // Options stored for a job before the worker's schema gained some of them.
  const StageSchema& s = *FindStageSchema("doctor");
  auto back = StageOptions::FromJson("{\"rounds\": 5}", s);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->GetInt("rounds"), 5);
  for (const auto& o : s.options) {
    ASSERT_TRUE(back->Has(o.name)) << o.name;
    if (o.name != "rounds") {
      EXPECT_EQ(back->values().at(o.name), o.default_value) << o.name;
    }
  }
  EXPECT_FALSE(StageOptions::FromJson("{\"rounds\": 5, \"roudns\": 1}", s).ok());
}

// Options read back from the store, or given to the bench runner, meet the schema's rules
// between options as a parsed spec does: crossed offsets are refused naming the stage.
TEST(StageOptions, FromJsonRefusesOptionsThatBreakARuleBetweenThem) {
  const StageSchema& w = *FindStageSchema("wlam");
  auto crossed = StageOptions::FromJson("{\"h_min\": 3, \"h_max\": 1}", w);
  ASSERT_FALSE(crossed.ok());
  EXPECT_EQ(crossed.status().code(), Code::kInvalidArgument);
  EXPECT_NE(crossed.status().message().find("stage wlam: h_max 1 is below h_min 3"),
            std::string::npos)
      << crossed.status().ToString();
  EXPECT_TRUE(StageOptions::FromJson("{\"h_min\": 2, \"h_max\": 2}", w).ok());
  const StageSchema& p = *FindStageSchema("probe");
  EXPECT_FALSE(StageOptions::FromJson("{\"split\": \"validation\", \"test_seed_mod\": 2}", p).ok());
  EXPECT_TRUE(StageOptions::FromJson("{\"split\": \"validation\", \"test_seed_mod\": 3}", p).ok());
}

}  // namespace
}  // namespace wla3::jobs
