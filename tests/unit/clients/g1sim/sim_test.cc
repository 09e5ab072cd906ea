#include <gtest/gtest.h>

#include <cmath>

#include "wla3/g1sim/expert.h"
#include "wla3/g1sim/recorder.h"
#include "wla3/g1sim/renderer.h"
#include "wla3/g1sim/sim.h"

namespace wla3::g1sim {
namespace {

TEST(Sim, ObjectRestsWhileTheRobotHoldsHome) {
  auto sim = Sim::Create(MakeScene(Task::kCharger, Setting::kStandard, Family::kG1, 1), {});
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  const Vec3 p0 = (*sim)->ObjectPos();
  for (int i = 0; i < 60; ++i) (*sim)->Step((*sim)->HomeAction());
  const Vec3 p1 = (*sim)->ObjectPos();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(p0[i], p1[i], 2e-3);
  EXPECT_FALSE((*sim)->TaskSuccess());
}

// The compiled model's joint ranges are the catalogue's, which the policy service checks
// chunks against (services/src/embodiment.cc): the simulator's arms are built from it.
TEST(Sim, LimitsAreTheCataloguesJointRangesAndGripperWidth) {
  auto sim = Sim::Create(MakeScene(Task::kEraser, Setting::kStandard, Family::kG1, 0), {});
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  for (int arm = 0; arm < 2; ++arm)
    for (int j = 0; j < kArmJoints; ++j) {
      EXPECT_DOUBLE_EQ((*sim)->Low()[arm * kArmJoints + j], catalogue::kG1ArmJointRange[j].low);
      EXPECT_DOUBLE_EQ((*sim)->High()[arm * kArmJoints + j], catalogue::kG1ArmJointRange[j].high);
    }
  for (int g = 14; g < 16; ++g) {
    EXPECT_DOUBLE_EQ((*sim)->Low()[g], 0.0);
    EXPECT_DOUBLE_EQ((*sim)->High()[g], catalogue::kG1GripperMaxWidth);
  }
}

TEST(Sim, ClosingAnEmptyHandNeverWelds) {
  auto sim = Sim::Create(MakeScene(Task::kEraser, Setting::kStandard, Family::kG1, 2), {});
  ASSERT_TRUE(sim.ok());
  NativeVector a = (*sim)->HomeAction();
  a[14] = a[15] = 0;  // close both grippers in the air
  for (int i = 0; i < 30; ++i) (*sim)->Step(a);
  EXPECT_FALSE((*sim)->Grasped(Arm::kLeft));
  EXPECT_FALSE((*sim)->Grasped(Arm::kRight));
  EXPECT_LT((*sim)->State()[14], 0.005);  // fingers really closed
}

TEST(Sim, NanActionsAreIgnoredNotPropagated) {
  auto sim = Sim::Create(MakeScene(Task::kEraser, Setting::kStandard, Family::kG1, 2), {});
  ASSERT_TRUE(sim.ok());
  NativeVector a = (*sim)->HomeAction();
  a[3] = std::nan("");
  (*sim)->Step(a);
  for (double v : (*sim)->State()) EXPECT_TRUE(std::isfinite(v));
}

// A copy continues exactly as the original does under the same actions, grasp weld
// included; a copy of another scene is refused.
TEST(Sim, CopyStateFromContinuesIdentically) {
  const SceneSpec scene = MakeScene(Task::kEraser, Setting::kStandard, Family::kG1, 4);
  auto a = Sim::Create(scene, {});
  auto b = Sim::Create(scene, {});
  ASSERT_TRUE(a.ok() && b.ok());
  auto expert = Expert::Plan(**a, {.seed = 4});
  ASSERT_TRUE(expert.ok()) << expert.status().ToString();
  int t = 0;
  while (!(*a)->Grasped((*a)->scene().arm) && t < (*expert)->size())
    (*a)->Step((*expert)->At(t++).action);
  ASSERT_TRUE((*a)->Grasped((*a)->scene().arm)) << "the plan never grasped";
  for (int k = 0; k < 5; ++k) (*b)->Step((*b)->HomeAction());  // another state to overwrite
  ASSERT_TRUE((*b)->CopyStateFrom(**a).ok());
  EXPECT_EQ((*b)->step(), (*a)->step());
  EXPECT_TRUE((*b)->Grasped((*a)->scene().arm));
  for (int k = 0; k < 40; ++k, ++t) {
    (*a)->Step((*expert)->At(t).action);
    (*b)->Step((*expert)->At(t).action);
  }
  EXPECT_EQ((*a)->State(), (*b)->State());
  EXPECT_EQ((*a)->ObjectPos(), (*b)->ObjectPos());
  EXPECT_EQ((*a)->Grasped((*a)->scene().arm), (*b)->Grasped((*a)->scene().arm));

  auto other = Sim::Create(MakeScene(Task::kEraser, Setting::kStandard, Family::kG1, 5), {});
  ASSERT_TRUE(other.ok());
  const Status refused = (*other)->CopyStateFrom(**a);
  EXPECT_EQ(refused.code(), Code::kInvalidArgument);
  EXPECT_NE(refused.message().find("eraser/standard/4"), std::string::npos) << refused.ToString();
}

// The expert takes over from a state it did not reach itself (the arm driven off towards
// the wrong place, the gripper half shut) and still does the task; the recording starts
// at that state and says where it was taken over.
TEST(Recorder, ExpertTakesOverFromAStateElsewhereAndSucceeds) {
  EpisodeOptions o;
  o.task = Task::kEraser;
  o.seed = 6;
  o.render.width = o.render.height = 16;
  SimOptions so;
  so.model.render_width = so.model.render_height = 16;
  auto sim = Sim::Create(MakeScene(o.task, o.setting, o.family, o.seed), so);
  ASSERT_TRUE(sim.ok());
  NativeVector off = (*sim)->HomeAction();
  for (int j = 0; j < 14; ++j) off[j] += (j % 2 ? 0.25 : -0.2);
  off[14] = off[15] = 0.03;
  for (int k = 0; k < 40; ++k) (*sim)->Step(off);
  const NativeVector start = (*sim)->State();
  o.takeover_step = 40;
  data::Episode rec;
  auto r = RunExpertFrom(**sim, o, &rec);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->success);
  EXPECT_TRUE(rec.attrs.success);
  EXPECT_EQ(rec.attrs.takeover_step, 40);
  EXPECT_EQ(rec.num_steps, r->steps);
  const auto& q = rec.arrays.at(data::kStateJointPosition).data;
  for (int j = 0; j < 14; ++j) EXPECT_FLOAT_EQ(q[j], static_cast<float>(start[j])) << j;

  EpisodeOptions wrong = o;
  wrong.seed = 7;
  auto refused = RunExpertFrom(**sim, wrong, &rec);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), Code::kInvalidArgument);
}

// One full expert episode per task family (shelf, bookshelf, bin); the full 50-seed
// figures come from clients/g1sim/scripts/expert_success.sh.
class ExpertEpisode : public ::testing::TestWithParam<Task> {};
TEST_P(ExpertEpisode, SucceedsAndLabelsEveryPrimitive) {
  EpisodeOptions o;
  o.task = GetParam();
  o.seed = 5;
  o.render.width = o.render.height = 16;
  data::Episode ep;
  auto r = RunExpertEpisode(o, &ep);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->success);
  EXPECT_EQ(r->expert.collisions_left, 0);
  std::vector<int> seen(kNumPrimitives, 0);
  for (uint8_t l : ep.primitive.data) seen.at(l)++;
  for (int p = 0; p < kNumPrimitives; ++p) EXPECT_GT(seen[p], 0) << PrimitiveNames()[p];
  EXPECT_EQ(ep.images.size(), 3u);
  EXPECT_EQ(ep.arrays.at(data::kStateJointPosition).dims[0], static_cast<size_t>(r->steps));
  // Where the object is at every step: still on the table at the start, on its target
  // at the end (a training target; docs/data-format.md).
  const data::Array<float>& obj = ep.arrays.at(data::kObjectPosition);
  ASSERT_EQ(obj.dims, (std::vector<size_t>{static_cast<size_t>(r->steps), 3}));
  const SceneSpec scene = MakeScene(o.task, o.setting, o.family, o.seed);
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(obj.data[j], scene.object_pos[j], 0.01) << "start, axis " << j;
    EXPECT_NEAR(obj.data[obj.data.size() - 3 + j], scene.target_pos[j], 0.05) << "end, axis " << j;
  }
}
INSTANTIATE_TEST_SUITE_P(Tasks, ExpertEpisode,
                         ::testing::Values(Task::kPencilCase, Task::kBook, Task::kTrash));

// A short eraser episode at 16 px: what the recorder tests need.
EpisodeOptions ShortEraserEpisode(uint64_t seed, int max_steps) {
  EpisodeOptions o;
  o.task = Task::kEraser;
  o.seed = seed;
  o.render.width = o.render.height = 16;
  o.max_steps = max_steps;
  return o;
}

TEST(Recorder, FamiliesRecordOnlyTheirModalities) {
  EpisodeOptions o = ShortEraserEpisode(1, 20);
  data::Episode human, umi;
  o.family = Family::kHuman;
  ASSERT_TRUE(RunExpertEpisode(o, &human).ok());
  EXPECT_TRUE(human.arrays.count(data::kStateJointPosition) == 0);
  EXPECT_TRUE(human.arrays.count(data::kActionJointPosition) == 0);
  EXPECT_EQ(human.images.count("head"), 1u);
  o.family = Family::kUmi;
  ASSERT_TRUE(RunExpertEpisode(o, &umi).ok());
  EXPECT_EQ(umi.arrays.count(data::kStateJointPosition), 0u);
  EXPECT_EQ(umi.arrays.at(data::kStateEndPosition).dims,
            (std::vector<size_t>{static_cast<size_t>(umi.num_steps), 1, 3}));
  EXPECT_EQ(umi.num_steps, 20);
}

// A partial recording is the demonstration's first steps, step for step, marked partial;
// it cannot be longer than the episode's bound.
TEST(Recorder, PartialStepsRecordTheDemonstrationsFirstStepsMarkedPartial) {
  EpisodeOptions o = ShortEraserEpisode(3, 40);
  data::Episode whole, prefix;
  auto w = RunExpertEpisode(o, &whole);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_FALSE(w->partial);
  EXPECT_FALSE(whole.attrs.partial);
  o.partial_steps = 12;
  auto p = RunExpertEpisode(o, &prefix);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_TRUE(p->partial);
  EXPECT_FALSE(p->success);
  EXPECT_EQ(p->steps, 12);
  EXPECT_TRUE(prefix.attrs.partial);
  EXPECT_FALSE(prefix.attrs.success);
  ASSERT_EQ(prefix.num_steps, 12);
  const auto& a = prefix.arrays.at(data::kActionJointPosition).data;
  const auto& b = whole.arrays.at(data::kActionJointPosition).data;
  ASSERT_EQ(a.size(), 12u * 14u);
  EXPECT_TRUE(std::equal(a.begin(), a.end(), b.begin()));
  EXPECT_EQ(prefix.images.at("head").data,
            std::vector<uint8_t>(whole.images.at("head").data.begin(),
                                 whole.images.at("head").data.begin() + 12 * 16 * 16 * 3));
  o.partial_steps = 41;
  auto bad = RunExpertEpisode(o, &prefix);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("partial_steps"), std::string::npos)
      << bad.status().ToString();
}

TEST(Renderer, CamerasSeeDifferentThingsAndDepthIsMetric) {
  auto sim = Sim::Create(MakeScene(Task::kBook, Setting::kStandard, Family::kG1, 0), {});
  ASSERT_TRUE(sim.ok());
  auto r = Renderer::Create(**sim, {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  CameraFrame head, hand;
  ASSERT_TRUE((*r)->Render("head", Family::kG1, &head).ok());
  ASSERT_TRUE((*r)->Render("hand_left", Family::kG1, &hand).ok());
  EXPECT_EQ(head.rgb.size(), 64u * 64 * 3);
  EXPECT_NE(head.rgb, hand.rgb);
  // The head is ~1.3 m above the floor and looks at the table: depth in 0.2..3 m.
  const uint16_t centre = head.depth_mm[32 * 64 + 32];
  EXPECT_GT(centre, 200);
  EXPECT_LT(centre, 3000);
  CameraFrame human;
  ASSERT_TRUE((*r)->Render("head", Family::kHuman, &human).ok());
  EXPECT_NE(human.rgb, head.rgb);  // the robot's arms are replaced by a human hand
  EXPECT_FALSE((*r)->Render("tail", Family::kG1, &head).ok());
}

}  // namespace
}  // namespace wla3::g1sim
