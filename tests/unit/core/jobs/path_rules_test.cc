// Confined path options (core/jobs/path_rules.h): the hostile corpus refused at submit
// with its location and rule, and the worker's check following symlinks.
#include "wla3/jobs/path_rules.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "wla3/jobs/job_spec.h"
#include "wla3/testing/support.h"

namespace wla3::jobs {
namespace {

namespace fs = std::filesystem;

std::string Spec(const std::string& key, const std::string& value) {
  return "version: 1\nname: hostile\npipeline:\n  - stage: wlam\n    options:\n      " + key +
         ": " + value + "\n";
}

class PathRules : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(root_.File("data/episodes"));
    roots_.data_roots = {root_.File("data")};
    // A link inside the data root that leads out of it.
    fs::create_directory_symlink("/etc", root_.File("data/out"));
  }
  testing::TempDir root_{"wla3-roots"};
  PathRoots roots_;
};

TEST_F(PathRules, TheHostileCorpusIsRefusedAtSubmitWithItsLocationAndRule) {
  const struct {
    std::string key, value, rule;
  } corpus[] = {
      {"data", "../../etc/passwd", "leaves the job's artifact folder"},
      {"data", "../../../../../../etc", "leaves the job's artifact folder"},
      {"data", "/etc/passwd", "is outside the data roots"},
      {"data", "/proc/self/cwd", "is outside the data roots"},
      {"data", root_.File("data/out/passwd"), "(/etc/passwd) is outside the data roots"},
      {"data", root_.File("data") + "/../elsewhere", "is outside the data roots"},
      {"data", "../0-record," + std::string("/etc"), "is outside the data roots"},
      {"bin_dir", "/tmp/evil", "not a job option"},
  };
  for (const auto& c : corpus) {
    auto spec = ParseJobSpec(Spec(c.key, c.value), "hostile.yaml", &roots_);
    ASSERT_FALSE(spec.ok()) << c.key << ": " << c.value;
    EXPECT_NE(spec.status().message().find("hostile.yaml:6:"), std::string::npos)
        << spec.status().message();
    EXPECT_NE(spec.status().message().find(c.rule), std::string::npos)
        << c.value << " -> " << spec.status().message();
  }
}

TEST_F(PathRules, PathsInsideTheJobOrADataRootAreAccepted) {
  for (const std::string& ok : {std::string("episodes"), std::string("../0-record"),
                                std::string("../0-record,../6-eval/takeover"),
                                root_.File("data/episodes"), root_.File("data/not-yet")}) {
    auto spec = ParseJobSpec(Spec("data", ok), "ok.yaml", &roots_);
    EXPECT_TRUE(spec.ok()) << ok << ": " << spec.status().ToString();
  }
  // Offline (no roots), absolute paths are left to the coordinator; escapes are not.
  EXPECT_TRUE(ParseJobSpec(Spec("data", "/anywhere"), "ok.yaml").ok());
  EXPECT_FALSE(ParseJobSpec(Spec("data", "../../x"), "bad.yaml").ok());
  // Without a data root every absolute path is refused, and the message says how to
  // allow one.
  const PathRoots no_roots;
  auto none = ParseJobSpec(Spec("data", root_.File("data/episodes")), "x.yaml", &no_roots);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("--data-root"), std::string::npos);
}

TEST_F(PathRules, TheWorkersCheckFollowsSymlinksOutOfTheJob) {
  const std::string job = root_.File("artifacts/job-1");
  fs::create_directories(job + "/0-record/episodes");
  fs::create_directory_symlink("/etc", job + "/0-record/link");
  EXPECT_TRUE(CheckResolvedPath(job + "/0-record/episodes", job, roots_).ok());
  EXPECT_TRUE(CheckResolvedPath(job + "/1-wlam/not-yet-written", job, roots_).ok());
  const Status s = CheckResolvedPath(job + "/0-record/link/passwd", job, roots_);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("leads to /etc/passwd"), std::string::npos) << s.message();
  EXPECT_FALSE(CheckResolvedPath(root_.File("data/out/passwd"), job, roots_).ok());
  EXPECT_TRUE(CheckResolvedPath(root_.File("data/episodes"), job, roots_).ok());
}

}  // namespace
}  // namespace wla3::jobs
