#include <gtest/gtest.h>

#include "wla3/catalogue/embodiment.h"
#include "wla3/catalogue/tasks.h"
#include "wla3/g1sim/scene.h"
#include "wla3/g1sim/task.h"

namespace wla3::g1sim {
namespace {

TEST(Task, UnknownNamesListTheValidOnes) {
  auto t = ParseTask("sponge");
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("eraser, charger, pencil_case, stapler, book, trash"),
            std::string::npos);
  auto s = ParseSetting("dark");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("standard, spatial, illumination, background"),
            std::string::npos);
  auto f = ParseFamily("robot");
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find("g1, human, umi"), std::string::npos);
}

// Every enum value is named by the catalogue entry of its index, and every name parses
// back to it: the stages check their options against the same catalogue.
TEST(Task, EnumsAreNamedByTheCatalogue) {
  ASSERT_EQ(AllTasks().size(), static_cast<size_t>(catalogue::kNumTasks));
  for (size_t i = 0; i < AllTasks().size(); ++i) {
    EXPECT_EQ(TaskName(AllTasks()[i]), catalogue::kTaskNames[i]);
    EXPECT_EQ(*ParseTask(catalogue::kTaskNames[i]), AllTasks()[i]);
    EXPECT_EQ(InstructionPhrasings(AllTasks()[i]).size(),
              static_cast<size_t>(catalogue::kPhrasingsPerTask));
    EXPECT_EQ(InstructionPhrasings(AllTasks()[i])[0], catalogue::kTaskPhrasings[i][0]);
  }
  ASSERT_EQ(AllSettings().size(), static_cast<size_t>(catalogue::kNumSettings));
  for (size_t i = 0; i < AllSettings().size(); ++i)
    EXPECT_EQ(SettingName(AllSettings()[i]), catalogue::kSettingNames[i]);
  ASSERT_EQ(AllFamilies().size(), static_cast<size_t>(catalogue::kNumFamilies));
  for (size_t i = 0; i < AllFamilies().size(); ++i) {
    EXPECT_EQ(FamilyName(AllFamilies()[i]), catalogue::kFamilyNames[i]);
    EXPECT_EQ(EmbodimentProfile(AllFamilies()[i]), catalogue::kEmbodimentNames[i]);
  }
  EXPECT_EQ(EmbodimentProfile(Family::kG1), "agibot_g1");
  EXPECT_EQ(Instruction(Task::kBook, 0), InstructionPhrasings(Task::kBook)[0]);
}

TEST(Task, NamesParseLeniently) {
  EXPECT_EQ(*ParseTask("Pencil-Case"), Task::kPencilCase);
  EXPECT_EQ(ParseTaskList("all")->size(), 6u);
  EXPECT_EQ(ParseSettingList("standard,background")->size(), 2u);
  EXPECT_FALSE(ParseTaskList("eraser,nope").ok());
}

TEST(Scene, SameSeedSameSceneOtherSeedOtherScene) {
  const SceneSpec a = MakeScene(Task::kStapler, Setting::kStandard, Family::kG1, 11);
  const SceneSpec b = MakeScene(Task::kStapler, Setting::kStandard, Family::kG1, 11);
  const SceneSpec c = MakeScene(Task::kStapler, Setting::kStandard, Family::kG1, 12);
  EXPECT_EQ(BuildMjcf(a, {}), BuildMjcf(b, {}));
  EXPECT_NE(a.object_pos, c.object_pos);
}

TEST(Scene, ShiftedSettingsChangeWhatTheyClaim) {
  const auto std_scene = MakeScene(Task::kEraser, Setting::kStandard, Family::kG1, 3);
  const auto light = MakeScene(Task::kEraser, Setting::kIllumination, Family::kG1, 3);
  const auto bg = MakeScene(Task::kEraser, Setting::kBackground, Family::kG1, 3);
  EXPECT_NE(std_scene.light_diffuse, light.light_diffuse);
  EXPECT_NE(bg.cloth_mark, "none");  // unseen cloths always carry a pattern mark
  EXPECT_EQ(std_scene.cloth_mark, "none");
  int mirrored = 0;
  for (uint64_t s = 0; s < 20; ++s)
    mirrored += MakeScene(Task::kTrash, Setting::kSpatial, Family::kG1, s).mirrored;
  EXPECT_GT(mirrored, 0);
  EXPECT_LT(mirrored, 20);
}

}  // namespace
}  // namespace wla3::g1sim
