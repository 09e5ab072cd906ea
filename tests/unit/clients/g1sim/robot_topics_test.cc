#include "wla3/g1sim/robot_topics.h"

#include <gtest/gtest.h>

#include <random>

namespace wla3::g1sim {
namespace {

TEST(SceneId, RoundTripsAndRejectsGarbage) {
  const std::string id = SceneId(Task::kPencilCase, Setting::kIllumination, 42);
  EXPECT_EQ(id, "pencil_case/illumination/42");
  auto r = ParseSceneId(id);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->task, Task::kPencilCase);
  EXPECT_EQ(r->setting, Setting::kIllumination);
  EXPECT_EQ(r->seed, 42u);
  for (const char* bad :
       {"", "/", "//", "eraser", "eraser/standard", "eraser/standard/", "eraser/standard/-1",
        "eraser/standard/1x", "sponge/standard/1", "eraser/night/1", "eraser/standard/1/2",
        "eraser/standard/99999999999999999999"})
    EXPECT_FALSE(ParseSceneId(bad).ok()) << bad;
  std::mt19937 rng(3);
  for (int i = 0; i < 500; ++i) {
    std::string s(rng() % 40, ' ');
    for (char& c : s) c = static_cast<char>(rng() % 256);
    (void)ParseSceneId(s);  // must not throw or crash
  }
}

}  // namespace
}  // namespace wla3::g1sim
